//! Objects seen in mirrors: footprints for what a raster pass cannot see.
//!
//! Under `traced`, every prepass pixel of a reflective material sends a ray from the camera
//! through its centre with four neighbours half a *rendered* pixel to each side (a finite-difference
//! ray differential, Igehy 1999). The centre ray is traced against the scene's BVH (`obvhs`); the
//! neighbours are carried to the plane of the triangle it hits and reflected about the normal
//! interpolated there, so a curved mirror spreads them and a flat one does not. At every hit
//! after a bounce the neighbours' UV and position differences are the footprint's derivatives,
//! exactly what a raster pixel stores, and the next mirror bounces again, up to `max_bounces`.
//! A glass pane in a reflection is recorded and passed (up to [`MAX_PANES`]); what lies behind
//! it is widened by `refraction_blur` per pane, as behind glass seen directly.
//! Mirrors are two-sided, as in the evaluation renderer: flipped normals reflect the same way.
//!
//! `screen-cap` and `largest-mirror` are the paper's heuristics: when a view shows a mirror, each
//! object the view does not otherwise show gets one synthetic footprint per region, of the world
//! size one rendered pixel would have if the object filled the screen (`screen-cap`), or of the
//! largest visible mirror's finest pixel (`largest-mirror`).

use super::footprints::{Footprints, Source};
use super::traced::{ObjectExtent, TracedScene};
use super::{jacobian_singular_values, Frame};
use crate::scene::{ReflectionPolicy, Resolution, Scene};
use crate::trace::{interpolate, Hit, SceneGeometry};
use glam::{Mat4, Vec2, Vec3, Vec4};
use rayon::prelude::*;

/// How one view's raster pixels become rays.
#[derive(Debug, Clone, Copy)]
pub struct ViewRays {
    /// The camera's position.
    pub eye: Vec3,
    /// The camera's near clip distance.
    pub near: f32,
    /// Inverse of the (guard-band widened) projection the raster used.
    pub inverse_view_proj: Mat4,
    /// Raster size (with the guard band).
    pub size: [u32; 2],
    /// One rendered pixel in normalized device coordinates, per axis.
    pub rendered_pixel_ndc: Vec2,
}

impl ViewRays {
    /// Normalized device coordinates of raster pixel `(x, y)`'s centre.
    pub fn pixel_ndc(&self, x: u32, y: u32) -> Vec2 {
        Vec2::new(
            2.0 * (x as f32 + 0.5) / self.size[0] as f32 - 1.0,
            1.0 - 2.0 * (y as f32 + 0.5) / self.size[1] as f32,
        )
    }

    /// The ray from the eye through `ndc`: origin and unit direction.
    pub fn ray_through(&self, ndc: Vec2) -> (Vec3, Vec3) {
        let p = self.inverse_view_proj * Vec4::new(ndc.x, ndc.y, 0.0, 1.0);
        (self.eye, (p.truncate() / p.w - self.eye).normalize())
    }
}

/// Whether the id target's value (object index + 1, 0 for background) is a mirror.
fn shows_a_mirror(scene: &Scene, id: u32) -> bool {
    id != 0 && scene.materials[scene.objects[id as usize - 1].material].reflective
}

/// Centre ray and its four neighbours: +x, -x, +y, -y half a rendered pixel away.
type Bundle = [(Vec3, Vec3); 5];

/// Glass panes a ray passes through, in front of the mirror and again in each reflection.
const MAX_PANES: u32 = 8;

/// Traced footprints of every reflective pixel of `frames` (one view's passes), and the number
/// of rays cast against the BVH.
fn traced_footprints(
    scene: &Scene,
    geometry: &SceneGeometry,
    frames: &[&Frame],
    view: &ViewRays,
    max_bounces: u32,
) -> (Footprints, u64) {
    let pixels: Vec<(u32, u32)> = frames
        .iter()
        .flat_map(|f| {
            (0..f.ids.len() as u32)
                .filter(|&i| shows_a_mirror(scene, f.ids[i as usize][0]))
                .map(|i| (i, f.ids[i as usize][0]))
        })
        .collect();
    let chunks: Vec<(Footprints, u64)> = pixels
        .par_chunks(256)
        .map(|chunk| {
            let mut out = Footprints::new(Source::Reflection);
            let mut rays = 0;
            for &(i, object) in chunk {
                let (x, y) = (i % view.size[0], i / view.size[0]);
                rays += trace_pixel(scene, geometry, view, [x, y], object, max_bounces, &mut out);
            }
            (out, rays)
        })
        .collect();
    Footprints::gather(Source::Reflection, chunks)
}

/// Follows one pixel's bundle through up to `max_bounces` mirrors; returns the rays cast.
fn trace_pixel(
    scene: &Scene,
    geometry: &SceneGeometry,
    view: &ViewRays,
    [x, y]: [u32; 2],
    pixel_object: u32,
    max_bounces: u32,
    out: &mut Footprints,
) -> u64 {
    let ndc = view.pixel_ndc(x, y);
    let half = 0.5 * view.rendered_pixel_ndc;
    let offsets = [
        Vec2::ZERO,
        Vec2::new(half.x, 0.0),
        Vec2::new(-half.x, 0.0),
        Vec2::new(0.0, half.y),
        Vec2::new(0.0, -half.y),
    ];
    let mut bundle: Bundle = offsets.map(|o| view.ray_through(ndc + o));
    let mut rays = 0;
    let mut t_min = view.near;
    let mut bounces = 0;
    // Panes passed after a bounce, and the widening they add (as behind glass seen directly).
    let (mut panes, mut blur) = (0, 1.0);
    loop {
        // The raster pixel showed a mirror; the primary ray may first meet glass in front of it.
        let mut hit = None;
        for _ in 0..MAX_PANES {
            rays += 1;
            let Some(h) = geometry.intersect(bundle[0].0, bundle[0].1, t_min) else {
                break;
            };
            let object = geometry.shading(h.triangle).object;
            let glass = scene.materials[scene.objects[object as usize].material].transparent;
            if bounces == 0 && object + 1 != pixel_object && glass {
                t_min = h.t * (1.0 + 1e-5) + 1e-6;
                continue;
            }
            hit = Some(h);
            break;
        }
        let Some(hit) = hit else { return rays };
        let shading = geometry.shading(hit.triangle);
        if bounces == 0 && shading.object + 1 != pixel_object {
            return rays; // a silhouette pixel: the ray found another object
        }
        let Some(points) = on_plane(geometry, &hit, &bundle) else {
            return rays;
        };
        if bounces > 0 {
            record(&shading, &points, blur, out);
        }
        let material = &scene.materials[scene.objects[shading.object as usize].material];
        if bounces > 0 && material.transparent && !material.reflective {
            // A pane in the reflection: what lies behind it is seen through it.
            if panes == MAX_PANES {
                return rays;
            }
            panes += 1;
            blur *= scene.plan.transparency.refraction_blur;
            t_min = hit.t * (1.0 + 1e-5) + 1e-6;
            continue;
        }
        if !material.reflective || bounces >= max_bounces {
            return rays;
        }
        let facing = if shading.normal.dot(bundle[0].1) > 0.0 {
            -1.0
        } else {
            1.0
        };
        for (k, (origin, direction)) in bundle.iter_mut().enumerate() {
            let (p, bary) = points[k];
            let n = (interpolate(bary, shading.corner_normals) * facing).normalize_or_zero();
            let n = if n == Vec3::ZERO {
                shading.normal * facing
            } else {
                n
            };
            *direction = (*direction - 2.0 * direction.dot(n) * n).normalize_or_zero();
            *origin = p;
        }
        let scale = 1.0 + bundle[0].0.abs().max_element();
        bundle[0].0 += shading.normal * facing * (1e-4 * scale);
        t_min = 0.0;
        bounces += 1;
    }
}

/// Where each ray of the bundle meets the plane of the hit triangle, with its barycentrics
/// (corners 1 and 2); `None` when one runs parallel to it.
fn on_plane(geometry: &SceneGeometry, hit: &Hit, bundle: &Bundle) -> Option<[(Vec3, Vec2); 5]> {
    let [a, b, c] = geometry.triangle(hit.triangle);
    let n = (b - a).cross(c - a);
    let (e1, e2) = (b - a, c - a);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    let mut out = [(Vec3::ZERO, Vec2::ZERO); 5];
    for (k, &(origin, direction)) in bundle.iter().enumerate() {
        let p = if k == 0 {
            origin + direction * hit.t
        } else {
            let t = (a - origin).dot(n) / direction.dot(n);
            origin + direction * t
        };
        let (d1, d2) = (e1.dot(p - a), e2.dot(p - a));
        let bary = Vec2::new((d1 * g22 - d2 * g12) / det, (d2 * g11 - d1 * g12) / det);
        if !(p.is_finite() && bary.is_finite()) {
            return None;
        }
        out[k] = (p, bary);
    }
    Some(out)
}

/// The footprint of a hit from its bundle: central differences one rendered pixel wide, widened
/// by `blur` (the panes the bundle passed).
fn record(
    shading: &crate::trace::TriangleShading,
    points: &[(Vec3, Vec2); 5],
    blur: f32,
    out: &mut Footprints,
) {
    let uv = |k: usize| interpolate(points[k].1, shading.uvs);
    let (du_dx, du_dy) = (uv(1) - uv(2), uv(3) - uv(4));
    let (dp_dx, dp_dy) = (points[1].0 - points[2].0, points[3].0 - points[4].0);
    let derivatives = [du_dx.x, du_dx.y, du_dy.x, du_dy.y].map(|d| d * blur);
    let world = jacobian_singular_values(dp_dx.to_array(), dp_dy.to_array()).map(|w| w * blur);
    if derivatives.iter().chain(&world).all(|v| v.is_finite()) {
        out.push([shading.object + 1, shading.region], derivatives, world);
    }
}

/// The paper's two reflection policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heuristic {
    ScreenCap,
    LargestMirror,
}

/// The heuristic footprints of one view under `policy`, from
/// the footprints its passes saw; empty when the view shows no mirror.
pub fn heuristic(
    scene: &Scene,
    extents: &[ObjectExtent],
    policy: Heuristic,
    seen: &[Footprints],
    render: Resolution,
) -> Footprints {
    let mut out = Footprints::new(Source::Reflection);
    let n = scene.objects.len();
    let mut samples = vec![0u64; n];
    let mut finest = vec![f32::INFINITY; n];
    for set in seen {
        for (id, w) in set.ids.iter().zip(&set.world_footprint) {
            if let Some(o) = (id[0] as usize).checked_sub(1) {
                samples[o] += 1;
                if w[0].is_finite() && w[0] > 0.0 {
                    finest[o] = finest[o].min(w[0]);
                }
            }
        }
    }
    let is_mirror = |o: usize| scene.materials[scene.objects[o].material].reflective;
    let largest = (0..n)
        .filter(|&o| is_mirror(o) && samples[o] > 0)
        .max_by_key(|&o| (samples[o], std::cmp::Reverse(o)));
    let Some(largest) = largest else { return out };
    let long_side = render.width.max(render.height) as f32;
    for o in (0..n).filter(|&o| samples[o] == 0) {
        let sigma = match policy {
            Heuristic::ScreenCap => extents[o].size / long_side,
            Heuristic::LargestMirror => finest[largest],
        };
        if !(sigma.is_finite() && sigma > 0.0) {
            continue;
        }
        for r in 0..scene.objects[o].leaf_count() as u32 {
            out.push_isotropic(o, r, extents[o].uv_density, sigma);
        }
    }
    out
}

/// The reflection footprints of one view, from its raster `frames` and the footprints `seen` in
/// them; the scene's BVH is built (once per run) only when the view shows a mirror.
pub fn reflections(
    traced: &mut TracedScene,
    frames: &[&Frame],
    seen: &[Footprints],
    view: &ViewRays,
) -> Footprints {
    let scene = traced.scene;
    let shows_mirror = frames
        .iter()
        .any(|f| f.ids.iter().any(|id| shows_a_mirror(scene, id[0])));
    if !shows_mirror {
        return Footprints::new(Source::Reflection);
    }
    let settings = scene.plan.reflections;
    let (geometry, extents) = traced.geometry();
    let heuristic = |h| self::heuristic(scene, extents, h, seen, scene.render);
    match settings.policy {
        ReflectionPolicy::Traced => {
            let (footprints, rays) =
                traced_footprints(scene, geometry, frames, view, settings.max_bounces);
            traced.stats.rays += rays;
            footprints
        }
        ReflectionPolicy::ScreenCap => heuristic(Heuristic::ScreenCap),
        ReflectionPolicy::LargestMirror => heuristic(Heuristic::LargestMirror),
    }
}
