//! The height field's own grid, every texel cut into `k x k` cells: the converged reference a
//! comparison measures every terrain against.
//!
//! Under bilinear sampling the displaced surface is smooth inside each texel and kinked along
//! the texel lines (its slope jumps there). A lattice that does not follow those lines, as
//! uniform subdivision's does not, meets each kink with triangles that cut across it, and its
//! error there falls only as fast as its edges shrink: on the demo, uniform level 7 (4.5 M
//! triangles) still lies MSE 1.5 from this grid at `k = 16`, where this grid at `k = 8`
//! (1.4 M triangles) lies 0.15 from it. Here every kink lies on edges, and what is left inside
//! a texel is its twist: a bilinear patch with twist `d` (the corners' `h00 - h10 - h01 + h11`)
//! strays at most `|d| / (4 k^2)` from the two triangles of each of its cells
//! ([`HeightMap::max_texel_twist`]).

use super::{HeightMap, Partition, Terrain, TerrainMesh};
use crate::mesh::TriMesh;
use glam::Vec2;

/// Largest deviation (in height-map sample units) of the grid with `cells_per_texel` cells
/// per texel side from a bilinear texel of twist `twist`: `|d| / (4 k^2)`.
pub fn texel_grid_deviation(twist: f64, cells_per_texel: u32) -> f64 {
    twist / (4.0 * (cells_per_texel as f64).powi(2))
}

/// Triangles of the grid with `cells_per_texel` cells per texel side over `heightmap`.
pub fn texel_grid_triangles(heightmap: &HeightMap, cells_per_texel: u32) -> u64 {
    let texels = (heightmap.width as u64 - 1) * (heightmap.height as u64 - 1);
    2 * texels * (cells_per_texel as u64).pow(2)
}

/// The cells of the regions `tile` (ascending) of `partition`, each cell in the region of the
/// leaf under its centre, with every vertex shared between cells once; vertices on a tile's
/// border are the neighbour's bit for bit (one position function at the same (u, v)).
pub fn texel_grid_tile(
    terrain: &Terrain,
    cells_per_texel: u32,
    partition: &Partition,
    tile: &[u32],
) -> TerrainMesh {
    let k = cells_per_texel.max(1);
    let (nx, nz) = (
        (terrain.heightmap.width - 1) * k,
        (terrain.heightmap.height - 1) * k,
    );
    let [leaves_x, leaves_z] = partition.leaves.map(u64::from);
    // The leaf under cell i's centre (i + 1/2) / n, in integers.
    let leaf_of =
        |i: u32, n: u32, leaves: u64| ((2 * i as u64 + 1) * leaves / (2 * n as u64)) as u32;
    let cells_x: Vec<u32> = (0..nx).map(|i| leaf_of(i, nx, leaves_x)).collect();
    let cells_z: Vec<u32> = (0..nz).map(|j| leaf_of(j, nz, leaves_z)).collect();
    let row = nx as usize + 1;
    let mut index = vec![u32::MAX; row * (nz as usize + 1)];
    let (mut positions, mut uvs, mut normals) = (Vec::new(), Vec::new(), Vec::new());
    let mut vertex = |i: u32, j: u32| -> u32 {
        let slot = &mut index[j as usize * row + i as usize];
        if *slot == u32::MAX {
            let uv = Vec2::new(i as f32 / nx as f32, j as f32 / nz as f32);
            *slot = positions.len() as u32;
            positions.push(terrain.position(uv));
            normals.push(terrain.normal(uv));
            uvs.push(uv);
        }
        *slot
    };
    let (mut triangles, mut triangle_region) = (Vec::new(), Vec::new());
    for &r in tile {
        let rect = partition.regions[r as usize];
        let inside = |leaf: u32, lo: u32, hi: u32| (lo..hi).contains(&leaf);
        for j in (0..nz).filter(|&j| inside(cells_z[j as usize], rect.z0, rect.z1)) {
            for i in (0..nx).filter(|&i| inside(cells_x[i as usize], rect.x0, rect.x1)) {
                let [a, b, c, d] = [
                    vertex(i, j),
                    vertex(i + 1, j),
                    vertex(i, j + 1),
                    vertex(i + 1, j + 1),
                ];
                // Counter-clockwise seen from above (+y), as every terrain mesher's.
                triangles.extend([[a, c, b], [b, c, d]]);
                triangle_region.extend([r, r]);
            }
        }
    }
    TerrainMesh {
        mesh: TriMesh {
            positions,
            uvs: Some(uvs),
            triangles,
        },
        normals,
        triangle_region,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Mat4;

    /// A 5 x 4 height map of saddles and kinks over a 4 x 3 terrain, 2 x 2 leaves.
    fn kinked_terrain() -> Terrain {
        let values = (0..20u32)
            .map(|n| ((n % 5) * (n / 5) % 3) as f32 / 2.0)
            .collect();
        let heightmap = HeightMap {
            path: "test".into(),
            width: 5,
            height: 4,
            values,
        };
        let mut t = Terrain::for_tests(heightmap, Vec2::new(4.0, 3.0), Mat4::IDENTITY);
        t.leaves = [2, 2];
        t
    }

    #[test]
    fn every_vertex_lies_on_the_surface_and_no_cell_strays_past_its_texels_twist() {
        let terrain = kinked_terrain();
        let twist = terrain.heightmap.max_texel_twist(Vec2::ZERO, Vec2::ONE) as f64;
        assert!(twist > 0.4, "the fixture has twisted texels");
        let grid = terrain.leaf_grid();
        for k in [1, 2, 3, 4] {
            let m = texel_grid_tile(&terrain, k, &grid, &[0, 1, 2, 3]);
            let expected = texel_grid_triangles(&terrain.heightmap, k);
            assert_eq!(m.mesh.triangles.len() as u64, expected);
            assert_eq!(m.mesh.positions.len() as u32, (4 * k + 1) * (3 * k + 1));
            let uvs = m.mesh.uvs.as_ref().unwrap();
            for (p, uv) in m.mesh.positions.iter().zip(uvs) {
                assert_eq!(*p, terrain.position(*uv));
            }
            // At each triangle's centroid and edge midpoints (where the twist is largest):
            // within |d| / (4 k^2) of the surface, and along the texel lines exact.
            let bound = texel_grid_deviation(twist, k) * terrain.height_scale as f64;
            let mut largest = 0.0f64;
            for t in &m.mesh.triangles {
                let p = t.map(|v| m.mesh.positions[v as usize]);
                let w = t.map(|v| uvs[v as usize]);
                for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                    let on_mesh = (p[a] + p[b]) / 2.0;
                    let uv = (w[a] + w[b]) / 2.0;
                    let d = on_mesh.distance(terrain.position(uv)) as f64;
                    largest = largest.max(d);
                    assert!(d <= bound * 1.001 + 1e-6, "k {k}: {d} over {bound}");
                }
            }
            // The bound is met, not loose: the diagonal's midpoint of the most twisted cell.
            assert!(
                largest >= 0.99 * bound,
                "k {k}: largest {largest}, bound {bound}"
            );
        }
    }

    #[test]
    fn tiles_meet_vertex_for_vertex_and_hold_the_whole_grids_triangles() {
        let terrain = kinked_terrain();
        let grid = terrain.leaf_grid();
        let whole = texel_grid_tile(&terrain, 3, &grid, &[0, 1, 2, 3]);
        let corners = |m: &TerrainMesh| -> Vec<[[u32; 3]; 3]> {
            let mut t: Vec<_> = (m.mesh.triangles.iter())
                .map(|t| t.map(|v| m.mesh.positions[v as usize].to_array().map(f32::to_bits)))
                .collect();
            t.sort();
            t
        };
        let mut tiled: Vec<_> = [[0, 3], [1, 2]]
            .iter()
            .flat_map(|tile| corners(&texel_grid_tile(&terrain, 3, &grid, tile)))
            .collect();
        tiled.sort();
        assert_eq!(tiled, corners(&whole));
        // Each cell in the region of the leaf under its centre: regions hold whole rows of cells.
        let per_region = whole.region_counts(&[0, 1, 2, 3]);
        assert_eq!(
            per_region.iter().map(|c| c.1).sum::<usize>(),
            whole.mesh.triangles.len()
        );
        assert!(per_region.iter().all(|c| c.1 > 0));
    }
}
