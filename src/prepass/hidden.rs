//! Hidden ground: terrain in the view that no pixel shows, because nearer ground covers it.
//!
//! Left at `min_level`, such a leaf's mesh is coarse, and a coarse mesh strays from the surface:
//! measured on the ground fixture, level-0 triangles behind the Himalaya's ridge line rose
//! through it into the sky, an error no finer target removed. So every terrain leaf whose
//! bounding box lies in front of the eye and overlaps the frame, but left no footprint, gets one,
//! source [`Source::Hidden`]: a rendered pixel's width `sigma` at the box's nearest depth (what
//! it would need if it were seen facing the camera there), loosened by its *cover margin* `m`,
//! how far the top of its box must rise before the eye sees it (bisected with rays towards five
//! points of the box's top). Its mesh may stray `m + pixel_error * sigma`, that is a footprint of
//! `sigma + m / pixel_error`: where it rises into view, it is then within the plan's pixel error
//! of the line the cover hides it behind. Ground deep below its cover stays nearly as coarse as
//! unseen ground; ground just below a ridge line is planned like the ridge. Ground behind the
//! camera or outside the frame stays unseen.

use super::draw::Bounds;
use super::footprints::{Footprints, Source};
use super::subpixel::{in_view, SubpixelView};
use super::traced::TracedScene;
use crate::scene::{Geometry, SceneGeometry};
use glam::Vec3;
use rayon::prelude::*;

/// Bisection steps of a cover margin: the margin to 1/4096 of the search height.
const MARGIN_STEPS: u32 = 12;

pub fn hidden_ground(
    traced: &mut TracedScene,
    bounds: &[Vec<Option<Bounds>>],
    seen: &[Footprints],
    view: &SubpixelView,
) -> Footprints {
    let scene = traced.scene;
    let mut out = Footprints::new(Source::Hidden);
    let mut has_footprint: Vec<Vec<bool>> = bounds.iter().map(|b| vec![false; b.len()]).collect();
    for id in seen.iter().flat_map(|set| &set.ids) {
        if let Some(o) = (id[0] as usize).checked_sub(1) {
            if let Some(slot) = has_footprint[o].get_mut(id[1] as usize) {
                *slot = true;
            }
        }
    }
    let mut candidates = Vec::new();
    for (o, leaves) in bounds.iter().enumerate() {
        let Geometry::Terrain(terrain) = &scene.objects[o].geometry else {
            continue;
        };
        // The highest the terrain reaches: above it nothing is covered by it.
        let top = (leaves.iter().flatten())
            .map(|(_, hi)| hi.y)
            .fold(f32::NEG_INFINITY, f32::max)
            + terrain.height_scale.abs();
        for (leaf, bound) in leaves.iter().enumerate() {
            let Some((lo, hi)) = *bound else { continue };
            if has_footprint[o][leaf] {
                continue;
            }
            if let Some((nearest, _)) = in_view(lo, hi, view) {
                candidates.push((o, leaf as u32, lo, hi, top, nearest));
            }
        }
    }
    if candidates.is_empty() {
        return out;
    }
    let pixel_error = scene.plan.subdivision.pixel_error;
    let (geometry, _) = traced.geometry();
    let found: Vec<(usize, u32, f32, u64)> = candidates
        .par_iter()
        .map(|&(o, leaf, lo, hi, top, nearest)| {
            let sigma = nearest * view.pixel_at_unit_depth;
            let (margin, rays) = cover_margin(geometry, view.eye, lo, hi, top);
            (o, leaf, sigma + margin / pixel_error, rays)
        })
        .collect();
    for (o, leaf, sigma, rays) in found {
        out.push_isotropic(o, leaf, glam::Vec2::ZERO, sigma);
        traced.stats.rays += rays;
    }
    out
}

/// How far the top of the box `lo..hi` must rise (up to `top`) before the eye sees one of five
/// points of it (its top's corners and centre): the least over the points, and the rays cast.
fn cover_margin(geometry: &SceneGeometry, eye: Vec3, lo: Vec3, hi: Vec3, top: f32) -> (f32, u64) {
    let mut rays = 0;
    let mut covered = |p: Vec3| {
        rays += 1;
        let to = p - eye;
        let distance = to.length();
        geometry
            .intersect(eye, to / distance, 0.0)
            .is_some_and(|h| h.t < distance * (1.0 - 1e-4))
    };
    let centre = 0.5 * (lo + hi);
    let points = [
        Vec3::new(lo.x, hi.y, lo.z),
        Vec3::new(hi.x, hi.y, lo.z),
        Vec3::new(lo.x, hi.y, hi.z),
        Vec3::new(hi.x, hi.y, hi.z),
        Vec3::new(centre.x, hi.y, centre.z),
    ];
    let reach = (top - hi.y).max(0.0);
    let mut margin = reach;
    for p in points {
        if !covered(p) {
            return (0.0, rays);
        }
        // Bisect the height at which the point comes into view, below the current least.
        if covered(p + Vec3::Y * margin) {
            continue;
        }
        let (mut below, mut above) = (0.0, margin);
        for _ in 0..MARGIN_STEPS {
            let mid = 0.5 * (below + above);
            if covered(p + Vec3::Y * mid) {
                below = mid;
            } else {
                above = mid;
            }
        }
        margin = below;
    }
    (margin, rays)
}
