//! Shadow casters: terrain that shadows what a camera sees, planned from the shadowed pixels.
//!
//! A caster's position error `d` (across the sun's rays) moves its shadow on a receiver of
//! normal `n` by up to `d / (n . l)`; for the shadow to stay within `pixel_error` rendered
//! pixels of a receiver pixel spanning `sigma`, the caster needs `d <= pixel_error * sigma *
//! (n . l)`. So every lit-facing raster pixel of a terrain traces one ray towards the sun; when
//! it meets a terrain, that caster's leaf gets a footprint of `sigma * max(n . l, MIN_COS)`,
//! source [`Source::Shadow`]. Pixels facing away from the sun are in their own shade: no caster
//! decides where that shadow falls.

use super::reflect::ViewRays;
use super::traced::TracedScene;
use super::{Footprints, Frame, Source};
use crate::scene::Geometry;
use rayon::prelude::*;

/// The least `n . l` the stretch of a grazing shadow is counted with: below it the caster
/// would need more than 4x the receiver's detail for a shadow edge that a sun of any real
/// angular size blurs anyway.
pub const MIN_COS: f32 = 0.25;

/// The casters of the shadows in `frame` (a view's opaque pixels), and the rays traced.
pub fn shadow_casters(
    traced: &mut TracedScene,
    frame: &Frame,
    view: &ViewRays,
) -> (Footprints, u64) {
    let scene = traced.scene;
    let lights = scene.lights;
    let is_terrain = |object: u32| {
        (object as usize)
            .checked_sub(1)
            .is_some_and(|o| matches!(scene.objects[o].geometry, Geometry::Terrain(_)))
    };
    let pixels: Vec<u32> = (0..frame.ids.len() as u32)
        .filter(|&i| is_terrain(frame.ids[i as usize][0]))
        .filter(|&i| {
            let sigma = frame.world_footprint[i as usize][0];
            sigma.is_finite() && sigma > 0.0
        })
        .collect();
    if !lights.has_sun() || pixels.is_empty() {
        return (Footprints::new(Source::Shadow), 0);
    }
    let (geometry, _) = traced.geometry();
    let l = lights.sun_direction;
    let chunks: Vec<(Footprints, u64)> = pixels
        .par_chunks(512)
        .map(|chunk| {
            let mut out = Footprints::new(Source::Shadow);
            let mut rays = 0;
            for &i in chunk {
                let (x, y) = (i % view.size[0], i / view.size[0]);
                let (origin, direction) = view.ray_through(view.pixel_ndc(x, y));
                rays += 1;
                let Some(hit) = geometry.intersect(origin, direction, view.near) else {
                    continue;
                };
                let shading = geometry.shading(hit.triangle);
                if shading.object + 1 != frame.ids[i as usize][0] {
                    continue;
                }
                let normal = if shading.normal.dot(direction) > 0.0 {
                    -shading.normal
                } else {
                    shading.normal
                };
                let cos = normal.dot(l);
                if cos <= 0.0 {
                    continue;
                }
                let point = origin + direction * hit.t;
                let offset = 1e-4 * (1.0 + point.abs().max_element());
                rays += 1;
                let Some(caster) = geometry.intersect(point + normal * offset, l, 0.0) else {
                    continue;
                };
                let caster = geometry.shading(caster.triangle);
                if !is_terrain(caster.object + 1) {
                    continue;
                }
                let sigma = frame.world_footprint[i as usize][0] * cos.max(MIN_COS);
                out.push([caster.object + 1, caster.region], [0.0; 4], [sigma, sigma]);
            }
            (out, rays)
        })
        .collect();
    Footprints::gather(Source::Shadow, chunks)
}
