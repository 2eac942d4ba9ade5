//! Loop and Catmull-Clark through Pixar's OpenSubdiv (`opensubdiv-petite`, feature
//! `opensubdiv`): uniform refinement with boundary edges and corners interpolated, so open
//! borders stay where they are.

use super::scheme::OsdScheme;
use anyhow::{anyhow, Result};
use glam::DVec3;
use opensubdiv_petite::far;

/// Sharpness OpenSubdiv treats as infinite (a corner that never moves).
const INFINITELY_SHARP: f32 = 10.0;

/// `steps` uniform refinements of the triangles over `positions`, `sharp_corners` kept in place.
pub fn refine(
    scheme: OsdScheme,
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    sharp_corners: &[u32],
    steps: u32,
) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let scheme = match scheme {
        OsdScheme::Loop => far::Scheme::Loop,
        OsdScheme::CatmullClark => far::Scheme::CatmullClark,
    };
    let sizes = vec![3u32; triangles.len()];
    let indices: Vec<u32> = triangles.iter().flatten().copied().collect();
    let sharpness = vec![INFINITELY_SHARP; sharp_corners.len()];
    let mut descriptor = far::TopologyDescriptor::new(positions.len(), &sizes, &indices)
        .map_err(|e| anyhow!("OpenSubdiv refused the mesh: {e}"))?;
    descriptor.corners(sharp_corners, &sharpness);
    let mut refiner = far::TopologyRefiner::new(
        descriptor,
        far::TopologyRefinerOptions {
            scheme,
            boundary_interpolation: Some(far::BoundaryInterpolation::EdgeAndCorner),
            ..Default::default()
        },
    )
    .map_err(|e| anyhow!("OpenSubdiv refused the mesh: {e}"))?;
    refiner.refine_uniform(far::topology_refiner::UniformRefinementOptions {
        refinement_level: steps as usize,
        ..Default::default()
    });
    let primvars = far::PrimvarRefiner::new(&refiner).map_err(|e| anyhow!("OpenSubdiv: {e}"))?;
    // OpenSubdiv's primvar interpolation is f32: fine for meshes up to ~10^6 across.
    let mut points: Vec<f32> = positions
        .iter()
        .flat_map(|p| p.as_vec3().to_array())
        .collect();
    for level in 1..=steps as usize {
        points = primvars
            .interpolate(level, 3, &points)
            .ok_or_else(|| anyhow!("OpenSubdiv: no refinement level {level}"))?;
    }
    let last = refiner
        .level(steps as usize)
        .ok_or_else(|| anyhow!("OpenSubdiv: no refinement level {steps}"))?;
    let mut triangles = Vec::with_capacity(last.face_count() * 2);
    for face in last.face_vertices_iter() {
        match *face {
            [a, b, c] => triangles.push([a.0, b.0, c.0]),
            [a, b, c, d] => triangles.extend([[a.0, b.0, c.0], [a.0, c.0, d.0]]),
            ref other => return Err(anyhow!("OpenSubdiv produced a {}-gon", other.len())),
        }
    }
    let positions = points
        .chunks_exact(3)
        .map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64))
        .collect();
    Ok((positions, triangles))
}
