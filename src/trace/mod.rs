//! Ray tracing a scene: every object's world-space triangles with their shading attributes in
//! an `obvhs` BVH, intersected with a watertight ray/triangle test. Used by the prepass (mirrors,
//! shadows, hidden ground) and by the evaluation renderer.

mod geometry;
mod watertight;

pub use geometry::{interpolate, Hit, SceneGeometry, TriangleShading};

use glam::Vec3;
use rayon::prelude::*;

/// How many consecutive triangles a BVH primitive holds for a mesh of `triangles`: `triangles /
/// 2^18` rounded up to a power of two, 1 to 8. One below 262,144 triangles (a search then tests
/// exactly the triangles a box admits, and most sweep points are there); eight from 1.3 M.
/// BVH builds over single triangles hold about 200 bytes a primitive while they convert to a
/// CWBVH (obvhs's converter sizes its nodes and decisions by the primitives): on the demo's
/// 1.5 M-triangle uniform level 6 at clusters of 2 that was 147 MB, the sweep's peak (593 MB;
/// 481 MB at 8), for a render 3x slower there (0.7 -> 2.2 s: a cluster's box is looser). Meshes
/// emit neighbours side by side (a lattice's rows, a region, an insertion's splits), and
/// [`cluster_order`] makes each cluster a compact patch.
pub fn triangles_per_cluster(triangles: usize) -> usize {
    (triangles >> 18).next_power_of_two().clamp(1, 8)
}

/// `params` for a BVH whose primitives are clusters of `cluster` triangles: a leaf holds as many
/// triangles as it would hold single ones (at least one cluster), so a search tests no more
/// triangles per leaf. Left at its 8 primitives, a leaf of the demo's clustered reference held
/// up to 64 triangles, and the Hausdorff distances took twice the triangle tests.
pub fn clustered_params(
    mut params: obvhs::BvhBuildParams,
    cluster: usize,
) -> obvhs::BvhBuildParams {
    params.max_prims_per_leaf = (params.max_prims_per_leaf / cluster as u32).max(1);
    params
}

/// The order in which a mesh's triangles form clusters ([`triangles_per_cluster`]): along a
/// Morton curve of their centroids, on 1024^3 cubic cells over the mesh's bounds, ties (one
/// cell) in the mesh's order, so that consecutive triangles make a compact patch. In the order
/// meshes emit them, eight consecutive triangles of a lattice are a strip four cells long, whose
/// box a grazing ray crosses without meeting them: the demo's 1.5 M-triangle uniform level 6
/// rendered in 2.3-2.65 s that way, 0.9-1.35 s in this order, the image the same bit for bit.
/// Each key is the cell's 30-bit code above the triangle's 32-bit index in one `u64`: 8 bytes
/// a triangle while sorting, 4 in the order.
pub fn cluster_order(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<u32> {
    const CELLS: f32 = 1024.0;
    let (low, high) = (positions.iter())
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(low, high), &p| {
            (low.min(p), high.max(p))
        });
    let extent = (high - low).max_element();
    let scale = if extent > 0.0 { CELLS / extent } else { 0.0 };
    let mut keys: Vec<u64> = (triangles.par_iter().enumerate())
        .map(|(index, t)| {
            let centroid = t.map(|v| positions[v as usize]).iter().sum::<Vec3>() / 3.0;
            let cell = ((centroid - low) * scale).clamp(Vec3::ZERO, Vec3::splat(CELLS - 1.0));
            let code = spread_bits(cell.x as u32)
                | spread_bits(cell.y as u32) << 1
                | spread_bits(cell.z as u32) << 2;
            code << 32 | index as u64
        })
        .collect();
    keys.par_sort_unstable();
    keys.into_iter().map(|key| key as u32).collect()
}

/// The low 10 bits of `x`, two zero bits after each: one axis of a 3D Morton code.
fn spread_bits(x: u32) -> u64 {
    let mut x = u64::from(x & 0x3ff);
    x = (x | x << 16) & 0x0300_00ff;
    x = (x | x << 8) & 0x0300_f00f;
    x = (x | x << 4) & 0x030c_30c3;
    x = (x | x << 2) & 0x0924_9249;
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_bits_puts_two_zeros_after_each_bit() {
        for x in [0u32, 1, 2, 3, 0b1011, 0x3ff, 0x155, 0x2aa] {
            let spread = spread_bits(x);
            for bit in 0..10 {
                assert_eq!(
                    (spread >> (3 * bit)) & 1,
                    u64::from(x >> bit & 1),
                    "{x:#x} {bit}"
                );
            }
            assert_eq!(spread & !0x0924_9249, 0, "{x:#x}");
        }
    }

    #[test]
    fn the_cluster_order_is_a_permutation_whose_clusters_are_compact() {
        // A 64 x 64 grid of quads emitted row by row, as a lattice is: its clusters of 8 are
        // strips 4 quads long; in the Morton order, 2 x 2 patches (one box side, not four).
        let n = 64u32;
        let positions: Vec<Vec3> = (0..=n)
            .flat_map(|j| (0..=n).map(move |i| Vec3::new(i as f32, 0.0, j as f32)))
            .collect();
        let at = |i: u32, j: u32| j * (n + 1) + i;
        let triangles: Vec<[u32; 3]> = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .flat_map(|(i, j)| {
                [
                    [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                    [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
                ]
            })
            .collect();
        let order = cluster_order(&positions, &triangles);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert!(seen.iter().copied().eq(0..triangles.len() as u32));
        let largest_side = |order: &mut dyn Iterator<Item = u32>| {
            let order: Vec<u32> = order.collect();
            (order.chunks(8))
                .map(|cluster| {
                    let corners = cluster.iter().flat_map(|&t| triangles[t as usize]);
                    let (low, high) = corners
                        .map(|v| positions[v as usize])
                        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(low, high), p| {
                            (low.min(p), high.max(p))
                        });
                    (high - low).max_element()
                })
                .fold(0.0f32, f32::max)
        };
        assert_eq!(largest_side(&mut (0..triangles.len() as u32)), 4.0);
        assert_eq!(largest_side(&mut order.iter().copied()), 2.0);
        assert_eq!(
            cluster_order(&positions, &triangles),
            order,
            "deterministic"
        );
    }
}
