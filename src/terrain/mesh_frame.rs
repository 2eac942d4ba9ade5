//! A terrain's tangent-space normal map baked against one mesh's own frame: the vertices carry
//! the height field's normals and tangents, and every texel stores the surface's normal in the
//! frame the renderer interpolates there from them.
//!
//! The flat frame ([`super::TangentFrame`]) makes one map serve every mesh, but it gives every
//! vertex the undisplaced plane's normal, and renderers read that normal for more than the
//! map's frame: Blender 3.x's Cycles counts light below the interpolated normal's horizon as
//! transmission, so a slope lit by the sky gets none from below the horizontal (measured: sky
//! light 8 % short over mountains), and a viewer without normal maps shades the terrain flat.
//! This frame is what game and film bakers write (a high-resolution surface baked into a low
//! one's MikkTSpace frame): the map belongs to its mesh. Its cost: the map holds the normal at
//! texel centres in a frame that turns between them, so a renderer's bilinear lookup is a little
//! off where the frame turns fast (Cycles' normal pass on the ground fixture's plan, against the
//! object-space map: 0.07 degrees at the median, 2.4 at the 90th percentile).

use super::Terrain;
use crate::mesh::TriMesh;
use glam::{DVec2, Mat3, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};

/// Which frame a terrain's glTF normal map (`normalTexture`) is baked in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalFrame {
    /// The flat domain's frame on every vertex: one map for every level and tile.
    #[default]
    Flat,
    /// The mesh's own: the height field's normals and tangents on its vertices, the map baked
    /// against them (one map per mesh, so the terrain is baked whole).
    Mesh,
}

/// Per vertex, the tangent (xyz, along +u and orthogonal to the vertex's normal) and glTF's
/// handedness (w: the bitangent is `cross(normal, tangent) * w`), as MikkTSpace makes them:
/// each triangle's `dP/du` projected onto the vertex's tangent plane and normalized, summed
/// with the corner's angle between its edges, also projected, as weight; the handedness is the
/// sign of the triangles' UV area. Blender computes MikkTSpace itself on import (it reads no
/// TANGENT), so the map must be baked against what it computes. Measured against Blender 3.4:
/// every corner of the ground fixture's plan within 0.05 degrees; the demo's within 0.015 at
/// the 99th percentile, but 33 of its 169 k corners, on near-vertical coastal cliffs where the
/// triangles' `dP/du` cancel in the vertex's tangent plane, more than 5 off (neither side can
/// pin such a tangent down).
pub fn vertex_tangents(mesh: &TriMesh, normals: &[Vec3]) -> Vec<Vec4> {
    let uvs = mesh.uvs.as_deref().expect("terrain meshes carry UVs");
    let mut sums = vec![(Vec3::ZERO, 0.0f32); mesh.positions.len()];
    for triangle in &mesh.triangles {
        let corners = triangle.map(|v| v as usize);
        let p = corners.map(|v| mesh.positions[v]);
        let t = corners.map(|v| uvs[v]);
        let (e1, e2, d1, d2) = (p[1] - p[0], p[2] - p[0], t[1] - t[0], t[2] - t[0]);
        let det = d1.perp_dot(d2);
        if det == 0.0 {
            continue;
        }
        let along_u = (e1 * d2.y - e2 * d1.y) / det;
        for (k, &v) in corners.iter().enumerate() {
            let n = normals[v];
            let flat = |d: Vec3| (d - n * n.dot(d)).normalize_or_zero();
            let (a, b) = (flat(p[(k + 1) % 3] - p[k]), flat(p[(k + 2) % 3] - p[k]));
            let angle = a.dot(b).clamp(-1.0, 1.0).acos();
            sums[v].0 += flat(along_u) * angle;
            sums[v].1 += det.signum() * angle;
        }
    }
    (sums.into_iter().zip(normals))
        .map(|((sum, handedness), &n)| {
            let tangent = sum
                .try_normalize()
                .unwrap_or_else(|| n.any_orthonormal_vector());
            tangent.extend(if handedness < 0.0 { -1.0 } else { 1.0 })
        })
        .collect()
}

/// Where each texel of a `width x height` map lies on a mesh: the triangle whose (u, v) hold
/// its centre and the barycentrics there, so the frame a renderer interpolates at that texel
/// is known. Texel `(x, y)` (row 0 on top) is centred at `u = (x + 0.5) / width`,
/// `v = 1 - (y + 0.5) / height`, as [`Terrain::normal_rows`] lays them out.
pub struct MeshFrame<'a> {
    mesh: &'a TriMesh,
    normals: &'a [Vec3],
    tangents: &'a [Vec4],
    width: u32,
    /// Per texel, row by row: the triangle (`u32::MAX`: none) and barycentrics of corners 1, 2.
    texels: Vec<(u32, Vec2)>,
}

impl<'a> MeshFrame<'a> {
    /// What locating one texel holds, for memory estimates.
    pub const BYTES_PER_TEXEL: u64 = std::mem::size_of::<(u32, Vec2)>() as u64;

    /// Locates every texel centre of the map on `mesh` (a terrain mesh, flat in its UVs):
    /// each triangle is rasterized in texel space, edge functions in double precision, and a
    /// centre on an edge both triangles claim goes to the first, so the result is the same
    /// whatever runs it.
    pub fn new(
        mesh: &'a TriMesh,
        normals: &'a [Vec3],
        tangents: &'a [Vec4],
        [width, height]: [u32; 2],
    ) -> Self {
        let uvs = mesh.uvs.as_deref().expect("terrain meshes carry UVs");
        let mut texels = vec![(u32::MAX, Vec2::ZERO); width as usize * height as usize];
        let to_texel = |uv: Vec2| {
            DVec2::new(
                f64::from(uv.x) * f64::from(width) - 0.5,
                (1.0 - f64::from(uv.y)) * f64::from(height) - 0.5,
            )
        };
        for (index, triangle) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = triangle.map(|v| to_texel(uvs[v as usize]));
            let area = (b - a).perp_dot(c - a);
            if area == 0.0 {
                continue;
            }
            let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
            let (x0, y0) = (lo.x.ceil().max(0.0) as i64, lo.y.ceil().max(0.0) as i64);
            let x1 = (hi.x.floor() as i64).min(i64::from(width) - 1);
            let y1 = (hi.y.floor() as i64).min(i64::from(height) - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let p = DVec2::new(x as f64, y as f64);
                    let (wa, wb, wc) = (
                        (c - b).perp_dot(p - b) / area,
                        (a - c).perp_dot(p - c) / area,
                        (b - a).perp_dot(p - a) / area,
                    );
                    let slot = &mut texels[y as usize * width as usize + x as usize];
                    if wa >= 0.0 && wb >= 0.0 && wc >= 0.0 && slot.0 == u32::MAX {
                        *slot = (index as u32, Vec2::new(wb as f32, wc as f32));
                    }
                }
            }
        }
        Self {
            mesh,
            normals,
            tangents,
            width,
            texels,
        }
    }

    /// World normal `target` of texel `index` (row-major) in the frame a renderer builds there
    /// from the vertices' normals and tangents, interpolated unnormalized (as Cycles' normal
    /// map node does): the unit `c` with `c.x T + c.y B + c.z N` along `target`, where
    /// `B = w cross(N, T)`. A texel no triangle holds keeps `(0, 0, 1)`.
    pub fn to_mesh_frame(&self, index: usize, target: Vec3) -> Vec3 {
        let (triangle, Vec2 { x: u, y: v }) = self.texels[index];
        if triangle == u32::MAX {
            return Vec3::Z;
        }
        let corners = self.mesh.triangles[triangle as usize].map(|v| v as usize);
        let weights = [1.0 - u - v, u, v];
        let mix = |value: &dyn Fn(usize) -> Vec3| {
            (corners.iter().zip(weights)).fold(Vec3::ZERO, |sum, (&c, w)| sum + value(c) * w)
        };
        let normal = mix(&|c| self.normals[c]);
        let tangent = mix(&|c| self.tangents[c].truncate());
        let handedness = self.tangents[corners[0]].w;
        let frame = Mat3::from_cols(tangent, normal.cross(tangent) * handedness, normal);
        if frame.determinant().abs() < 1e-12 {
            return Vec3::Z;
        }
        (frame.inverse() * target)
            .try_normalize()
            .unwrap_or(Vec3::Z)
    }

    /// Texels no triangle holds (none on a mesh that covers the terrain's UV square).
    pub fn uncovered(&self) -> usize {
        self.texels.iter().filter(|t| t.0 == u32::MAX).count()
    }
}

impl std::fmt::Debug for MeshFrame<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let height = self.texels.len() / (self.width as usize).max(1);
        write!(f, "MeshFrame({} x {height} texels, ", self.width)?;
        write!(f, "{} triangles)", self.mesh.triangles.len())
    }
}

impl Terrain {
    /// Rows `first..` of the terrain's normal map (as many as `rows` holds, `frame`'s width
    /// each) in `frame`'s mesh frame, unit vectors.
    pub fn mesh_frame_rows(&self, frame: &MeshFrame, first: u32, rows: &mut [Vec3]) {
        let width = frame.width;
        let height = (frame.texels.len() / width as usize) as u32;
        self.normal_rows(width, height, first, rows);
        let start = first as usize * width as usize;
        for (i, n) in rows.iter_mut().enumerate() {
            *n = frame.to_mesh_frame(start + i, *n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{Meshing, Partition};

    /// A bumpy terrain of `n x n` samples over 4 x 4 world units, heights up to 1.
    fn bumpy(n: u32) -> Terrain {
        Terrain::square_for_tests(n, |x, y| {
            let (x, y) = (x / n as f32, y / n as f32);
            0.5 + 0.3 * (7.0 * x).sin() * (5.0 * y).cos() + 0.2 * (13.0 * (x + y)).sin()
        })
    }

    /// Reading the map back as a renderer does (the mesh's normal and tangent interpolated at
    /// the texel, the map's vector taken in that frame) gives the surface's normal, on a coarse
    /// mesh whose own normals are far from it, to within 8-bit quantization.
    #[test]
    fn the_map_read_in_the_meshs_frame_gives_the_surfaces_normal() {
        let terrain = bumpy(33);
        let partition = Partition::leaf_grid([1, 1]);
        let scheme = crate::subdiv::Scheme::Sqrt3;
        let mesh = (Meshing::Levels {
            scheme,
            levels: vec![2],
        })
        .build_tile(&terrain, &partition, &[0])
        .unwrap();
        let tangents = vertex_tangents(&mesh.mesh, &mesh.normals);
        for (t, n) in tangents.iter().zip(&mesh.normals) {
            assert!(t.truncate().dot(*n).abs() < 1e-5, "{t} at {n}");
            assert_eq!(t.w, tangents[0].w, "one handedness over a height field");
        }
        let [w, h] = [48, 40];
        let frame = MeshFrame::new(&mesh.mesh, &mesh.normals, &tangents, [w, h]);
        assert_eq!(frame.uncovered(), 0);
        let mut in_frame = vec![Vec3::ZERO; (w * h) as usize];
        terrain.mesh_frame_rows(&frame, 0, &mut in_frame);
        let mut truth = vec![Vec3::ZERO; (w * h) as usize];
        terrain.normal_rows(w, h, 0, &mut truth);
        let (mut worst, mut flat_worst) = (0.0f32, 0.0f32);
        for (i, (&c, &want)) in in_frame.iter().zip(&truth).enumerate() {
            let quantized = c.map(|x| ((x * 0.5 + 0.5) * 255.0).round() / 255.0 * 2.0 - 1.0);
            let (triangle, bary) = frame.texels[i];
            let corners = mesh.mesh.triangles[triangle as usize].map(|v| v as usize);
            let weights = [1.0 - bary.x - bary.y, bary.x, bary.y];
            let at = |f: &dyn Fn(usize) -> Vec3| {
                (corners.iter().zip(weights)).fold(Vec3::ZERO, |s, (&k, w)| s + f(k) * w)
            };
            let n = at(&|k| mesh.normals[k]);
            let t = at(&|k| tangents[k].truncate());
            let b = n.cross(t) * tangents[corners[0]].w;
            let read = (t * quantized.x + b * quantized.y + n * quantized.z).normalize();
            worst = worst.max(read.angle_between(want).to_degrees());
            flat_worst = flat_worst.max(n.normalize().angle_between(want).to_degrees());
        }
        assert!(worst < 0.8, "read back {worst} degrees off");
        assert!(
            flat_worst > 5.0,
            "the mesh's own normals are {flat_worst} off: too fine a test"
        );
    }

    /// Every texel centre lands in exactly one triangle, whichever order the mesh lists them:
    /// texels on shared edges go to one, none falls between.
    #[test]
    fn every_texel_centre_lies_on_the_mesh() {
        let terrain = bumpy(17);
        let mesh = Meshing::TexelGrid { cells_per_texel: 1 }
            .build_tile(&terrain, &Partition::leaf_grid([1, 1]), &[0])
            .unwrap();
        let tangents = vertex_tangents(&mesh.mesh, &mesh.normals);
        // 32 x 32 texels over 16 x 16 cells: many centres on the cells' edges and diagonals.
        for size in [[32, 32], [16, 16], [7, 5]] {
            let frame = MeshFrame::new(&mesh.mesh, &mesh.normals, &tangents, size);
            assert_eq!(frame.uncovered(), 0, "{size:?}");
        }
    }
}
