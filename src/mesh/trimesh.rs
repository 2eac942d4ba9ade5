//! Indexed triangle meshes and OBJ loading.

use anyhow::{bail, Context, Result};
use glam::{DVec3, Mat4, Vec2, Vec3};
use std::path::Path;

/// An indexed triangle mesh. UVs, when present, are per vertex (OBJ corners are de-duplicated
/// into single-index vertices on load).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex UVs, when every vertex has one.
    pub uvs: Option<Vec<Vec2>>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Loads every model of an OBJ file into one mesh. Fails, naming the file, on unreadable
    /// files, non-finite coordinates and out-of-range indices.
    pub fn load_obj(path: &Path) -> Result<Self> {
        let options = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let text =
            std::fs::read(path).with_context(|| format!("cannot read OBJ {}", path.display()))?;
        check_face_indices(&text).with_context(|| format!("OBJ {}", path.display()))?;
        // The bytes already read, parsed as `tobj::load_obj` would read the file: material
        // libraries relative to the OBJ's folder (their `usemtl` switches split models).
        let folder = path.parent().unwrap_or(Path::new(""));
        let (models, _materials) = tobj::load_obj_buf(&mut &text[..], &options, |mtl| {
            tobj::load_mtl(folder.join(mtl))
        })
        .with_context(|| format!("cannot load OBJ {}", path.display()))?;
        let mut mesh = TriMesh::default();
        let mut uvs = Vec::new();
        let mut all_have_uvs = true;
        for model in &models {
            let m = &model.mesh;
            let base = mesh.positions.len() as u32;
            let count = m.positions.len() / 3;
            mesh.positions.extend(
                m.positions
                    .chunks_exact(3)
                    .map(|p| Vec3::new(p[0], p[1], p[2])),
            );
            if m.texcoords.len() == count * 2 {
                uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
            } else {
                all_have_uvs = false;
            }
            for tri in m.indices.chunks_exact(3) {
                mesh.triangles
                    .push([base + tri[0], base + tri[1], base + tri[2]]);
            }
        }
        if all_have_uvs && !mesh.positions.is_empty() {
            mesh.uvs = Some(uvs);
        }
        if mesh.triangles.is_empty() {
            bail!("OBJ {} contains no triangles", path.display());
        }
        mesh.validate()
            .with_context(|| format!("OBJ {}", path.display()))?;
        Ok(mesh)
    }

    /// Rejects what would otherwise turn into NaN derivatives or out-of-bounds reads.
    pub fn validate(&self) -> Result<()> {
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            bail!(
                "vertex {} has a non-finite position {:?}",
                i + 1,
                self.positions[i]
            );
        }
        if let Some(uvs) = &self.uvs {
            if uvs.len() != self.positions.len() {
                bail!("{} UVs for {} vertices", uvs.len(), self.positions.len());
            }
            if let Some(i) = uvs.iter().position(|t| !t.is_finite()) {
                bail!("vertex {} has a non-finite UV {:?}", i + 1, uvs[i]);
            }
        }
        let n = self.positions.len() as u32;
        if let Some(t) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&i| i >= n))
        {
            bail!(
                "triangle {} indexes a vertex past the {} there are",
                t + 1,
                n
            );
        }
        Ok(())
    }

    /// Positions merged where bit-identical, and the triangles over them: the mesh's own
    /// topology, without the splits that per-corner UVs put at texture seams (OBJ corners are
    /// de-duplicated by position and UV on load). A merge that would pinch (the faces around
    /// the merged vertex falling apart into several fans: two distinct vertices of the file
    /// that touch at one point) is undone, one vertex per fan, so welding never makes a
    /// non-manifold vertex; one the file itself has stays, for [`super::check_mesh`] to name.
    /// With it, for each vertex, the UV of its first corner, or `None` when some vertex carries
    /// two different UVs (a seam).
    pub fn welded(&self) -> (Vec<DVec3>, Vec<[u32; 3]>, Option<Vec<Vec2>>) {
        let mut index = std::collections::HashMap::new();
        let mut positions = Vec::new();
        let remap: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                *index
                    .entry(p.to_array().map(f32::to_bits))
                    .or_insert_with(|| {
                        positions.push(p.as_dvec3());
                        positions.len() as u32 - 1
                    })
            })
            .collect();
        let merged: Vec<[u32; 3]> = (self.triangles.iter())
            .map(|t| t.map(|v| remap[v as usize]))
            .collect();
        // Fans past a vertex's first become new vertices, appended in vertex order.
        let (corner_fan, fans) =
            super::corner_fans(positions.len(), &merged, Some(&self.triangles));
        let mut first_extra = Vec::with_capacity(fans.len());
        for (v, &n) in fans.iter().enumerate() {
            first_extra.push(positions.len() as u32);
            for _ in 1..n {
                positions.push(positions[v]);
            }
        }
        let corner_vertex = |c: usize| {
            let v = merged[c / 3][c % 3];
            match corner_fan[c] {
                0 => v,
                fan => first_extra[v as usize] + fan - 1,
            }
        };
        let triangles: Vec<[u32; 3]> = (0..merged.len())
            .map(|f| [0, 1, 2].map(|k| corner_vertex(3 * f + k)))
            .collect();
        let uvs = self.uvs.as_ref().and_then(|own| {
            let mut uvs: Vec<Option<Vec2>> = vec![None; positions.len()];
            for (f, t) in self.triangles.iter().enumerate() {
                for k in 0..3 {
                    let uv = own[t[k] as usize];
                    let slot = &mut uvs[triangles[f][k] as usize];
                    if *slot.get_or_insert(uv) != uv {
                        return None;
                    }
                }
            }
            Some(uvs.into_iter().map(Option::unwrap_or_default).collect())
        });
        (positions, triangles, uvs)
    }

    /// Applies an object-to-world transform to every position. A mirroring transform (negative
    /// determinant: an odd number of negative scales) turns counter-clockwise faces clockwise,
    /// so a closed mesh would face inward: their winding is reversed back, as the glTF reader
    /// does.
    pub fn transform(&mut self, m: Mat4) {
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        if m.determinant() < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }
}

/// Fails on a face corner whose vertex, UV or normal index is 0 or points past what the file
/// has defined so far (negative indices count back from there), before `tobj` resolves them:
/// its index arithmetic overflows on such indices instead of reporting them.
fn check_face_indices(text: &[u8]) -> Result<()> {
    let mut defined = [0i64; 3]; // v, vt, vn
    for (number, line) in text.split(|&b| b == b'\n').enumerate() {
        let line = String::from_utf8_lossy(line);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => defined[0] += 1,
            Some("vt") => defined[1] += 1,
            Some("vn") => defined[2] += 1,
            Some("f" | "l" | "p") => {
                for corner in words {
                    for (slot, index) in corner.split('/').enumerate().take(3) {
                        if index.is_empty() {
                            continue;
                        }
                        let what = ["vertex", "texture coordinate", "normal"][slot];
                        let Ok(i) = index.parse::<i64>() else {
                            bail!(
                                "line {}: {what} index {index:?} is not a number",
                                number + 1
                            );
                        };
                        let resolved = if i < 0 { defined[slot] + i } else { i - 1 };
                        if i == 0 || resolved < 0 || resolved >= defined[slot] {
                            bail!(
                                "line {}: {what} index {i} is out of range ({} defined before it)",
                                number + 1,
                                defined[slot]
                            );
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Six times the signed volume: positive when the faces wind counter-clockwise seen from
    /// outside (their normals point out).
    fn signed_volume(mesh: &TriMesh) -> f32 {
        (mesh.triangles.iter())
            .map(|t| t.map(|i| mesh.positions[i as usize]))
            .map(|[a, b, c]| a.dot(b.cross(c)))
            .sum()
    }

    #[test]
    fn a_mirroring_transform_keeps_a_closed_mesh_facing_out() {
        // A tetrahedron around its centroid, wound outward.
        let tetrahedron = TriMesh {
            positions: vec![
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(-1.0, 1.0, -1.0),
                Vec3::new(1.0, -1.0, -1.0),
            ],
            uvs: None,
            triangles: vec![[0, 1, 3], [0, 2, 1], [0, 3, 2], [1, 2, 3]],
        };
        assert!(signed_volume(&tetrahedron) > 0.0, "the fixture faces out");
        for scale in [
            Vec3::new(-1.0, 1.0, 1.0),
            Vec3::new(-1.0, -1.0, -1.0),
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(2.0, 0.5, 3.0),
        ] {
            let mut mesh = tetrahedron.clone();
            mesh.transform(Mat4::from_scale(scale) * Mat4::from_rotation_y(0.7));
            assert!(signed_volume(&mesh) > 0.0, "scale {scale}: faces inward");
        }
    }
}
