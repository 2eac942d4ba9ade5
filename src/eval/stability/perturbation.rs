//! The perturbation sweep: every camera moved and turned a hair.
use super::{plan, with_cameras, PlanDistance};
use crate::prepass::{Backend, DrawList};
use crate::scene::{Camera, Scene};
use anyhow::Result;
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// One perturbed view against the unperturbed plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Perturbed {
    /// The camera perturbed.
    pub camera: String,
    /// What changed, in words.
    pub change: String,
    /// Its plan's distance from the unperturbed one.
    pub distance: PlanDistance,
}

/// The perturbation sweep: every camera moved and turned a little.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerturbationSweep {
    /// World length of the moves: 0.1 % of the scene's bounding-box diagonal.
    pub step: f32,
    /// Turn applied, degrees.
    pub turn_deg: f32,
    /// Every perturbed view.
    pub cases: Vec<Perturbed>,
    /// The largest distance over the cases.
    pub worst: PlanDistance,
}

pub(super) fn perturbation(
    scene: &Scene,
    backend: &Backend,
    step: &dyn Fn(&str),
) -> Result<PerturbationSweep> {
    let base = plan(scene, backend)?;
    step("perturbation: base");
    let bounds = DrawList::from_scene(scene).region_bounds(scene);
    let (lo, hi) = bounds
        .iter()
        .flatten()
        .flatten()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), b| {
            (lo.min(b.0), hi.max(b.1))
        });
    let size = if lo.is_finite() {
        (hi - lo).length()
    } else {
        1.0
    };
    let (move_by, turn_deg) = (0.001 * size, 0.1f32);
    let mut cases = Vec::new();
    for (c, camera) in scene.cameras.iter().enumerate() {
        let forward = (camera.target - camera.eye).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        let moved = |d: Vec3| Camera {
            eye: camera.eye + d,
            target: camera.target + d,
            ..*camera
        };
        let turned = |axis: Vec3, deg: f32| Camera {
            target: camera.eye
                + Quat::from_axis_angle(axis, deg.to_radians()) * (camera.target - camera.eye),
            ..*camera
        };
        let changes = [
            ("+x", moved(Vec3::X * move_by)),
            ("-x", moved(-Vec3::X * move_by)),
            ("+y", moved(Vec3::Y * move_by)),
            ("-y", moved(-Vec3::Y * move_by)),
            ("+z", moved(Vec3::Z * move_by)),
            ("-z", moved(-Vec3::Z * move_by)),
            ("yaw +", turned(up, turn_deg)),
            ("yaw -", turned(up, -turn_deg)),
            ("pitch +", turned(right, turn_deg)),
            ("pitch -", turned(right, -turn_deg)),
        ];
        for (change, perturbed) in changes {
            let mut cameras: Vec<(Camera, String)> = scene
                .cameras
                .iter()
                .copied()
                .zip(scene.camera_names.clone())
                .collect();
            cameras[c].0 = perturbed;
            let p = plan(&with_cameras(scene, cameras), backend)?;
            step("perturbation");
            cases.push(Perturbed {
                camera: scene.camera_names[c].clone(),
                change: change.to_string(),
                distance: PlanDistance::between(&base, &p),
            });
        }
    }
    let worst = cases
        .iter()
        .fold(PlanDistance::default(), |w, c| PlanDistance {
            levels: w.levels.max(c.distance.levels),
            octaves: w.octaves.max(c.distance.octaves),
        });
    Ok(PerturbationSweep {
        step: move_by,
        turn_deg,
        cases,
        worst,
    })
}
