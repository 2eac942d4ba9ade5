//! Mesh files lodplan writes: Wavefront OBJ (text) and binary little-endian PLY.

use super::TriMesh;
use glam::Vec3;
use std::io::Write;

/// Bytes of geometry as counted throughout lodplan (and the paper): per vertex a position, a
/// normal (f32 x 3 each) and a UV (f32 x 2); per triangle three u32 indices.
pub fn geometry_bytes(vertices: usize, triangles: usize) -> u64 {
    vertices as u64 * (12 + 12 + 8) + triangles as u64 * 12
}

/// Vertex normals as the area-weighted sum of face normals (the unnormalized cross product
/// already weighs by area), unit length; `+Y` where the faces around a vertex cancel.
pub fn area_weighted_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sum = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| positions[v as usize]);
        let n = (b - a).cross(c - a);
        for &v in t {
            sum[v as usize] += n;
        }
    }
    sum.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}

/// OBJ with positions, UVs and normals; faces reference all three with the same index.
pub fn write_obj(out: &mut impl Write, mesh: &TriMesh, normals: &[Vec3]) -> std::io::Result<()> {
    writeln!(out, "# written by lodplan")?;
    for p in &mesh.positions {
        writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
    }
    if let Some(uvs) = &mesh.uvs {
        for t in uvs {
            writeln!(out, "vt {} {}", t.x, t.y)?;
        }
    }
    for n in normals {
        writeln!(out, "vn {} {} {}", n.x, n.y, n.z)?;
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| v + 1);
        if mesh.uvs.is_some() {
            writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
        } else {
            writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}")?;
        }
    }
    Ok(())
}

/// Binary PLY: float x y z nx ny nz s t per vertex, `uchar`-counted `int` lists per face.
pub fn write_ply(out: &mut impl Write, mesh: &TriMesh, normals: &[Vec3]) -> std::io::Result<()> {
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment written by lodplan\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property float s\nproperty float t\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    )?;
    for (i, p) in mesh.positions.iter().enumerate() {
        let n = normals[i];
        let uv = mesh.uvs.as_ref().map_or([0.0; 2], |u| u[i].to_array());
        for v in [p.x, p.y, p.z, n.x, n.y, n.z, uv[0], uv[1]] {
            out.write_all(&v.to_le_bytes())?;
        }
    }
    for t in &mesh.triangles {
        out.write_all(&[3u8])?;
        for &v in t {
            out.write_all(&(v as i32).to_le_bytes())?;
        }
    }
    Ok(())
}
