//! Height-mapped terrain: the height map, the region grid, the base mesh that is subdivided,
//! and the proxy grid the prepass draws.

mod border_ids;
mod border_lines;
mod build;
mod cut;
mod heightmap;
mod lattice;
mod mesh_frame;
mod meshing;
mod partition;
mod region_mesh;
mod rtin;
mod stitch;
mod tangent;
mod texel_grid;
mod tile;
mod tin;
mod tin_blocks;
mod weld;

pub use build::{
    build_flat, build_terrain_mesh, build_terrain_tile, displace, estimate_geometry_bytes,
    estimate_triangles, FlatMesh, Refinement, TerrainMesh,
};
pub use heightmap::{HeightMap, Sampling, SecondDifferences};
pub use mesh_frame::{vertex_tangents, MeshFrame, NormalFrame, TexelWindow};
pub use meshing::Meshing;
pub use partition::{adaptive_leaf_grid, root_side, LeafRect, Partition};
pub use rtin::{rtin_grid, rtin_steps_per_texel, MAX_RTIN_GRID};
pub use tangent::TangentFrame;
pub use texel_grid::{texel_grid_deviation, texel_grid_triangles};
pub use tile::{tiles, Tile};
pub use tin::GreedyTin;
pub use tin_blocks::{tin_grid, MAX_TIN_STEPS, MAX_WHOLE_TIN_STEPS, TIN_BLOCK_STEPS};

use crate::mesh::TriMesh;
use glam::{DVec3, Mat4, Vec2, Vec3};

/// A terrain object: height map, extent, and the leaf grid its regions are made of.
#[derive(Debug, Clone)]
pub struct Terrain {
    /// The height map.
    pub heightmap: HeightMap,
    /// How it is interpolated.
    pub sampling: Sampling,
    /// World extent along local x and z.
    pub size: Vec2,
    /// World height of a sample of 1.
    pub height_scale: f32,
    /// World height of a sample of 0.
    pub height_offset: f32,
    /// Leaves along u and v: the grid the prepass measures footprints on.
    pub leaves: [u32; 2],
    /// How the plan cuts the leaves into regions.
    pub regions: Regions,
    /// Base-mesh cells (two triangles each) per region along u and v, whatever its size.
    pub cells_per_region: [u32; 2],
    /// Local-to-world transform.
    pub transform: Mat4,
    /// The frame its glTF normal map is baked in.
    pub normal_frame: NormalFrame,
}

/// Who decides a terrain's regions.
#[derive(Debug, Clone, PartialEq)]
pub enum Regions {
    /// The plan, from the prepass: a quadtree over the leaves (`lod::choose_partition`).
    Quadtree,
    /// The caller: the scene's explicit `regions` grid (every leaf a region), or any partition
    /// of the leaf grid given through the library.
    Given(Partition),
}

/// The densest proxy grid the prepass draws for a terrain, per axis. The prepass measures
/// screen-space derivatives, which a proxy at a few hundred cells already resolves; drawing a
/// 4k height map at full density would cost the prepass its cheapness.
pub const MAX_PROXY_CELLS: u32 = 256;

impl Terrain {
    /// A terrain of `heightmap` over `size` for unit tests: bilinear, heights as stored (scale 1,
    /// offset 0), one leaf and one cell, the plan's regions.
    #[cfg(test)]
    pub(crate) fn for_tests(heightmap: HeightMap, size: Vec2, transform: Mat4) -> Self {
        Self {
            heightmap,
            sampling: Sampling::Bilinear,
            size,
            height_scale: 1.0,
            height_offset: 0.0,
            leaves: [1, 1],
            regions: Regions::Quadtree,
            cells_per_region: [1, 1],
            transform,
            normal_frame: NormalFrame::Flat,
        }
    }

    /// A `side x side` height map of `h(x, y)` (texel coordinates) over a 4 x 4 terrain, for
    /// unit tests ([`Terrain::for_tests`]).
    #[cfg(test)]
    pub(crate) fn square_for_tests(side: u32, h: impl Fn(f32, f32) -> f32) -> Self {
        let values = (0..side * side)
            .map(|i| h((i % side) as f32, (i / side) as f32))
            .collect();
        let heightmap = HeightMap {
            path: "test".into(),
            width: side,
            height: side,
            values,
        };
        Self::for_tests(heightmap, Vec2::splat(4.0), Mat4::IDENTITY)
    }

    /// Leaf index (row-major, x fastest) of the point at (u, v).
    pub fn leaf_of(&self, uv: Vec2) -> u32 {
        let [nx, nz] = self.leaves;
        let x = ((uv.x * nx as f32) as u32).min(nx - 1);
        let z = ((uv.y * nz as f32) as u32).min(nz - 1);
        z * nx + x
    }

    /// Every leaf its own region: the explicit grid's partition, and uniform subdivision's.
    pub fn leaf_grid(&self) -> Partition {
        Partition::leaf_grid(self.leaves)
    }

    /// World position of the displaced surface at (u, v): the one function every vertex goes
    /// through, so vertices shared by regions agree bit for bit. Inlined, as [`Self::normal`]:
    /// a bake calls both once per vertex, and left to the compiler's choice a build that did
    /// not inline them displaced 20 % slower (`lodplan bench terrain`).
    #[inline]
    pub fn position(&self, uv: Vec2) -> Vec3 {
        let h = self.local_height(uv);
        let local = Vec3::new((uv.x - 0.5) * self.size.x, h, (uv.y - 0.5) * self.size.y);
        self.transform.transform_point3(local)
    }

    /// Height of the displaced surface at (u, v) before the transform: what a greedy TIN's
    /// vertical error is measured in.
    pub fn local_height(&self, uv: Vec2) -> f32 {
        self.height_offset + self.heightmap.sample(uv, self.sampling) * self.height_scale
    }

    /// World unit normal of the continuous displaced surface at (u, v), from its mean gradient
    /// over one height-map texel ([`HeightMap::mean_gradient`]): what a vertex at (u, v) is
    /// shaded with whatever the level of the mesh around it, so a coarse mesh whose positions
    /// are right is shaded like a fine one.
    #[inline]
    pub fn normal(&self, uv: Vec2) -> Vec3 {
        self.filtered_normal(uv, self.heightmap.texel_uv(), 1)
    }

    /// The normal of the surface box-filtered over the (u, v) window `window` centred at `uv`
    /// (`across` sample lines per axis): a normal-map texel's value.
    pub fn filtered_normal(&self, uv: Vec2, window: Vec2, across: u32) -> Vec3 {
        let g = self
            .heightmap
            .mean_gradient(uv, window, across, self.sampling)
            * self.height_scale;
        // dP/du and dP/dv of `position`, through the transform; their cross product is oriented
        // like the triangles' counter-clockwise winding (+y for the identity), and flips with it
        // under a mirroring transform.
        let du = self
            .transform
            .transform_vector3(Vec3::new(self.size.x, g.x, 0.0));
        let dv = self
            .transform
            .transform_vector3(Vec3::new(0.0, g.y, self.size.y));
        dv.cross(du).normalize()
    }

    /// Rows `first..` (as many as `rows` holds) of the terrain's normal map at
    /// `width x height`: per texel the surface normal box-filtered over the texel
    /// ([`Terrain::filtered_normal`]), in world space (the baked meshes' space), rows from the
    /// top (v = 1), like every texture lodplan writes. Enough sample lines per texel that each
    /// covers at most one height-map texel. Made in bands, so a large map never is whole.
    pub fn normal_rows(&self, width: u32, height: u32, first: u32, rows: &mut [Vec3]) {
        self.normal_window_rows([width, height], [0, first], width, rows);
    }

    /// Rows of a window of the `size` normal map ([`Terrain::normal_rows`]): texels
    /// `corner[0]..corner[0] + width` of rows `corner[1]..` (as many as `rows` holds), the
    /// window's part of the map, texel for texel.
    pub fn normal_window_rows(
        &self,
        [map_width, map_height]: [u32; 2],
        [x0, y0]: [u32; 2],
        width: u32,
        rows: &mut [Vec3],
    ) {
        use rayon::prelude::*;
        let window = Vec2::new(1.0 / map_width as f32, 1.0 / map_height as f32);
        let per_texel = window / self.heightmap.texel_uv();
        let across = (per_texel.max_element().ceil() as u32).clamp(1, 16);
        rows.par_chunks_mut(width as usize)
            .enumerate()
            .for_each(|(y, row)| {
                let v = 1.0 - ((y0 as usize + y) as f32 + 0.5) * window.y;
                for (x, texel) in row.iter_mut().enumerate() {
                    let uv = Vec2::new(((x0 as usize + x) as f32 + 0.5) * window.x, v);
                    *texel = self.filtered_normal(uv, window, across);
                }
            });
    }

    /// World length of a step of `du` along u, and of `dv` along v (ignoring height).
    pub fn world_extent(&self, du: f32, dv: f32) -> (f32, f32) {
        let along = |v: Vec3| self.transform.transform_vector3(v).length();
        (
            along(Vec3::X * du * self.size.x),
            along(Vec3::Z * dv * self.size.y),
        )
    }

    /// Region `rect`'s part of the base mesh in the flat (u, v, 0) domain: a grid of
    /// `cells_per_region` cells over the rectangle, split along the same diagonal as
    /// [`Terrain::proxy_mesh`], and the indices of its four corners (which subdivision must
    /// not move).
    pub fn base_region(
        &self,
        partition: &Partition,
        rect: &LeafRect,
    ) -> (Vec<DVec3>, Vec<[u32; 3]>, Vec<u32>) {
        let [cx, cz] = self.cells_per_region;
        let [nx, nz] = partition.leaves.map(u64::from);
        let [w, h] = rect.size().map(u64::from);
        // In units of 1 / cells_per_region leaves, integers until the one division.
        let (cx64, cz64) = (u64::from(cx), u64::from(cz));
        let mut positions = Vec::new();
        for j in 0..=u64::from(cz) {
            for i in 0..=cx64 {
                positions.push(DVec3::new(
                    (u64::from(rect.x0) * cx64 + w * i) as f64 / (nx * cx64) as f64,
                    (u64::from(rect.z0) * cz64 + h * j) as f64 / (nz * cz64) as f64,
                    0.0,
                ));
            }
        }
        let corners = vec![0, cx, cz * (cx + 1), cz * (cx + 1) + cx];
        (positions, grid_triangles(cx, cz), corners)
    }

    /// A displaced grid at the height map's resolution (capped by [`MAX_PROXY_CELLS`], and a
    /// whole number of cells per leaf so no cell straddles two leaves), UVs over [0, 1]^2,
    /// with the leaf of each triangle.
    pub fn proxy_mesh(&self) -> (TriMesh, Vec<u32>) {
        let cells = |texels: u32, leaves: u32| {
            let wanted = (texels - 1).min(MAX_PROXY_CELLS);
            leaves * (wanted / leaves).max(1)
        };
        let cells_x = cells(self.heightmap.width, self.leaves[0]);
        let cells_z = cells(self.heightmap.height, self.leaves[1]);
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        for j in 0..=cells_z {
            for i in 0..=cells_x {
                let uv = Vec2::new(i as f32 / cells_x as f32, j as f32 / cells_z as f32);
                positions.push(self.position(uv));
                uvs.push(uv);
            }
        }
        let triangles = grid_triangles(cells_x, cells_z);
        let regions = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| uvs[v as usize]);
                self.leaf_of((a + b + c) / 3.0)
            })
            .collect();
        let mesh = TriMesh {
            positions,
            uvs: Some(uvs),
            triangles,
        };
        (mesh, regions)
    }
}

/// Two counter-clockwise (seen from +y, in (u, v)) triangles per cell of a `cx x cz` grid whose
/// nodes are numbered row by row.
fn grid_triangles(cx: u32, cz: u32) -> Vec<[u32; 3]> {
    let node = |i: u32, j: u32| j * (cx + 1) + i;
    let mut triangles = Vec::with_capacity((2 * cx * cz) as usize);
    for j in 0..cz {
        for i in 0..cx {
            triangles.push([node(i, j), node(i, j + 1), node(i + 1, j)]);
            triangles.push([node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)]);
        }
    }
    triangles
}
