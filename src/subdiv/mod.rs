//! Subdivision: native sqrt(3) (Kobbelt 2000), OpenMesh's sqrt(3) and OpenSubdiv's Loop and
//! Catmull-Clark behind features, and one entry point over all of them.

#[cfg(feature = "openmesh")]
mod openmesh;
#[cfg(feature = "opensubdiv")]
mod opensubdiv;
mod refine;
mod scheme;
mod sqrt3;

pub use refine::{subdivide, Base};
pub use scheme::Scheme;

use glam::DVec3;

/// An `n x n` grid of unit cells, two triangles each (valence 6 inside), at heights
/// `height(i, j)`: the regular base mesh of the benchmarks and the cross-checks.
pub fn regular_grid(n: u32, height: impl Fn(u32, u32) -> f64) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let positions = (0..=n)
        .flat_map(|j| (0..=n).map(move |i| (i, j)))
        .map(|(i, j)| DVec3::new(i as f64, j as f64, height(i, j)))
        .collect();
    let node = |i: u32, j: u32| j * (n + 1) + i;
    let triangles = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .flat_map(|(i, j)| {
            [
                [node(i, j), node(i + 1, j), node(i, j + 1)],
                [node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)],
            ]
        })
        .collect();
    (positions, triangles)
}
pub use sqrt3::{sqrt3, Smoothing};
