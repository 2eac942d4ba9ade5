//! The scene as the prepass's rays see it, built at most once per run and only when a view
//! needs it (a mirror to trace, a sub-pixel object to check for occlusion).

use crate::scene::Scene;
use crate::trace::SceneGeometry;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// The cost of ray tracing in the prepass, reported in plans.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceStats {
    /// Rays cast against the BVH (mirrors under `traced`, occlusion of sub-pixel objects).
    pub rays: u64,
    /// Building the BVH of the scene (part of the prepass's `trace_ms`).
    pub bvh_ms: f64,
}

/// The prepass's ray-tracing scene, built on first use.
pub struct TracedScene<'a> {
    /// The scene it traces.
    pub scene: &'a Scene,
    built: Option<(SceneGeometry, Vec<ObjectExtent>)>,
    /// Rays traced so far and the BVH's build time.
    pub stats: TraceStats,
}

impl<'a> TracedScene<'a> {
    /// A traced scene whose BVH is not built yet.
    pub fn new(scene: &'a Scene) -> Self {
        Self {
            scene,
            built: None,
            stats: TraceStats::default(),
        }
    }

    /// The BVH of the scene as the prepass draws it, and every object's extent.
    pub fn geometry(&mut self) -> (&SceneGeometry, &[ObjectExtent]) {
        let (scene, stats) = (self.scene, &mut self.stats);
        let (geometry, extents) = self.built.get_or_insert_with(|| {
            let start = std::time::Instant::now();
            let geometry = SceneGeometry::prepass_proxy(scene);
            stats.bvh_ms += super::gpu::elapsed_ms(start);
            let extents = object_extents(scene, &geometry);
            (geometry, extents)
        });
        (geometry, extents)
    }
}

/// Per object, what the heuristics need: the longest side of its bounding box and its mean
/// in-plane gradient of u and of v (UV units per world unit), weighted by area, over triangles
/// with a UV mapping: the texel density of a uniform layout of its UVs. (The extreme triangle
/// would let one sliver of an atlas decide.)
#[derive(Debug, Clone, Copy, Default)]
pub struct ObjectExtent {
    /// Diagonal of the object's world bounding box.
    pub size: f32,
    /// Mean UV units per world unit along u and v.
    pub uv_density: Vec2,
}

/// Every object's extent, in scene order.
pub fn object_extents(scene: &Scene, geometry: &SceneGeometry) -> Vec<ObjectExtent> {
    let n = scene.objects.len();
    let mut bounds = vec![(Vec3::INFINITY, Vec3::NEG_INFINITY); n];
    let mut weighted = vec![(Vec2::ZERO, 0.0f32); n];
    for t in 0..geometry.triangle_count() {
        let s = geometry.shading(t);
        let o = s.object as usize;
        let [a, b, c] = geometry.triangle(t);
        for p in [a, b, c] {
            bounds[o] = (bounds[o].0.min(p), bounds[o].1.max(p));
        }
        let gradient = Vec2::new(s.grad_u.length(), s.grad_v.length());
        let area = 0.5 * (b - a).cross(c - a).length();
        if gradient.x > 0.0 && gradient.y > 0.0 && area.is_finite() {
            weighted[o].0 += gradient * area;
            weighted[o].1 += area;
        }
    }
    bounds
        .iter()
        .zip(weighted)
        .map(|(&(lo, hi), (sum, area))| ObjectExtent {
            size: (hi - lo).max_element().max(0.0),
            uv_density: if area > 0.0 { sum / area } else { Vec2::ZERO },
        })
        .collect()
}
