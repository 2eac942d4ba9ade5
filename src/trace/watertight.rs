//! Watertight ray/triangle intersection (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013). obvhs's Moller-Trumbore test can let a ray through the edge two
//! triangles share; a ray through a glass pane's diagonal then reaches what lies behind it as if
//! no pane were there, and the plan's maximum keeps that one ray. Here the edge tests are exact
//! in the ray's sheared frame (with a double-precision retry on zero), so a ray through a shared
//! edge hits at least one of the two triangles.

use glam::{DVec3, Vec2, Vec3};

/// A ray prepared for [`WatertightRay::intersect`]: its dominant axis and shear.
#[derive(Debug, Clone, Copy)]
pub struct WatertightRay {
    origin: Vec3,
    /// Axis permutation: `kz` is the direction's largest component, `kx`, `ky` keep the winding.
    axes: [usize; 3],
    shear: Vec3,
}

impl WatertightRay {
    /// The ray from `origin` along `direction`.
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        let kz = direction.abs().max_position();
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if direction[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let shear = Vec3::new(
            direction[kx] / direction[kz],
            direction[ky] / direction[kz],
            1.0 / direction[kz],
        );
        Self {
            origin,
            axes: [kx, ky, kz],
            shear,
        }
    }

    /// Distance and barycentrics (of corners 1 and 2) of the hit within `[t_min, t_max]`.
    pub fn intersect(&self, corners: [Vec3; 3], t_min: f32, t_max: f32) -> Option<(f32, Vec2)> {
        let [kx, ky, kz] = self.axes;
        let s = self.shear;
        let local = corners.map(|p| p - self.origin);
        let sheared = local.map(|p| (p[kx] - s.x * p[kz], p[ky] - s.y * p[kz]));
        let [(ax, ay), (bx, by), (cx, cy)] = sheared;
        let mut weights = [cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax];
        if weights.contains(&0.0) {
            // On an edge in single precision: decide it exactly enough in double precision.
            let d = sheared.map(|(x, y)| (x as f64, y as f64));
            let cross = |(px, py): (f64, f64), (qx, qy): (f64, f64)| px * qy - py * qx;
            weights = [
                cross(d[2], d[1]) as f32,
                cross(d[0], d[2]) as f32,
                cross(d[1], d[0]) as f32,
            ];
        }
        let [u, v, w] = weights;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let depth = DVec3::new(
            (s.z * local[0][kz]) as f64,
            (s.z * local[1][kz]) as f64,
            (s.z * local[2][kz]) as f64,
        );
        let t =
            ((u as f64 * depth.x + v as f64 * depth.y + w as f64 * depth.z) / det as f64) as f32;
        (t.is_finite() && t >= t_min && t <= t_max).then(|| (t, Vec2::new(v / det, w / det)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_ray_passes_between_two_triangles_that_share_an_edge() {
        // A quad of side 2 at z = 1 in two triangles; rays from in front of it and from behind
        // (where obvhs's own test lets about half of them through) aimed at points of the shared
        // diagonal strictly between its ends must all hit one of the two.
        let corner = |x: f32, y: f32| Vec3::new(x, y, 1.0);
        let (a, b, c, d) = (
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        );
        let triangles = [[a, b, c], [a, c, d]];
        for side in [-5.0f32, 6.0] {
            let mut misses = 0;
            for i in 1..20_000 {
                let target = a.lerp(c, (i as f32 * 0.618_034).fract().max(1e-3));
                let k = i as f32;
                let eye = Vec3::new(
                    0.4 * (0.7 * k).sin(),
                    0.3 * (1.3 * k).cos(),
                    side + k * 1e-5,
                );
                let ray = WatertightRay::new(eye, (target - eye).normalize());
                let hit = triangles
                    .iter()
                    .any(|&t| ray.intersect(t, 0.0, f32::INFINITY).is_some());
                misses += usize::from(!hit);
            }
            assert_eq!(misses, 0, "rays from z = {side}");
        }
    }

    #[test]
    fn hits_report_the_distance_and_barycentrics_and_respect_the_range() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let ray = WatertightRay::new(Vec3::new(0.25, 0.5, 2.0), Vec3::NEG_Z);
        let (t, bary) = ray.intersect(tri, 0.0, 10.0).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        assert!((bary - Vec2::new(0.25, 0.5)).length() < 1e-6, "{bary}");
        assert!(ray.intersect(tri, 0.0, 1.0).is_none(), "beyond t_max");
        assert!(ray.intersect(tri, 3.0, 10.0).is_none(), "before t_min");
        let outside = WatertightRay::new(Vec3::new(0.8, 0.8, 2.0), Vec3::NEG_Z);
        assert!(outside.intersect(tri, 0.0, 10.0).is_none());
        // From behind (two-sided) and along the triangle's plane (no hit, no NaN).
        let behind = WatertightRay::new(Vec3::new(0.25, 0.25, -1.0), Vec3::Z);
        assert!((behind.intersect(tri, 0.0, 10.0).unwrap().0 - 1.0).abs() < 1e-6);
        let grazing = WatertightRay::new(Vec3::new(-1.0, 0.2, 0.0), Vec3::X);
        assert!(grazing.intersect(tri, 0.0, 10.0).is_none());
    }
}
