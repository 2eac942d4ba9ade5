//! Hidden ground: terrain in the view that no pixel shows, because nearer ground covers it.
//!
//! Left at `min_level`, such a leaf's mesh is coarse, and a coarse mesh strays from the surface:
//! measured on the ground fixture, level-0 triangles behind the Himalaya's ridge line rose
//! through it into the sky, an error no finer target removed. So every terrain leaf whose
//! bounding box lies in front of the eye and overlaps the frame, but left no footprint, gets one,
//! source [`Source::Hidden`]: a rendered pixel's width `sigma` at the box's nearest depth (what
//! it would need if it were seen facing the camera there), loosened by its *cover margin* `m`,
//! how far the top of its box must rise before the eye sees it in the frame (bisected with rays
//! towards five points of that top: its corners and centre; the leaf's highest point may lie
//! anywhere under it). Its mesh may stray `m + pixel_error * sigma`, that is a footprint of
//! `sigma + m / pixel_error`: where it rises into view, it is then within the plan's pixel error
//! of the line the cover hides it behind. Ground deep below its cover stays nearly as coarse as
//! unseen ground; ground just below a ridge line is planned like the ridge. The same margin
//! covers ground whose box reaches into the frame but whose surface lies just outside it, so a
//! leaf's footprint changes continuously as the camera moves. Ground behind the camera or
//! wholly outside the frame, and ground that would not come into view even at the terrain's
//! highest point, stays unseen.

use super::draw::Bounds;
use super::footprints::{Footprints, Source};
use super::subpixel::{in_view, with_footprints, SubpixelView};
use super::traced::TracedScene;
use crate::scene::Geometry;
use crate::trace::SceneGeometry;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Bisection steps of a cover margin: the margin to 1/4096 of the search height.
const MARGIN_STEPS: u32 = 12;

/// Footprints of the terrain leaves in each view's frame that nearer ground covers.
pub fn hidden_ground(
    traced: &mut TracedScene,
    bounds: &[Vec<Option<Bounds>>],
    seen: &[Footprints],
    view: &SubpixelView,
) -> Footprints {
    let scene = traced.scene;
    let mut out = Footprints::new(Source::Hidden);
    let has_footprint = with_footprints(bounds, seen);
    let mut candidates = Vec::new();
    for (o, leaves) in bounds.iter().enumerate() {
        if !matches!(scene.objects[o].geometry, Geometry::Terrain(_)) {
            continue;
        }
        // The highest the terrain reaches: above it nothing is covered by it.
        let top = (leaves.iter().flatten())
            .map(|(_, hi)| hi.y)
            .fold(f32::NEG_INFINITY, f32::max);
        for (leaf, bound) in leaves.iter().enumerate() {
            let Some((lo, hi)) = *bound else { continue };
            if has_footprint[o][leaf] {
                continue;
            }
            if let Some((nearest, _)) = in_view(lo, hi, view) {
                // The leaf's highest point may lie anywhere in it: its box's top, at the
                // corners and the centre.
                let c = 0.5 * (lo + hi);
                let points = [
                    (lo.x, lo.z),
                    (hi.x, lo.z),
                    (lo.x, hi.z),
                    (hi.x, hi.z),
                    (c.x, c.z),
                ]
                .map(|(x, z)| Vec3::new(x, hi.y, z));
                candidates.push((o, leaf as u32, points, top, nearest));
            }
        }
    }
    if candidates.is_empty() {
        return out;
    }
    let pixel_error = scene.plan.subdivision.pixel_error;
    let (geometry, _) = traced.geometry();
    let found: Vec<(usize, u32, Option<f32>, u64)> = candidates
        .par_iter()
        .map(|&(o, leaf, points, top, nearest)| {
            let sigma = nearest * view.pixel_at_unit_depth;
            let (margin, rays) = cover_margin(geometry, view, &points, top);
            (o, leaf, margin.map(|m| sigma + m / pixel_error), rays)
        })
        .collect();
    for (o, leaf, sigma, rays) in found {
        if let Some(sigma) = sigma {
            out.push_isotropic(o, leaf, Vec2::ZERO, sigma);
        }
        traced.stats.rays += rays;
    }
    out
}

/// How far the least of `points` must rise before the eye sees it in the frame,
/// and the rays cast; `None` when none comes into view below `top`, the terrain's highest
/// point (a mesh whose vertices lie on the surface never rises above it). Continuous in the
/// camera: ground just below a ridge line, or just below the frame's edge, has a small margin,
/// ground deep behind either a large one.
fn cover_margin(
    geometry: &SceneGeometry,
    view: &SubpixelView,
    points: &[Vec3],
    top: f32,
) -> (Option<f32>, u64) {
    let mut rays = 0;
    let mut visible = |p: Vec3| {
        let clip = view.view_proj * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        if !(clip.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0) {
            return false;
        }
        rays += 1;
        let to = p - view.eye;
        let distance = to.length();
        !geometry
            .intersect(view.eye, to / distance, 0.0)
            .is_some_and(|h| h.t < distance * (1.0 - 1e-4))
    };
    let mut margin: Option<f32> = None;
    for &p in points {
        if visible(p) {
            return (Some(0.0), rays);
        }
        // Bisect the height at which the point comes into view, below the current least.
        let reach = margin.unwrap_or(top - p.y).max(0.0);
        if !visible(p + Vec3::Y * reach) {
            continue;
        }
        let (mut hidden, mut seen) = (0.0, reach);
        for _ in 0..MARGIN_STEPS {
            let mid = 0.5 * (hidden + seen);
            if visible(p + Vec3::Y * mid) {
                seen = mid;
            } else {
                hidden = mid;
            }
        }
        margin = Some(hidden);
    }
    (margin, rays)
}
