//! The greedy TIN of a whole terrain: the grid it is made over ([`tin_grid`]) and the tiles cut
//! from it ([`tin_tile`]). A grid up to [`MAX_WHOLE_TIN_STEPS`] a side is one insertion, the best
//! mesh; a larger one (the ETOPO5 globe, 4320 x 2160 texels) is cut into blocks of
//! [`TIN_BLOCK_STEPS`] a side, each its own insertion, so that a tile costs the memory and time
//! of the blocks under it, not the terrain's. Neighbouring blocks agree on the side they share
//! without seeing each other: each fixes it first to the same polyline (the side's points split
//! at their largest weighted error, as the insertion would split them, until every grid point of
//! the side is within its tolerance) and inserts nothing on it after.

use super::cut::cut_tile;
use super::tin::GreedyTin;
use super::{Partition, Terrain, TerrainMesh};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// The most grid steps per height-map texel a TIN is made over. What limits the fine end:
/// measured on the demo (lodplan's renderer, 640x360), four steps held the planned TIN at
/// MSE 3.76 at 0.5 px and a TIN of every grid point at 2.4 (uniform level 6: 1.67); sixteen,
/// 3.10 and 1.46.
pub const MAX_TIN_STEPS: u32 = 16;

/// The largest grid side (steps) made as one insertion; it also bounds the steps per texel, so a
/// map wider than this gets one step per texel, in blocks.
pub const MAX_WHOLE_TIN_STEPS: usize = 4096;

/// A block's side (grid steps) in a grid larger than [`MAX_WHOLE_TIN_STEPS`]: about a million
/// grid points, 8 MB of heights and weights, a fraction of a second of insertion.
pub const TIN_BLOCK_STEPS: usize = 256;

/// Grid points per axis the TIN of `terrain` is made over when its finest tolerance is `finest`
/// (world units, vertical): per height-map texel the fewest steps, a power of two up to
/// [`MAX_TIN_STEPS`], at which the grid's own linear interpolation of the surface strays less
/// than `finest` (the `error` metric's bound `(K_axis + K_twist) h^2 / 8`, over the whole map;
/// `K_axis` only under bicubic sampling, as a bilinear surface is straight along its axes
/// between the texel lines the grid lies on), fewer where a side would pass
/// [`MAX_WHOLE_TIN_STEPS`] (one per texel at least).
pub fn tin_grid(terrain: &Terrain, finest: f64) -> [usize; 2] {
    let [w, h] = [terrain.heightmap.width, terrain.heightmap.height].map(|s| s.max(2) as usize - 1);
    let second = (terrain.heightmap).max_second_differences(Vec2::ZERO, Vec2::ONE);
    let axis = match terrain.sampling {
        super::Sampling::Bicubic => second.axis,
        super::Sampling::Bilinear => 0.0,
    };
    let up = terrain.transform.transform_vector3(Vec3::Y).length() as f64;
    let curvature = (axis + second.twist) as f64 * terrain.height_scale.abs() as f64 * up;
    let wanted = (curvature / (8.0 * finest)).sqrt().ceil();
    let steps = match wanted.is_finite() {
        true => (wanted.clamp(1.0, MAX_TIN_STEPS as f64) as u32).next_power_of_two(),
        false => 1,
    };
    let steps = (steps as usize).min(MAX_WHOLE_TIN_STEPS / w.max(h)).max(1);
    [w, h].map(|s| s * steps + 1)
}

/// The finest of `tolerances` (infinite when none is finite).
fn finest(tolerances: &[f64]) -> f64 {
    tolerances.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The triangles of `tile` (region indices, ascending) of the greedy TIN of `terrain` over
/// [`tin_grid`], every grid point held to the tolerance of the region (of `partition`) holding
/// it: `tolerances`, world units along the terrain's up axis, infinite where nothing is asked
/// (all infinite: the two corner triangles of each block). A triangle belongs to the region of
/// its centroid; triangles come region by region, block by block within one, in the insertion's
/// order within a block.
pub fn tin_tile(
    terrain: &Terrain,
    partition: &Partition,
    tolerances: &[f64],
    tile: &[u32],
) -> TerrainMesh {
    tin_tile_in_blocks(terrain, partition, tolerances, tile, None)
}

/// [`tin_tile`] with blocks of `block` steps a side (`None`: [`TinGrid::block_side`]'s).
pub(super) fn tin_tile_in_blocks(
    terrain: &Terrain,
    partition: &Partition,
    tolerances: &[f64],
    tile: &[u32],
    block: Option<usize>,
) -> TerrainMesh {
    assert_eq!(
        tolerances.len(),
        partition.regions.len(),
        "one tolerance per region"
    );
    let grid = TinGrid::new(terrain, partition, tolerances, block);
    let blocks = grid.blocks_under(partition, tile);
    let triangles: Vec<[usize; 3]> = (blocks.par_iter())
        .map(|&block| grid.block_triangles(block))
        .collect::<Vec<_>>()
        .concat();
    cut_tile(
        terrain,
        |id| grid.uv(grid.point_of(id)),
        |id| terrain.position(grid.uv(grid.point_of(id))),
        triangles,
        partition,
        tile,
    )
}

/// Triangles and bytes the TIN of `terrain` at `tolerances` holds at most while a tile is built:
/// per grid point of a block a height, a weight and a vertex, and per possible triangle its
/// corners, edges, candidate and queue entry, for as many blocks as run at once; the triangles,
/// those of every block.
pub fn tin_estimate(terrain: &Terrain, tolerances: &[f64]) -> (u64, u64) {
    let size = tin_grid(terrain, finest(tolerances));
    let side = TinGrid::block_side(size);
    let counts = size.map(|s| (s - 1).div_ceil(side));
    let block_points = size.map(|s| s.min(side + 1) as u64);
    let points = block_points[0] * block_points[1];
    let at_once = (counts[0] * counts[1]).min(rayon::current_num_threads()) as u64;
    let bytes = points * (4 + 4 + 16) + 2 * points * (12 + 12 + 16 + 16 + 4);
    let all = (size[0] * size[1]) as u64;
    (2 * all, at_once * bytes)
}

/// The grid of one terrain's TIN, its blocks and every grid point's height and weight.
struct TinGrid<'a> {
    terrain: &'a Terrain,
    /// Grid points per axis.
    size: [usize; 2],
    /// A block's side, grid steps.
    block: usize,
    /// Per leaf, its region; per region, the weight of its grid points.
    region_of_leaf: Vec<u32>,
    weights: Vec<f32>,
}

impl<'a> TinGrid<'a> {
    fn new(
        terrain: &'a Terrain,
        partition: &Partition,
        tolerances: &[f64],
        block: Option<usize>,
    ) -> Self {
        let size = tin_grid(terrain, finest(tolerances));
        // Local heights are world heights through the transform's vertical scale: a grid point's
        // weight is that scale over its region's tolerance, so a weighted error of 1 is the bound.
        let up = terrain.transform.transform_vector3(Vec3::Y).length() as f64;
        Self {
            terrain,
            size,
            block: block.unwrap_or_else(|| Self::block_side(size)),
            region_of_leaf: partition.region_of_leaf(),
            weights: tolerances.iter().map(|&t| (up / t) as f32).collect(),
        }
    }

    /// The block side of a grid of `size` points: all of it up to [`MAX_WHOLE_TIN_STEPS`].
    fn block_side(size: [usize; 2]) -> usize {
        let steps = size[0].max(size[1]) - 1;
        match steps <= MAX_WHOLE_TIN_STEPS {
            true => steps,
            false => TIN_BLOCK_STEPS,
        }
    }

    /// Blocks per axis.
    fn blocks(&self) -> [usize; 2] {
        self.size.map(|s| (s - 1).div_ceil(self.block))
    }

    fn uv(&self, [x, y]: [usize; 2]) -> Vec2 {
        let [w, h] = self.size;
        Vec2::new(x as f32 / (w - 1) as f32, y as f32 / (h - 1) as f32)
    }

    /// A grid point's id: its row-major index, so ids ascend as the single insertion numbered
    /// its vertices' rows.
    fn point_of(&self, id: usize) -> [usize; 2] {
        [id % self.size[0], id / self.size[0]]
    }

    fn height(&self, p: [usize; 2]) -> f32 {
        self.terrain.local_height(self.uv(p))
    }

    fn weight(&self, p: [usize; 2]) -> f32 {
        let leaf = self.terrain.leaf_of(self.uv(p)) as usize;
        self.weights[self.region_of_leaf[leaf] as usize]
    }

    /// The grid rectangle of block `[bx, by]`: its first and last points, both sides included.
    fn rect(&self, [bx, by]: [usize; 2]) -> ([usize; 2], [usize; 2]) {
        let first = [bx * self.block, by * self.block];
        let last = [0, 1].map(|k| (first[k] + self.block).min(self.size[k] - 1));
        (first, last)
    }

    /// The blocks (row by row) that may hold a triangle whose centroid lies in one of `tile`'s
    /// regions: those under the regions' rectangles, widened by a grid step against rounding.
    fn blocks_under(&self, partition: &Partition, tile: &[u32]) -> Vec<[usize; 2]> {
        let counts = self.blocks();
        let mut under = vec![false; counts[0] * counts[1]];
        for &r in tile {
            let rect = partition.regions[r as usize];
            let span = |k: usize, lo: u32, hi: u32| {
                let steps = (self.size[k] - 1) as f64 / partition.leaves[k] as f64;
                let first = (lo as f64 * steps - 1.0).max(0.0) as usize / self.block;
                let last = ((hi as f64 * steps + 1.0) as usize / self.block).min(counts[k] - 1);
                first..=last
            };
            for by in span(1, rect.z0, rect.z1) {
                for bx in span(0, rect.x0, rect.x1) {
                    under[by * counts[0] + bx] = true;
                }
            }
        }
        (0..under.len())
            .filter(|&i| under[i])
            .map(|i| [i % counts[0], i / counts[0]])
            .collect()
    }

    /// The interior points of the side from `a` to `b` (grid points on one grid line) that a
    /// block fixes it to: split at the point of largest weighted error from the chord while that
    /// error passes 1, the set the insertion itself would reach on a side alone. Both blocks of
    /// the side compute it from the same points, so they meet vertex for vertex.
    fn side_points(&self, a: [usize; 2], b: [usize; 2]) -> Vec<[usize; 2]> {
        let axis = usize::from(a[0] == b[0]);
        let at = |i: usize| {
            let mut p = a;
            p[axis] = i;
            p
        };
        let (first, last) = (a[axis], b[axis]);
        let points: Vec<(f64, f64)> = (first..=last)
            .map(|i| (self.height(at(i)) as f64, self.weight(at(i)) as f64))
            .collect();
        let mut kept = Vec::new();
        let mut stack = vec![(0, points.len() - 1)];
        while let Some((i, j)) = stack.pop() {
            let (hi, hj) = (points[i].0, points[j].0);
            let (worst, split) = (i + 1..j)
                .map(|k| {
                    let chord = (hi * (j - k) as f64 + hj * (k - i) as f64) / (j - i) as f64;
                    ((chord - points[k].0).abs() * points[k].1, k)
                })
                .fold((0.0, i), |best, e| if e.0 > best.0 { e } else { best });
            if worst > 1.0 {
                kept.push(split);
                stack.push((split, j));
                stack.push((i, split));
            }
        }
        kept.sort_unstable();
        kept.into_iter().map(|k| at(first + k)).collect()
    }

    /// The greedy TIN of one block, its triangles as grid point ids. Sides shared with another
    /// block are fixed first ([`TinGrid::side_points`]) and weighted 0 after.
    fn block_triangles(&self, block: [usize; 2]) -> Vec<[usize; 3]> {
        let ([x0, y0], [x1, y1]) = self.rect(block);
        let counts = self.blocks();
        // Which sides another block shares: left, right, top (first row), bottom.
        let shared = [
            block[0] > 0,
            block[0] + 1 < counts[0],
            block[1] > 0,
            block[1] + 1 < counts[1],
        ];
        let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
        let global = |i: usize| [x0 + i % w, y0 + i / w];
        let fixed = |[x, y]: [usize; 2]| {
            (shared[0] && x == x0)
                || (shared[1] && x == x1)
                || (shared[2] && y == y0)
                || (shared[3] && y == y1)
        };
        let heights: Vec<f32> = (0..w * h)
            .into_par_iter()
            .map(|i| self.height(global(i)))
            .collect();
        let weights: Vec<f32> = (0..w * h)
            .into_par_iter()
            .map(|i| match fixed(global(i)) {
                true => 0.0,
                false => self.weight(global(i)),
            })
            .collect();
        let sides = [
            ([x0, y0], [x0, y1]),
            ([x1, y0], [x1, y1]),
            ([x0, y0], [x1, y0]),
            ([x0, y1], [x1, y1]),
        ];
        let border: Vec<[i64; 2]> = (sides.into_iter().zip(shared))
            .filter(|&(_, shared)| shared)
            .flat_map(|((a, b), _)| self.side_points(a, b))
            .map(|[x, y]| [(x - x0) as i64, (y - y0) as i64])
            .collect();
        let mut tin = GreedyTin::weighted(&heights, &weights, w, h);
        tin.insert_border(&border);
        tin.refine_to(1.0);
        let id = |v: u32| {
            let [x, y] = tin.points()[v as usize];
            (y0 + y as usize) * self.size[0] + x0 + x as usize
        };
        (tin.triangles().into_iter()).map(|t| t.map(id)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_takes_the_steps_a_twisted_surface_needs_up_to_sixteen() {
        use glam::Mat4;
        // A saddle, h = x y / 16 over a 9 x 9 map: every bilinear texel twisted by 1/16.
        let values = (0..81).map(|i| ((i % 9) * (i / 9)) as f32 / 16.0).collect();
        let heightmap = crate::terrain::HeightMap {
            path: "saddle".into(),
            width: 9,
            height: 9,
            values,
        };
        let terrain = Terrain::for_tests(heightmap, Vec2::splat(8.0), Mat4::IDENTITY);
        // K_twist = 2 |h_xy| = 1/8: steps = sqrt(K / (8 t)), up to the next power of two.
        let steps = |t: f64| (tin_grid(&terrain, t)[0] - 1) / 8;
        assert_eq!(steps(f64::INFINITY), 1);
        assert_eq!(steps(1.0 / 64.0), 1);
        assert_eq!(steps(1.0 / 256.0), 2);
        assert_eq!(steps(1.0 / 2048.0), 8);
        assert_eq!(steps(1e-9), MAX_TIN_STEPS as usize);
    }

    /// A 96 x 72 map of bumps over 4 x 3 leaves, each leaf its own region with its own
    /// tolerance, and the grid of its TIN.
    fn bumpy_terrain() -> (Terrain, Partition, Vec<f64>) {
        use glam::Mat4;
        let (w, h) = (97, 73);
        let values = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                0.5 + 0.2 * (x * 0.31).sin() * (y * 0.23).cos() + 0.1 * (x * y * 0.003).sin()
            })
            .collect();
        let heightmap = crate::terrain::HeightMap {
            path: "bumps".into(),
            width: w,
            height: h,
            values,
        };
        let mut terrain = Terrain::for_tests(heightmap, Vec2::new(96.0, 72.0), Mat4::IDENTITY);
        terrain.height_scale = 10.0;
        terrain.leaves = [4, 3];
        let partition = terrain.leaf_grid();
        let tolerances = (0..12).map(|r| [0.02, 0.1, 0.5][r % 3]).collect();
        (terrain, partition, tolerances)
    }

    /// The mesh's height at grid point `p` of `grid` (integer coordinates of its uvs), in the
    /// triangle holding it.
    fn mesh_height(mesh: &TerrainMesh, grid: [usize; 2], p: [i64; 2]) -> Option<f64> {
        let uvs = mesh.mesh.uvs.as_ref().unwrap();
        let at = |v: u32| {
            let uv = uvs[v as usize];
            [
                uv.x as f64 * (grid[0] - 1) as f64,
                uv.y as f64 * (grid[1] - 1) as f64,
            ]
            .map(|c| c.round() as i64)
        };
        let orient = |a: [i64; 2], b: [i64; 2], c: [i64; 2]| {
            (b[0] - c[0]) * (a[1] - c[1]) - (b[1] - c[1]) * (a[0] - c[0])
        };
        mesh.mesh.triangles.iter().find_map(|t| {
            let [a, b, c] = t.map(at);
            let w = [orient(b, c, p), orient(c, a, p), orient(a, b, p)];
            if w.iter().any(|&w| w < 0) {
                return None;
            }
            let area = orient(a, b, c) as f64;
            let y = t.map(|v| mesh.mesh.positions[v as usize].y as f64);
            Some((w[0] as f64 * y[0] + w[1] as f64 * y[1] + w[2] as f64 * y[2]) / area)
        })
    }

    #[test]
    fn blocks_meet_vertex_for_vertex_and_hold_every_grid_point_to_its_tolerance() {
        let (terrain, partition, tolerances) = bumpy_terrain();
        let grid = tin_grid(&terrain, finest(&tolerances));
        let all: Vec<u32> = (0..12).collect();
        let whole = tin_tile_in_blocks(&terrain, &partition, &tolerances, &all, None);
        // Blocks that do not divide the grid: the last ones narrower.
        let block = (grid[0] - 1) / 3 + 7;
        let tiled = tin_tile_in_blocks(&terrain, &partition, &tolerances, &all, Some(block));
        assert_ne!(
            whole.mesh.triangles, tiled.mesh.triangles,
            "the blocks are real"
        );
        // Watertight: an open edge only on the terrain's own border.
        let edges = crate::mesh::EdgeTable::new(&tiled.mesh.triangles).unwrap();
        let uvs = tiled.mesh.uvs.as_ref().unwrap();
        for (e, [a, b]) in edges.ends.iter().enumerate() {
            if edges.is_boundary(e as u32) {
                let [p, q] = [a, b].map(|&v| uvs[v as usize]);
                let border = |k: usize, end: f32| p[k] == end && q[k] == end;
                let outer = border(0, 0.0) || border(0, 1.0) || border(1, 0.0) || border(1, 1.0);
                assert!(outer, "open edge {p:?}-{q:?} inside the terrain");
            }
        }
        // Every grid point, block sides included, within its region's tolerance.
        let grid_of = TinGrid::new(&terrain, &partition, &tolerances, Some(block));
        for y in 0..grid[1] {
            for x in 0..grid[0] {
                let z = mesh_height(&tiled, grid, [x as i64, y as i64]).expect("covered");
                let truth = grid_of.height([x, y]) as f64;
                let leaf = terrain.leaf_of(grid_of.uv([x, y])) as usize;
                let tolerance = tolerances[leaf];
                assert!(
                    (z - truth).abs() <= tolerance * (1.0 + 1e-4) + 1e-6,
                    "[{x}, {y}]: {} over {tolerance}",
                    (z - truth).abs()
                );
            }
        }
        // The fixed sides cost a little: within 15 % of the single insertion's triangles.
        let (one, blocks) = (whole.mesh.triangles.len(), tiled.mesh.triangles.len());
        assert!(blocks as f64 <= 1.15 * one as f64, "{blocks} against {one}");
    }

    #[test]
    fn a_tile_of_blocks_is_the_whole_meshs_triangles_of_its_regions() {
        let (terrain, partition, tolerances) = bumpy_terrain();
        let grid = tin_grid(&terrain, finest(&tolerances));
        let block = (grid[0] - 1) / 4;
        let all: Vec<u32> = (0..12).collect();
        let whole = tin_tile_in_blocks(&terrain, &partition, &tolerances, &all, Some(block));
        let corners = |mesh: &TerrainMesh, region: u32| -> Vec<[Vec3; 3]> {
            (mesh.mesh.triangles.iter().zip(&mesh.triangle_region))
                .filter(|&(_, &r)| r == region)
                .map(|(t, _)| t.map(|v| mesh.mesh.positions[v as usize]))
                .collect()
        };
        for tile in crate::terrain::tiles(&partition, Some(1)) {
            let alone = tin_tile_in_blocks(
                &terrain,
                &partition,
                &tolerances,
                &tile.regions,
                Some(block),
            );
            for &r in &tile.regions {
                assert_eq!(corners(&alone, r), corners(&whole, r), "region {r}");
            }
            assert!(alone.mesh.positions.len() < whole.mesh.positions.len());
        }
    }

    #[test]
    fn a_side_keeps_the_fewest_points_that_hold_it() {
        let (terrain, partition, tolerances) = bumpy_terrain();
        let grid = TinGrid::new(&terrain, &partition, &tolerances, Some(16));
        let (a, b) = ([16, 0], [16, 48]);
        let kept = grid.side_points(a, b);
        assert!(!kept.is_empty() && kept.iter().all(|p| p[0] == 16 && p[1] > 0 && p[1] < 48));
        assert!(kept.windows(2).all(|w| w[0][1] < w[1][1]), "in order");
        // Between consecutive kept points (and the ends) every point is within its tolerance.
        let mut ends = vec![a];
        ends.extend(&kept);
        ends.push(b);
        for pair in ends.windows(2) {
            let (i, j) = (pair[0][1], pair[1][1]);
            let (hi, hj) = (grid.height(pair[0]) as f64, grid.height(pair[1]) as f64);
            for k in i + 1..j {
                let chord = (hi * (j - k) as f64 + hj * (k - i) as f64) / (j - i) as f64;
                let error = (chord - grid.height([16, k]) as f64).abs();
                assert!(error * grid.weight([16, k]) as f64 <= 1.0, "[16, {k}]");
            }
        }
    }
}
