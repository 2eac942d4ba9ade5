//! `lodplan subdivide`: any OBJ through any scheme, for users' own mesh-memory experiments.

use crate::atomic_file::write_atomically;
use crate::mesh::TriMesh;
use crate::mesh::{area_weighted_normals, write_obj};
use crate::mesh::{check_mesh, repair_mesh, topology_report};
use crate::subdiv::{subdivide, Base, Scheme, Smoothing};
use anyhow::{bail, Context, Result};
use glam::{DVec3, Vec2};
use std::path::Path;
use std::time::Instant;

/// Subdivides the mesh at `input` and writes it to `output`. UVs go through the same scheme as a
/// second vertex attribute (the refined topology is a function of the input topology alone, and
/// is checked to be identical), when the mesh has no UV seams; with seams they are dropped, since
/// per-vertex refinement cannot keep a seam's two sides apart.
///
/// The welded mesh is checked first ([`check_mesh`]); with `repair`, what can be repaired is
/// ([`repair_mesh`]) and reported.
pub fn run_subdivide(
    input: &Path,
    scheme: Scheme,
    steps: u32,
    output: &Path,
    repair: bool,
) -> Result<()> {
    let what = || format!("mesh {}", input.display());
    let mesh = TriMesh::load_obj(input)?;
    mesh.validate().with_context(what)?;
    let (positions, triangles, uvs) = mesh.welded();
    let (positions, uvs, triangles) = if repair {
        let repaired = repair_mesh(&positions, uvs.as_deref(), &triangles)
            .with_context(|| format!("{} cannot be repaired", what()))?;
        let repairs = repaired.repairs;
        if repairs.any() {
            eprintln!(
                "{}: repaired {} degenerate and {} duplicate faces, {} isolated vertices, {} faces wound the other way",
                input.display(),
                repairs.degenerate_faces,
                repairs.duplicate_faces,
                repairs.isolated_vertices,
                repairs.flipped_faces
            );
        }
        (repaired.positions, repaired.uvs, repaired.triangles)
    } else {
        check_mesh(&positions, &triangles)
            .with_context(|| format!("{} (pass --repair to fix what can be fixed)", what()))?;
        (positions, uvs, triangles)
    };
    let start = Instant::now();
    let refine = |points: &[DVec3]| {
        let base = Base {
            positions: points,
            triangles: &triangles,
            sharp_corners: &[],
        };
        subdivide(scheme, &base, steps, Smoothing::Smooth).with_context(|| {
            format!(
                "{} steps of {} on {}",
                steps,
                scheme.name(),
                input.display()
            )
        })
    };
    let (refined, refined_triangles) = refine(&positions)?;
    let millis = start.elapsed().as_secs_f64() * 1e3;
    let refined_uvs = match &uvs {
        Some(uvs) => {
            let as_points: Vec<DVec3> = uvs.iter().map(|t| t.as_dvec2().extend(0.0)).collect();
            let (uv_points, uv_triangles) = refine(&as_points)?;
            if uv_triangles != refined_triangles {
                bail!(
                    "{}: the UV pass refined to a different topology",
                    scheme.name()
                );
            }
            Some(
                uv_points
                    .iter()
                    .map(|p| Vec2::new(p.x as f32, p.y as f32))
                    .collect(),
            )
        }
        None => {
            if mesh.uvs.is_some() {
                eprintln!("{}: UV seams; the output has no UVs", input.display());
            }
            None
        }
    };
    let out = TriMesh {
        positions: refined.iter().map(|p| p.as_vec3()).collect(),
        uvs: refined_uvs,
        triangles: refined_triangles,
    };
    let normals = area_weighted_normals(&out.positions, &out.triangles);
    let mut bytes = Vec::new();
    write_obj(&mut bytes, &out, &normals)?;
    write_atomically(output, &bytes)?;
    let topology = topology_report(out.positions.len(), &out.triangles)?;
    println!(
        "{}: {} -> {} triangles, {} vertices, {} boundary edges, {:.1} ms ({}, {} steps); written to {}",
        input.display(),
        triangles.len(),
        out.triangles.len(),
        out.positions.len(),
        topology.boundary_edges,
        millis,
        scheme.name(),
        steps,
        output.display()
    );
    Ok(())
}
