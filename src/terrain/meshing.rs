//! How a terrain's mesh is made: the one recipe the bake, the comparison and the tests build a
//! planned or a uniform terrain from, so that every consumer of a plan builds the same mesh.

use super::rtin::{rtin_bytes, rtin_tile};
use super::texel_grid::{texel_grid_tile, texel_grid_triangles};
use super::tin_blocks::{tin_estimate, tin_tile};
use super::{build_terrain_tile, estimate_geometry_bytes, estimate_triangles};
use super::{Partition, Terrain, TerrainMesh};
use crate::subdiv::Scheme;
use anyhow::Result;

/// What a terrain mesh is made of, over a partition of its leaves.
#[derive(Debug, Clone, PartialEq)]
pub enum Meshing {
    /// Every region subdivided to its own level of `scheme` (`levels[r]` for region `r`),
    /// stitched ([`build_terrain_tile`]): uniform subdivision, and `mesher: regions`.
    Levels {
        /// The subdivision scheme.
        scheme: Scheme,
        /// One level per region.
        levels: Vec<u32>,
    },
    /// One RTIN over a `grid + 1` square grid, each region's part within its tolerance
    /// ([`rtin_tile`]): `mesher: rtin`.
    Rtin {
        /// The grid side, a power of two ([`super::rtin_grid`]).
        grid: u32,
        /// One tolerance per region, world units; infinite where nothing is asked.
        tolerances: Vec<f64>,
    },
    /// One greedy TIN of the whole terrain, each region's grid points within its vertical
    /// tolerance ([`tin_tile`]): `mesher: tin`, and with one tolerance everywhere the
    /// view-independent peer.
    Tin {
        /// One tolerance per region, world units along the terrain's up axis; infinite where
        /// nothing is asked.
        tolerances: Vec<f64>,
    },
    /// The height map's texel grid, every texel cut into `cells_per_texel`^2 cells of two
    /// triangles ([`texel_grid_tile`]): exact along the texel lines, the converged reference
    /// of `compare`.
    TexelGrid {
        /// Cells per texel side.
        cells_per_texel: u32,
    },
}

impl Meshing {
    /// The whole terrain cut by `partition`.
    pub fn build(&self, terrain: &Terrain, partition: &Partition) -> Result<TerrainMesh> {
        let all: Vec<u32> = (0..partition.regions.len() as u32).collect();
        self.build_tile(terrain, partition, &all)
    }

    /// The triangles of the regions `tile` (ascending) of [`Meshing::build`]'s mesh, exactly
    /// as there, so tiles meet vertex for vertex.
    pub fn build_tile(
        &self,
        terrain: &Terrain,
        partition: &Partition,
        tile: &[u32],
    ) -> Result<TerrainMesh> {
        match self {
            Self::Levels { scheme, levels } => {
                build_terrain_tile(terrain, partition, levels, *scheme, tile)
            }
            Self::Rtin { grid, tolerances } => {
                Ok(rtin_tile(terrain, *grid, partition, tolerances, tile))
            }
            Self::Tin { tolerances } => Ok(tin_tile(terrain, partition, tolerances, tile)),
            Self::TexelGrid { cells_per_texel } => {
                Ok(texel_grid_tile(terrain, *cells_per_texel, partition, tile))
            }
        }
    }

    /// Triangles and bytes that building the regions `tile` may need at most, before any of it
    /// is allocated: for refusing oversized requests. Subdivision holds two generations of the
    /// tile at once; the RTIN and the TIN hold their whole grid whatever the tile.
    pub fn estimate(&self, terrain: &Terrain, tile: &[u32]) -> (u64, u64) {
        match self {
            Self::Levels { scheme, levels } => {
                let levels: Vec<u32> = tile.iter().map(|&r| levels[r as usize]).collect();
                let triangles = estimate_triangles(terrain, &levels, *scheme);
                let mesh = estimate_geometry_bytes(terrain, &levels, *scheme);
                (triangles, mesh.saturating_mul(2))
            }
            Self::Rtin { grid, .. } => (2 * (*grid as u64).pow(2), rtin_bytes(*grid)),
            Self::Tin { tolerances } => tin_estimate(terrain, tolerances),
            // The whole grid, whatever the tile: its vertex index spans it.
            Self::TexelGrid { cells_per_texel } => {
                let triangles = texel_grid_triangles(&terrain.heightmap, *cells_per_texel);
                (
                    triangles,
                    crate::mesh::geometry_bytes(triangles as usize / 2, triangles as usize),
                )
            }
        }
    }
}
