//! What every point of the sweep is measured against: the scene with each terrain as its
//! converged surface, not as one more subdivision level.
//!
//! A uniform level is no reference: its triangles cut across the texel lines, where a bilinear
//! height field is kinked, so its error falls only as fast as its edges shrink. On the demo
//! (640 x 360) uniform level 7, the reference of earlier sweeps (4.5 M triangles), lies
//! MSE 1.48 from the texel grid at 16 cells per texel, and uniform 6 lies 1.64 from uniform 7:
//! the reference was as far from the surface as the finest level below it. The texel grid
//! ([`Meshing::TexelGrid`]) follows every kink; at 8 cells per texel (1.4 M triangles) it lies
//! MSE 0.15 from 16, at 4 (343 k) 0.71.

use super::reuse::MeshKey;
use super::{uniform_key, CompareSettings, SweepPlan};
use crate::scene::{Geometry, Scene};
use crate::terrain::{texel_grid_deviation, texel_grid_triangles, Meshing, Sampling, Terrain};

/// The share of the finest target (pixels) the reference's own deviation may take, in the root
/// mean square over the pixels that see the terrain: a quarter. Measured on the demo (1 px,
/// 640 x 360), where it gives 7 cells per texel (1.05 M triangles): the image error of the grid
/// falls about as 1 / k^2 (MSE 2.72, 0.71, 0.15 at 2, 4, 8 against 16), so at 7 the reference
/// lies about MSE 0.2 from the surface, a twentieth of the 1 px plan's; a sixteenth asked for
/// 14 (4.2 M triangles). Each sweep measures its own: [`super::Reference::half_grid_mse`].
pub const REFERENCE_SHARE: f64 = 0.25;

/// The terrain of the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ReferenceTerrain {
    /// Every terrain's texel grid with this many cells per texel side.
    TexelGrid(u32),
    /// Uniform subdivision at the sweep's top level: where even the grid at one cell per
    /// texel would pass `max_reference_triangles` (height maps of millions of texels).
    Uniform,
}

impl ReferenceTerrain {
    /// The finest grid any terrain needs ([`cells_per_texel`]) when every terrain's grid at
    /// that size fits `max_reference_triangles`, coarser when not, uniform when none fits.
    pub(super) fn choose(scene: &Scene, settings: &CompareSettings, plans: &[SweepPlan]) -> Self {
        let finest = (settings.pixel_errors.iter()).fold(f64::INFINITY, |m, &p| m.min(p as f64));
        let tolerance_px = finest * REFERENCE_SHARE;
        let terrains: Vec<(usize, &Terrain)> = (scene.objects.iter().enumerate())
            .filter_map(|(i, o)| match &o.geometry {
                Geometry::Terrain(t) => Some((i, t)),
                Geometry::Mesh(_) => None,
            })
            .collect();
        let Some(wanted) = (terrains.iter())
            .map(|&(i, t)| cells_per_texel(t, plans, i, tolerance_px))
            .max()
        else {
            // Nothing to subdivide: the scene itself, uniform level 0.
            return Self::Uniform;
        };
        let triangles = |k: u32| -> u64 {
            (terrains.iter())
                .map(|(_, t)| texel_grid_triangles(&t.heightmap, k))
                .sum()
        };
        let limit = settings.max_reference_triangles;
        let mut k = wanted.min((limit as f64 / triangles(1).max(1) as f64).sqrt() as u32);
        while k > 0 && triangles(k) > limit {
            k -= 1;
        }
        match k {
            0 => Self::Uniform,
            k => Self::TexelGrid(k),
        }
    }

    /// The reference's terrain meshes: each terrain's texel grid, or uniform level `top`.
    pub(super) fn key(self, scene: &Scene, top: u32) -> MeshKey {
        let Self::TexelGrid(cells_per_texel) = self else {
            return uniform_key(scene, top);
        };
        (scene.objects.iter())
            .map(|object| match &object.geometry {
                Geometry::Terrain(t) => {
                    Some((t.leaf_grid(), Meshing::TexelGrid { cells_per_texel }))
                }
                Geometry::Mesh(_) => None,
            })
            .collect()
    }
}

/// The fewest cells per texel side that hold the texel grid of the terrain (object `object`)
/// within `tolerance_px` of its surface in the root mean square over the pixels that see it:
/// image error is a mean over pixels of about the squared deviation, so this is what a
/// reference's own error follows. Per plan, each seen region weighs its pixels by its most
/// twisted texel ([`texel_grid_deviation`]) over the finest world length a pixel spans there
/// (both bounds over the region); the largest over every plan (the reflection policies see the
/// terrain through the mirror too). Under bicubic sampling a texel also curves inside: its
/// second differences bound that as `K h^2 / 8` would (an estimate; Catmull-Rom can overshoot
/// them a little).
fn cells_per_texel(
    terrain: &Terrain,
    plans: &[SweepPlan],
    object: usize,
    tolerance_px: f64,
) -> u32 {
    let world_height = terrain.height_scale.abs() as f64
        * terrain.transform.transform_vector3(glam::Vec3::Y).length() as f64;
    let heightmap = &terrain.heightmap;
    let mut needed = 1u32;
    for (_, _, plan) in plans {
        let (mut squares, mut pixels) = (0.0f64, 0.0f64);
        for region in &plan.objects[object].regions {
            let Some(sigma) = region.world_per_pixel.filter(|s| *s > 0.0 && s.is_finite()) else {
                continue;
            };
            let [u0, v0, u1, v1] = region.uv_rect;
            let (lo, hi) = (glam::Vec2::new(u0, v0), glam::Vec2::new(u1, v1));
            let mut twist = heightmap.max_texel_twist(lo, hi) as f64;
            if terrain.sampling == Sampling::Bicubic {
                let second = heightmap.max_second_differences(lo, hi);
                twist = twist.max((second.axis + second.twist) as f64 / 2.0);
            }
            let at_one = texel_grid_deviation(twist * world_height, 1) / sigma;
            squares += region.pixels as f64 * at_one * at_one;
            pixels += region.pixels as f64;
        }
        if pixels > 0.0 {
            // The deviation falls as 1 / k^2: the k that brings the RMS within tolerance.
            let k = ((squares / pixels).sqrt() / tolerance_px).sqrt().ceil();
            needed = needed.max(k.clamp(1.0, u32::MAX as f64) as u32);
        }
    }
    needed
}
