//! Pinhole cameras and their wgpu-convention projection (clip z in [0, 1]).

use anyhow::{bail, Result};
use glam::{Mat4, Vec2, Vec3};

/// A view: pinhole camera looking from `eye` at `target`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Position, world space.
    pub eye: Vec3,
    /// The point looked at.
    pub target: Vec3,
    /// Up direction.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Near clip distance.
    pub near: f32,
    /// Far clip distance.
    pub far: f32,
}

impl Camera {
    /// Checks the camera describes a real view; `what` names it in errors.
    pub fn validate(&self, what: &str) -> Result<()> {
        let finite = [self.eye, self.target, self.up]
            .iter()
            .all(|v| v.is_finite())
            && self.fov_y_deg.is_finite()
            && self.near.is_finite()
            && self.far.is_finite();
        if !finite {
            bail!("{what}: every number must be finite");
        }
        let forward = self.target - self.eye;
        if forward.length_squared() == 0.0 {
            bail!("{what}: eye and target are the same point");
        }
        if self.up.cross(forward).length_squared() <= 1e-12 * forward.length_squared() {
            bail!("{what}: up is zero or parallel to the view direction");
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            bail!(
                "{what}: fov_y_deg must be in (0, 180), got {}",
                self.fov_y_deg
            );
        }
        if !(self.near > 0.0 && self.far > self.near) {
            bail!(
                "{what}: need 0 < near < far, got near {} far {}",
                self.near,
                self.far
            );
        }
        Ok(())
    }

    /// World to clip space for an image of the given aspect (width / height).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        self.widened_view_proj(aspect, Vec2::ONE)
    }

    /// World to clip space for the image widened by `widen` per axis (the ratio of the widened
    /// to the original image size, at the same angle per pixel): the guard band's projection.
    pub fn widened_view_proj(&self, aspect: f32, widen: Vec2) -> Mat4 {
        // wgpu's NDC is y-up with z in [0, 1]: the DirectX convention.
        let view = glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up);
        let tan_half = (self.fov_y_deg.to_radians() * 0.5).tan() * widen.y;
        let proj = glam::camera::rh::proj::directx::perspective(
            2.0 * tan_half.atan(),
            aspect * widen.x / widen.y,
            self.near,
            self.far,
        );
        proj * view
    }
}
