//! Hidden ground: terrain in the view that no pixel shows, because nearer ground covers it.
//!
//! Left at `min_level`, such a leaf's mesh is coarse, and a coarse mesh strays from the surface:
//! measured on the ground fixture, level-0 triangles behind the Himalaya's ridge line rose
//! through it into the sky, an error no finer target removed. So every terrain leaf whose
//! bounding box lies in front of the eye and overlaps the frame, but left no footprint, gets one:
//! a rendered pixel's width at the box's nearest depth (what it would need if it were seen
//! facing the camera there), source [`Source::Hidden`]. Where it rises into view, it is then
//! within the plan's pixel error of the true surface, which lies behind the cover. Ground
//! behind the camera or outside the frame stays unseen.

use super::draw::Bounds;
use super::footprints::{Footprints, Source};
use super::subpixel::{in_view, SubpixelView};
use crate::scene::{Geometry, Scene};

pub fn hidden_ground(
    scene: &Scene,
    bounds: &[Vec<Option<Bounds>>],
    seen: &[Footprints],
    view: &SubpixelView,
) -> Footprints {
    let mut out = Footprints::new(Source::Hidden);
    let mut has_footprint: Vec<Vec<bool>> = bounds.iter().map(|b| vec![false; b.len()]).collect();
    for id in seen.iter().flat_map(|set| &set.ids) {
        if let Some(o) = (id[0] as usize).checked_sub(1) {
            if let Some(slot) = has_footprint[o].get_mut(id[1] as usize) {
                *slot = true;
            }
        }
    }
    for (o, leaves) in bounds.iter().enumerate() {
        if !matches!(scene.objects[o].geometry, Geometry::Terrain(_)) {
            continue;
        }
        for (leaf, bound) in leaves.iter().enumerate() {
            let Some((lo, hi)) = *bound else { continue };
            if has_footprint[o][leaf] {
                continue;
            }
            if let Some((nearest, _)) = in_view(lo, hi, view) {
                let sigma = nearest * view.pixel_at_unit_depth;
                out.push_isotropic(o, leaf as u32, glam::Vec2::ZERO, sigma);
            }
        }
    }
    out
}
