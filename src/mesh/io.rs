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
    // Faces are most of a large OBJ's lines: written as bytes, not through `fmt` (its
    // per-argument calls were a fifth of a 13 M triangle bake under `perf`), the same text.
    let mut line = Vec::with_capacity(96);
    for t in &mesh.triangles {
        line.clear();
        line.push(b'f');
        for &v in t {
            let mut digits = [0u8; 10];
            let index = decimal(v as u64 + 1, &mut digits);
            line.push(b' ');
            line.extend_from_slice(index);
            if mesh.uvs.is_some() {
                line.push(b'/');
                line.extend_from_slice(index);
                line.push(b'/');
            } else {
                line.extend_from_slice(b"//");
            }
            line.extend_from_slice(index);
        }
        line.push(b'\n');
        out.write_all(&line)?;
    }
    Ok(())
}

/// `n` in decimal, written into the end of `digits`: the slice that holds it (a u32 + 1 has at
/// most 10 digits).
fn decimal(mut n: u64, digits: &mut [u8; 10]) -> &[u8] {
    let mut start = digits.len();
    loop {
        start -= 1;
        digits[start] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            return &digits[start..];
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn mesh(uvs: bool) -> TriMesh {
        TriMesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, 0.5, -1.25)],
            triangles: vec![[0, 1, 2], [2, 1, 0]],
            uvs: uvs.then(|| vec![Vec2::ZERO, Vec2::X, Vec2::new(0.25, 1.0)]),
        }
    }

    #[test]
    fn obj_faces_name_every_attribute_by_the_one_based_index() {
        let normals = [Vec3::Y; 3];
        let mut with_uvs = Vec::new();
        write_obj(&mut with_uvs, &mesh(true), &normals).unwrap();
        assert_eq!(
            String::from_utf8(with_uvs).unwrap(),
            "# written by lodplan\nv 0 0 0\nv 1 0 0\nv 0 0.5 -1.25\nvt 0 0\nvt 1 0\nvt 0.25 1\n\
             vn 0 1 0\nvn 0 1 0\nvn 0 1 0\nf 1/1/1 2/2/2 3/3/3\nf 3/3/3 2/2/2 1/1/1\n"
        );
        let mut without = Vec::new();
        write_obj(&mut without, &mesh(false), &normals).unwrap();
        let text = String::from_utf8(without).unwrap();
        assert!(
            text.ends_with("f 1//1 2//2 3//3\nf 3//3 2//2 1//1\n"),
            "{text}"
        );
    }

    #[test]
    fn decimals_match_display() {
        for n in [
            0u64,
            1,
            9,
            10,
            99,
            100,
            12_345,
            u32::MAX as u64,
            u32::MAX as u64 + 1,
        ] {
            let mut digits = [0u8; 10];
            assert_eq!(decimal(n, &mut digits), n.to_string().as_bytes());
        }
    }
}
