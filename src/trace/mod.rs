//! Ray tracing a scene: every object's world-space triangles with their shading attributes in
//! an `obvhs` BVH, intersected with a watertight ray/triangle test. Used by the prepass (mirrors,
//! shadows, hidden ground) and by the evaluation renderer.

mod geometry;
mod watertight;

pub use geometry::{interpolate, Hit, SceneGeometry, TriangleShading};

/// How many consecutive triangles a BVH primitive holds for a mesh of `triangles`: `triangles /
/// 2^18` rounded up to a power of two, 1 to 8. One below 262,144 triangles (a search then tests
/// exactly the triangles a box admits, and most sweep points are there); eight from 1.3 M.
/// BVH builds over single triangles hold about 200 bytes a primitive while they convert to a
/// CWBVH (obvhs's converter sizes its nodes and decisions by the primitives): on the demo's
/// 1.5 M-triangle uniform level 6 at clusters of 2 that was 147 MB, the sweep's peak (593 MB;
/// 481 MB at 8), for a render 3x slower there (0.7 -> 2.2 s: a cluster's box is looser). Meshes
/// emit neighbours side by side (a lattice's rows, a region, an insertion's splits), so a
/// cluster's box stays small.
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
