//! glTF perspective cameras into views: the camera looks down its node's -Z with +Y up.

use super::super::Camera;
use super::{for_each_node, node_label};
use anyhow::{bail, Result};
use glam::{Mat4, Vec3};

/// Far clip for cameras without `zfar` (glTF's infinite projection).
const INFINITE_FAR: f32 = 1.0e6;

/// Every camera node of the default scene, in node order, with its name (the camera's, else the
/// node's, else `camera N`).
pub(super) fn import(document: &gltf::Document, transform: Mat4) -> Result<Vec<(Camera, String)>> {
    let mut views = Vec::new();
    for_each_node(document, transform, |node, world| {
        let Some(camera) = node.camera() else {
            return Ok(());
        };
        let name = camera
            .name()
            .or(node.name())
            .map_or(format!("camera {}", camera.index()), str::to_string);
        let gltf::camera::Projection::Perspective(p) = camera.projection() else {
            bail!(
                "{}: camera {name:?} is orthographic; lodplan plans perspective views",
                node_label(node)
            );
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let view = Camera {
            eye,
            target: eye + world.transform_vector3(-Vec3::Z),
            up: world.transform_vector3(Vec3::Y),
            fov_y_deg: p.yfov().to_degrees(),
            near: p.znear(),
            far: p.zfar().unwrap_or(INFINITE_FAR),
        };
        view.validate(&format!("{}: camera {name:?}", node_label(node)))?;
        views.push((view, name));
        Ok(())
    })?;
    Ok(views)
}
