//! A terrain's tangent frame: the one glTF's tangent-space normal map is baked in.

use super::Terrain;
use glam::Vec3;

/// An orthonormal tangent frame (see [`Terrain::tangent_frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentFrame {
    /// Along +u.
    pub tangent: Vec3,
    /// Towards +v: `normal x tangent` times `handedness`, glTF's `bitangent`.
    pub bitangent: Vec3,
    /// The flat domain's normal.
    pub normal: Vec3,
    /// glTF's `TANGENT.w`: +1 or -1.
    pub handedness: f32,
}

impl TangentFrame {
    /// World normal `n` in this frame's coordinates.
    pub fn to_tangent_space(&self, n: Vec3) -> Vec3 {
        Vec3::new(
            n.dot(self.tangent),
            n.dot(self.bitangent),
            n.dot(self.normal),
        )
    }
}

impl Terrain {
    /// The flat domain's frame in world space, as glTF's tangent space wants it: the normal of
    /// the undisplaced plane, the tangent along +u and the bitangent towards +v (up in the
    /// normal map's image), made orthonormal. A tangent-space normal map on a mesh whose every
    /// vertex carries this normal and tangent gives back the world normals exactly, whatever
    /// the mesh's level: a per-vertex frame would make the map depend on the mesh it is for.
    pub fn tangent_frame(&self) -> TangentFrame {
        let du = self.transform.transform_vector3(Vec3::X * self.size.x);
        let dv = self.transform.transform_vector3(Vec3::Z * self.size.y);
        let normal = dv.cross(du).normalize();
        let tangent = (du - du.dot(normal) * normal).normalize();
        let across = normal.cross(tangent);
        let handedness = if across.dot(dv) >= 0.0 { 1.0 } else { -1.0 };
        TangentFrame {
            tangent,
            bitangent: across * handedness,
            normal,
            handedness,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::HeightMap;
    use glam::{Mat4, Quat, Vec2};

    fn flat(transform: Mat4) -> Terrain {
        let heightmap = HeightMap {
            path: "flat".into(),
            width: 2,
            height: 2,
            values: vec![0.0; 4],
        };
        Terrain::for_tests(heightmap, Vec2::new(3.0, 2.0), transform)
    }

    /// Under rotations, mirrors and non-uniform scales: orthonormal, the tangent along +u and
    /// the bitangent towards +v as the positions run, the bitangent glTF's
    /// `cross(normal, tangent) * w`, and the flat surface's own normal (0, 0, 1) in it.
    #[test]
    fn the_frame_follows_u_and_v_through_any_transform() {
        let transforms = [
            Mat4::IDENTITY,
            Mat4::from_quat(Quat::from_rotation_y(0.5)),
            Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
            Mat4::from_scale_rotation_translation(
                Vec3::new(2.0, 0.5, 3.0),
                Quat::from_rotation_x(1.1) * Quat::from_rotation_z(-0.3),
                Vec3::ONE,
            ),
        ];
        for transform in transforms {
            let terrain = flat(transform);
            let f = terrain.tangent_frame();
            let origin = terrain.position(Vec2::ZERO);
            let along_u = terrain.position(Vec2::X) - origin;
            let along_v = terrain.position(Vec2::Y) - origin;
            for (a, b) in [
                (f.tangent, f.bitangent),
                (f.tangent, f.normal),
                (f.bitangent, f.normal),
            ] {
                assert!(a.dot(b).abs() < 1e-6, "{transform}");
            }
            for v in [f.tangent, f.bitangent, f.normal] {
                assert!((v.length() - 1.0).abs() < 1e-6);
            }
            assert!(f.tangent.dot(along_u) > 0.0 && f.bitangent.dot(along_v) > 0.0);
            assert!((f.normal.cross(f.tangent) * f.handedness - f.bitangent).length() < 1e-6);
            let n = terrain.normal(Vec2::splat(0.5));
            assert!(
                (f.to_tangent_space(n) - Vec3::Z).length() < 1e-5,
                "{transform}"
            );
        }
    }
}
