//! The animation sweep: frame by frame along a camera path, and the union plan.
use super::{plan, with_cameras, PlanDistance};
use crate::lod::Plan;
use crate::prepass::Backend;
use crate::scene::{Camera, Geometry, Scene};
use anyhow::Result;
use glam::Quat;
use serde::{Deserialize, Serialize};

/// One frame of the camera path, planned alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnimationFrame {
    /// The frame's view name.
    pub camera: String,
    /// Its planned texture bytes.
    pub texture_bytes: u64,
    /// Its planned terrain triangles.
    pub terrain_triangles: u64,
    /// Against the frame before.
    pub distance: PlanDistance,
}

/// The animation sweep: every frame against the union plan of the whole path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnimationSweep {
    /// `camera_path` or `dolly` (synthesized from the first camera).
    pub path: String,
    /// Every frame, in time order.
    pub frames: Vec<AnimationFrame>,
    /// Texture bytes of the union plan.
    pub union_texture_bytes: u64,
    /// Terrain triangles of the union plan.
    pub union_terrain_triangles: u64,
    /// Leaves whose mesh density changed between consecutive frames, summed over frames.
    pub level_changes: u64,
    /// Texture-size changes between consecutive frames, summed over textures.
    pub texture_changes: u64,
    /// Of those, the ones that cross a power of two in width or height (a mip level a
    /// renderer would see appear or vanish).
    pub texture_octave_changes: u64,
}

/// The scene's camera-path samples, when it has a path.
pub(super) fn path_views(scene: &Scene) -> Option<Vec<(Camera, String)>> {
    let views: Vec<(Camera, String)> = (scene.cameras.iter().copied())
        .zip(scene.camera_names.iter().cloned())
        .filter(|(_, name)| name.starts_with("path "))
        .collect();
    (views.len() > 1).then_some(views)
}

/// `frames` views from the first camera: 20 % of the way to its target and 10 degrees around it.
fn dolly(scene: &Scene, frames: u32) -> Vec<(Camera, String)> {
    let first = scene.cameras[0];
    (0..frames.max(2))
        .map(|f| {
            let t = f as f32 / (frames.max(2) - 1) as f32;
            let arm = Quat::from_axis_angle(first.up.normalize(), (10.0 * t).to_radians())
                * (first.eye - first.target)
                * (1.0 - 0.2 * t);
            let camera = Camera {
                eye: first.target + arm,
                ..first
            };
            (camera, format!("frame {f}"))
        })
        .collect()
}

pub(super) fn animation(
    scene: &Scene,
    backend: &Backend,
    frames: u32,
    step: &dyn Fn(&str),
) -> Result<AnimationSweep> {
    let (path, views) = match path_views(scene) {
        Some(v) => ("camera_path", v),
        None => ("dolly", dolly(scene, frames)),
    };
    let triangles = |p: &Plan| -> u64 {
        (scene.objects.iter().zip(&p.objects))
            .map(|(o, op)| match &o.geometry {
                Geometry::Terrain(t) => crate::terrain::estimate_triangles(
                    t,
                    &op.levels(),
                    scene.plan.subdivision.scheme,
                ),
                Geometry::Mesh(_) => 0,
            })
            .sum()
    };
    let mut out = Vec::new();
    let mut previous: Option<Plan> = None;
    let (mut level_changes, mut texture_changes, mut texture_octave_changes) = (0, 0, 0);
    let octave = |n: u32| 31 - n.max(1).leading_zeros();
    for view in &views {
        let p = plan(&with_cameras(scene, vec![view.clone()]), backend)?;
        step("animation");
        let distance = previous
            .as_ref()
            .map_or_else(PlanDistance::default, |q| PlanDistance::between(q, &p));
        if let Some(q) = &previous {
            let scheme = scene.plan.subdivision.scheme;
            level_changes += (q.objects.iter().zip(&p.objects))
                .flat_map(|(a, b)| a.leaf_levels(scheme).into_iter().zip(b.leaf_levels(scheme)))
                .filter(|(r, s)| r != s)
                .count() as u64;
            for (t, u) in q.textures.iter().zip(&p.textures) {
                texture_changes += u64::from((t.width, t.height) != (u.width, u.height));
                texture_octave_changes += u64::from(
                    (octave(t.width), octave(t.height)) != (octave(u.width), octave(u.height)),
                );
            }
        }
        out.push(AnimationFrame {
            camera: view.1.clone(),
            texture_bytes: p.totals.texture_bytes,
            terrain_triangles: triangles(&p),
            distance,
        });
        previous = Some(p);
    }
    let union = plan(&with_cameras(scene, views), backend)?;
    step("animation: union");
    Ok(AnimationSweep {
        path: path.to_string(),
        frames: out,
        union_texture_bytes: union.totals.texture_bytes,
        union_terrain_triangles: triangles(&union),
        level_changes,
        texture_changes,
        texture_octave_changes,
    })
}
