//! Objects a raster pass misses: smaller or thinner than a pixel, they can fall between pixel
//! centres and leave no footprint at all, though the render at full resolution shows them.
//!
//! Per view, every object (and every terrain region) that left no footprint, lies wholly in
//! front of the camera, overlaps the (guard-band) frame and projects to less than
//! [`THIN_PIXELS`] raster pixels along some screen axis is a candidate; one ray from the eye
//! towards the centre of its bounding box tells whether another object hides it. A visible
//! candidate gets one footprint:
//! a rendered pixel's width at its bounding box's nearest depth, with its mean UV density. That
//! is what a facing surface at that depth needs, so the requirement is conservative (at least
//! what any of its pixels would ask) and an object shrinking below a pixel is never lost.

use super::draw::{clip_to_pixels, Bounds};
use super::footprints::{Footprints, Source};
use super::traced::TracedScene;
use glam::{Mat4, Vec3, Vec4};

/// Screen extent (raster pixels) below which an object may slip between pixel centres.
pub const THIN_PIXELS: f32 = 2.0;

/// What the check needs of one view.
#[derive(Debug, Clone, Copy)]
pub struct SubpixelView {
    /// The camera's position.
    pub eye: Vec3,
    /// The view-projection the raster used.
    pub view_proj: Mat4,
    /// Raster size with the guard band.
    pub size: [u32; 2],
    /// World length of one rendered pixel at unit depth: `2 tan(fov / 2) / H_render`.
    pub pixel_at_unit_depth: f32,
}

/// Footprints for the objects and regions of each view that are thinner than 2 raster pixels and left none.
pub fn subpixel_footprints(
    traced: &mut TracedScene,
    bounds: &[Vec<Option<Bounds>>],
    seen: &[Footprints],
    view: &SubpixelView,
) -> Footprints {
    let mut out = Footprints::new(Source::Direct);
    let has_footprint = with_footprints(bounds, seen);
    let mut rays = 0;
    for (o, regions) in bounds.iter().enumerate() {
        for (r, bound) in regions.iter().enumerate() {
            let Some((lo, hi)) = *bound else { continue };
            if has_footprint[o][r] {
                continue;
            }
            let Some(nearest) = thin_in_view(lo, hi, view) else {
                continue;
            };
            let (geometry, extents) = traced.geometry();
            let centre = 0.5 * (lo + hi);
            let to_centre = centre - view.eye;
            let reach = to_centre.length() - 0.5 * (hi - lo).length();
            rays += 1;
            // Only other objects count as cover: a terrain region behind a hill of its own
            // terrain is still planned (conservative).
            let hidden = geometry
                .intersect(view.eye, to_centre.normalize_or_zero(), 0.0)
                .is_some_and(|h| h.t < reach && geometry.shading(h.triangle).object as usize != o);
            if hidden {
                continue;
            }
            let sigma = nearest * view.pixel_at_unit_depth;
            out.push_isotropic(o, r as u32, extents[o].uv_density, sigma);
        }
    }
    traced.stats.rays += rays;
    out
}

/// Per object, per region (leaf), whether any of `seen` is a footprint of it.
pub(super) fn with_footprints(
    bounds: &[Vec<Option<Bounds>>],
    seen: &[Footprints],
) -> Vec<Vec<bool>> {
    let mut has: Vec<Vec<bool>> = bounds.iter().map(|b| vec![false; b.len()]).collect();
    for id in seen.iter().flat_map(|set| &set.ids) {
        if let Some(o) = (id[0] as usize).checked_sub(1) {
            if let Some(slot) = has[o].get_mut(id[1] as usize) {
                *slot = true;
            }
        }
    }
    has
}

/// The nearest depth of the box when it lies wholly in front of the eye, overlaps the frame,
/// and spans less than [`THIN_PIXELS`] along x or y; `None` otherwise.
fn thin_in_view(lo: Vec3, hi: Vec3, view: &SubpixelView) -> Option<f32> {
    let (nearest, extent) = in_view(lo, hi, view)?;
    (extent.x < THIN_PIXELS || extent.y < THIN_PIXELS).then_some(nearest)
}

/// The nearest depth and the screen extent (raster pixels) of the box when it lies wholly in
/// front of the eye and overlaps the frame; `None` otherwise.
pub(super) fn in_view(lo: Vec3, hi: Vec3, view: &SubpixelView) -> Option<(f32, glam::Vec2)> {
    let mut screen_lo = glam::Vec2::INFINITY;
    let mut screen_hi = glam::Vec2::NEG_INFINITY;
    let mut nearest = f32::INFINITY;
    for k in 0..8 {
        let corner = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let clip = view.view_proj * Vec4::from((corner, 1.0));
        if !(clip.w > 0.0 && clip.z >= 0.0) {
            return None; // crosses the near plane or lies behind the eye
        }
        let px = clip_to_pixels(clip, view.size);
        screen_lo = screen_lo.min(px);
        screen_hi = screen_hi.max(px);
        nearest = nearest.min(clip.w);
    }
    let [w, h] = view.size.map(|n| n as f32);
    let overlaps = screen_hi.x >= 0.0 && screen_hi.y >= 0.0 && screen_lo.x <= w && screen_lo.y <= h;
    (overlaps && nearest.is_finite()).then_some((nearest, screen_hi - screen_lo))
}
