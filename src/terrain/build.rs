//! The planned terrain mesh: every region subdivided to its own level, stitched crack-free,
//! displaced by the height map.
//!
//! Each region's base grid is refined in the flat (u, v) domain, independently: native sqrt(3)'s
//! result is generated directly as a lattice (`lattice`), the other schemes run their steps (in
//! parallel over regions). sqrt(3) trisects boundary edges every second step, so after `L` steps a region
//! border has `3^floor(L/2)` segments per base edge: the finer side's border vertices always
//! include the coarser side's. Stitching then only has to split each coarse border triangle into
//! a fan from its inner vertex through the finer neighbour's extra border vertices. Border
//! vertices are welded by an exact integer key (their position in units of a third of the finest
//! border segment), their (u, v) is recomputed from that key, and every vertex goes through the same
//! `Terrain::position`, so shared vertices are one vertex: no cracks, no T-junctions. Normals
//! are the height field's ([`Terrain::normal`]), so they too agree across borders.

use super::lattice::{from_steps, LatticeRegion};
use super::region_mesh::RegionMesh;
pub use super::stitch::FlatMesh;
use super::stitch::{stitch, Lattice};
use super::tile::with_neighbours;
use super::weld::ListedRegion;
use super::{LeafRect, Partition, Terrain};
use crate::mesh::TriMesh;
use crate::subdiv::{subdivide, Base, Scheme, Smoothing};
use anyhow::{bail, Result};
use glam::Vec3;
use rayon::prelude::*;

/// A displaced terrain mesh with normals and the region of every triangle.
#[derive(Debug, Clone)]
pub struct TerrainMesh {
    /// The displaced mesh, with the terrain's UVs.
    pub mesh: TriMesh,
    /// The height field's normal at every vertex.
    pub normals: Vec<Vec3>,
    /// Per triangle, the region of the partition it belongs to.
    pub triangle_region: Vec<u32>,
}

impl TerrainMesh {
    /// Per region of `regions` (ascending, the regions the mesh holds), its vertices and
    /// triangles: a vertex shared by regions counts in each.
    pub fn region_counts(&self, regions: &[u32]) -> Vec<(usize, usize)> {
        let row = |r: u32| regions.binary_search(&r).expect("a region of the mesh");
        let mut counts = vec![(0, 0); regions.len()];
        let mut last = vec![u32::MAX; self.mesh.positions.len()];
        // Triangles come region by region, so "the last region that counted this vertex"
        // suffices.
        for (t, &r) in self.mesh.triangles.iter().zip(&self.triangle_region) {
            let count = &mut counts[row(r)];
            count.1 += 1;
            for &v in t {
                if std::mem::replace(&mut last[v as usize], r) != r {
                    count.0 += 1;
                }
            }
        }
        counts
    }
}

/// Triangles the terrain will have at `levels` (one per region), before stitching adds its fans:
/// for refusing oversized requests before allocating anything.
pub fn estimate_triangles(terrain: &Terrain, levels: &[u32], scheme: Scheme) -> u64 {
    let per_region = 2 * terrain.cells_per_region[0] as u64 * terrain.cells_per_region[1] as u64;
    levels
        .iter()
        .map(|&l| per_region.saturating_mul(scheme.triangles_per_base_triangle(l)))
        .fold(0u64, u64::saturating_add)
}

/// Geometry bytes of the terrain at `levels` as baked, before stitching (a refined grid has
/// about half as many vertices as triangles): what the bake refuses oversized tiles by, the
/// budget prices region levels with and shards are balanced by.
pub fn estimate_geometry_bytes(terrain: &Terrain, levels: &[u32], scheme: Scheme) -> u64 {
    let triangles = estimate_triangles(terrain, levels, scheme) as usize;
    crate::mesh::geometry_bytes(triangles / 2, triangles)
}

/// How regions are refined in the flat domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refinement {
    /// Native sqrt(3)'s result generated directly as a lattice (`terrain::lattice`): what
    /// [`build_terrain_mesh`] uses for [`Scheme::Sqrt3`].
    Lattice,
    /// The scheme's own steps (native sqrt(3), or the peer library), put into the lattice's
    /// canonical order: every other scheme, and the lattice's reference in tests and the bench.
    Steps,
}

/// Builds the terrain cut by `partition`, at one level per region (`levels[r]` for
/// `partition.regions[r]`) of `scheme`: refine every region, weld and stitch their borders,
/// displace.
pub fn build_terrain_mesh(
    terrain: &Terrain,
    partition: &Partition,
    levels: &[u32],
    scheme: Scheme,
) -> Result<TerrainMesh> {
    let all: Vec<u32> = (0..partition.regions.len() as u32).collect();
    build_terrain_tile(terrain, partition, levels, scheme, &all)
}

/// The triangles of `tile` (region indices, ascending) of the terrain [`build_terrain_mesh`]
/// builds, exactly as there: only the tile's regions and their neighbours are refined (the
/// neighbours for their border vertices), so a tile costs its own size, and tiles meet with
/// bit-identical border vertices.
pub fn build_terrain_tile(
    terrain: &Terrain,
    partition: &Partition,
    levels: &[u32],
    scheme: Scheme,
    tile: &[u32],
) -> Result<TerrainMesh> {
    let flat = build_flat_tile(
        terrain,
        partition,
        levels,
        scheme,
        Refinement::of(scheme),
        tile,
    )?;
    Ok(displace(terrain, flat))
}

impl Refinement {
    /// The fastest refinement of `scheme`.
    pub fn of(scheme: Scheme) -> Self {
        match scheme {
            Scheme::Sqrt3 => Self::Lattice,
            _ => Self::Steps,
        }
    }
}

/// The first half of [`build_terrain_mesh`]: every region refined by `refinement`
/// ([`Refinement::Lattice`] only for [`Scheme::Sqrt3`]), welded and stitched, in the flat
/// domain. Both refinements give the same mesh, byte for byte.
pub fn build_flat(
    terrain: &Terrain,
    partition: &Partition,
    levels: &[u32],
    scheme: Scheme,
    refinement: Refinement,
) -> Result<FlatMesh> {
    let all: Vec<u32> = (0..partition.regions.len() as u32).collect();
    build_flat_tile(terrain, partition, levels, scheme, refinement, &all)
}

/// [`build_flat`]'s triangles of the regions in `tile` (ascending).
fn build_flat_tile(
    terrain: &Terrain,
    partition: &Partition,
    levels: &[u32],
    scheme: Scheme,
    refinement: Refinement,
    tile: &[u32],
) -> Result<FlatMesh> {
    if scheme == Scheme::Sqrt3Openmesh {
        // Seen on a flat unit square: after two steps no boundary vertex is left on y = 0.
        bail!(
            "scheme sqrt3-openmesh cannot build terrains: OpenMesh's Sqrt3T relaxes boundary \
             vertices, so region borders leave their lines and cannot be stitched; use sqrt3 \
             (the same scheme, native) for terrains and sqrt3-openmesh for `lodplan subdivide`"
        );
    }
    assert_eq!(
        levels.len(),
        partition.regions.len(),
        "one level per region"
    );
    assert!(
        refinement == Refinement::Steps || scheme == Scheme::Sqrt3,
        "the lattice is sqrt(3)'s"
    );
    // The whole terrain's finest level, so that every tile's lattice is the same.
    let finest = scheme.border_segments(levels.iter().copied().max().unwrap_or(0));
    let lattice = Lattice::new(terrain, partition, finest);
    let (ids, emitted) = with_neighbours(partition, tile);
    let regions = (ids.par_iter())
        .map(|&r| {
            let (rect, level) = (&partition.regions[r as usize], levels[r as usize]);
            match refinement {
                Refinement::Lattice => Ok(RegionMesh::Lattice(LatticeRegion::new(
                    &lattice.frame(rect, terrain.cells_per_region),
                    level,
                ))),
                Refinement::Steps => {
                    refine_by_steps(terrain, partition, rect, level, scheme, &lattice)
                        .map(RegionMesh::Listed)
                }
            }
        })
        .collect::<Result<Vec<RegionMesh>>>()?;
    Ok(stitch(&regions, &ids, &emitted, &lattice))
}

/// One region's base grid refined to `level` by the scheme's steps (native sqrt(3)'s in the
/// lattice's order).
fn refine_by_steps(
    terrain: &Terrain,
    partition: &Partition,
    rect: &LeafRect,
    level: u32,
    scheme: Scheme,
    lattice: &Lattice,
) -> Result<ListedRegion> {
    let (p, t, corners) = terrain.base_region(partition, rect);
    let base = Base {
        positions: &p,
        triangles: &t,
        sharp_corners: &corners,
    };
    let (uv, triangles) = subdivide(scheme, &base, level, Smoothing::Flat)?;
    from_steps(uv, triangles, lattice.units(), scheme == Scheme::Sqrt3)
}

/// The second half of [`build_terrain_mesh`]: the stitched flat mesh through the height map,
/// with the continuous surface's normals, not the facets': a coarse region is shaded like a fine
/// one wherever its positions agree with the surface.
pub fn displace(terrain: &Terrain, flat: FlatMesh) -> TerrainMesh {
    let positions: Vec<Vec3> = flat
        .uvs
        .par_iter()
        .map(|&uv| terrain.position(uv))
        .collect();
    let normals: Vec<Vec3> = flat.uvs.par_iter().map(|&uv| terrain.normal(uv)).collect();
    TerrainMesh {
        mesh: TriMesh {
            positions,
            uvs: Some(flat.uvs),
            triangles: flat.triangles,
        },
        normals,
        triangle_region: flat.triangle_region,
    }
}
