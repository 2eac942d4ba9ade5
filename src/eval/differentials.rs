//! Ray differentials (Igehy 1999) for the mip-filtered referee's camera rays and what passes
//! straight through transparent layers: how a hit point and its UVs move per pixel step along x
//! and along y, so that a lookup picks its level as a GPU does, from the *longer* of the two
//! texel-space derivatives. A ray cone's level (one width, the UV map's area scale) is the
//! geometric mean of the two texel axes instead, and reads a level finer than the GPU (and the
//! prepass, which measures the GPU's derivatives) on a texture mapped denser along one axis.
//! Cones stay for what a mirror reflects, where a differential would need the normal's
//! derivatives.

use glam::{Mat2, Vec2, Vec3};

/// Derivatives of a ray's origin and unit direction per pixel step along x and along y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Differentials {
    pub origin: [Vec3; 2],
    pub direction: [Vec3; 2],
}

impl Differentials {
    /// A pinhole camera's ray through `through` (the unnormalised direction) whose image plane
    /// moves by `step_x` and `step_y` per pixel step (per ray's share of a pixel when a pixel
    /// has several rays): the derivatives of `through / |through|`.
    pub fn camera(through: Vec3, step_x: Vec3, step_y: Vec3) -> Self {
        let length = through.length();
        let unit = through / length;
        let normalised = |step: Vec3| (step - unit * unit.dot(step)) / length;
        Self {
            origin: [Vec3::ZERO; 2],
            direction: [normalised(step_x), normalised(step_y)],
        }
    }

    /// How the hit point of the ray `direction` at distance `t` on a surface of geometric normal
    /// `normal` moves per pixel step: transfer to the surface's tangent plane. The cosine is
    /// held away from 0 as the ray cone's is, so a grazing hit gives a long, finite footprint.
    pub fn at_hit(&self, direction: Vec3, t: f32, normal: Vec3) -> [Vec3; 2] {
        let cosine = direction.dot(normal);
        let cosine = if cosine < 0.0 {
            cosine.min(-1e-4)
        } else {
            cosine.max(1e-4)
        };
        [0, 1].map(|axis| {
            let moved = self.origin[axis] + t * self.direction[axis];
            moved - direction * (moved.dot(normal) / cosine)
        })
    }

    /// The differentials of a ray leaving `hit` (its [`Self::at_hit`]) in the same direction:
    /// what a transparent layer passes on.
    pub fn passed_through(&self, hit: [Vec3; 2]) -> Self {
        Self {
            origin: hit,
            direction: self.direction,
        }
    }
}

/// UV derivatives per pixel step from the hit's position derivatives and the triangle's
/// world-space UV gradients: columns are d(u, v)/dx and d(u, v)/dy.
pub(super) fn uv_jacobian(hit: [Vec3; 2], grad_u: Vec3, grad_v: Vec3) -> Mat2 {
    let [dx, dy] = hit;
    Mat2::from_cols(
        Vec2::new(grad_u.dot(dx), grad_v.dot(dx)),
        Vec2::new(grad_u.dot(dy), grad_v.dot(dy)),
    )
}

/// The level of detail a GPU selects on a `width` x `height` texture: log2 of the longer
/// texel-space derivative (`-inf`, level 0, where the UVs do not move).
pub(super) fn gpu_level(jacobian: Mat2, width: u32, height: u32) -> f32 {
    let texels = Mat2::from_diagonal(Vec2::new(width as f32, height as f32)) * jacobian;
    let longer = texels
        .x_axis
        .length_squared()
        .max(texels.y_axis.length_squared());
    0.5 * longer.log2()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at height h looking straight down at the plane z = 0 with UVs = world x, y: a
    /// pixel step of `s` on the image plane at distance 1 moves the hit by `h s`, and the level
    /// on an N-texel texture is log2(N h s). Tilted by 60 degrees about x, the step along y
    /// stretches by 1 / cos(60) = 2 and the level is one higher; a texture mapped twice as
    /// densely along v than along u reads the longer axis, not the geometric mean.
    #[test]
    fn a_level_is_the_longer_texel_derivative_of_the_hit() {
        let (h, s) = (4.0f32, 1.0 / 64.0);
        let down = Vec3::NEG_Z;
        let d = Differentials::camera(down, Vec3::X * s, Vec3::Y * s);
        let hit = d.at_hit(down, h, Vec3::Z);
        let j = uv_jacobian(hit, Vec3::X, Vec3::Y);
        let level = gpu_level(j, 256, 256);
        assert!((level - (256.0 * h * s).log2()).abs() < 1e-5, "{level}");

        let tilt = 60f32.to_radians();
        let direction = Vec3::new(0.0, tilt.sin(), -tilt.cos());
        let step_y = Vec3::new(0.0, tilt.cos(), tilt.sin()) * s;
        let d = Differentials::camera(direction, Vec3::X * s, step_y);
        let t = h / tilt.cos();
        let hit = d.at_hit(direction, t, Vec3::Z);
        let along = gpu_level(uv_jacobian(hit, Vec3::X, Vec3::Y), 256, 256);
        let want = (256.0 * t * s / tilt.cos()).log2();
        assert!((along - want).abs() < 1e-4, "{along} vs {want}");
        // Denser along v (the stretched axis): the level rises by log2 2 = 1, where the area's
        // geometric mean would add only 0.5.
        let dense = gpu_level(uv_jacobian(hit, Vec3::X, Vec3::Y * 2.0), 256, 256);
        assert!((dense - along - 1.0).abs() < 1e-4, "{dense} vs {along}");
        // A ray leaving the hit in the same direction carries the footprint on.
        let passed = d.passed_through(hit);
        let behind = passed.at_hit(direction, 0.0, Vec3::Z);
        assert!(behind[1].abs_diff_eq(hit[1], 1e-6), "{behind:?} vs {hit:?}");
    }

    #[test]
    fn uvs_that_do_not_move_select_level_zero() {
        let level = gpu_level(Mat2::ZERO, 64, 64);
        assert_eq!(level, f32::NEG_INFINITY);
    }
}
