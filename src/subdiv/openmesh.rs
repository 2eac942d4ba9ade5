//! OpenMesh's `Sqrt3T` through the C++ shim in `ffi/` (feature `openmesh`).

use anyhow::{bail, Result};
use glam::DVec3;

#[repr(C)]
struct OmResult {
    _private: [u8; 0],
}

extern "C" {
    fn lodplan_om_sqrt3(
        positions: *const f64,
        vertex_count: usize,
        triangles: *const u32,
        triangle_count: usize,
        steps: u32,
    ) -> *mut OmResult;
    fn lodplan_om_vertex_count(r: *const OmResult) -> usize;
    fn lodplan_om_triangle_count(r: *const OmResult) -> usize;
    fn lodplan_om_positions(r: *const OmResult) -> *const f64;
    fn lodplan_om_triangles(r: *const OmResult) -> *const u32;
    fn lodplan_om_free(r: *mut OmResult);
}

/// `steps` of OpenMesh's sqrt(3), attached once and run once (see `ffi/README.md`).
pub fn sqrt3(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    steps: u32,
) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    if let Some(t) = triangles
        .iter()
        .position(|t| t.iter().any(|&v| v as usize >= positions.len()))
    {
        bail!("triangle {t} refers to a vertex that does not exist");
    }
    let flat: Vec<f64> = positions.iter().flat_map(|p| p.to_array()).collect();
    // SAFETY: the pointers and counts describe live slices; indices were checked above.
    let result = unsafe {
        lodplan_om_sqrt3(
            flat.as_ptr(),
            positions.len(),
            triangles.as_ptr().cast(),
            triangles.len(),
            steps,
        )
    };
    if result.is_null() {
        bail!("OpenMesh refused the mesh (a non-manifold or inconsistently wound face)");
    }
    // SAFETY: `result` is a live shim result until freed below; the accessors return its
    // vectors' data with the lengths they report.
    unsafe {
        let nv = lodplan_om_vertex_count(result);
        let nt = lodplan_om_triangle_count(result);
        let p = std::slice::from_raw_parts(lodplan_om_positions(result), 3 * nv);
        let t = std::slice::from_raw_parts(lodplan_om_triangles(result), 3 * nt);
        let out = (
            p.chunks_exact(3).map(DVec3::from_slice).collect(),
            t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        );
        lodplan_om_free(result);
        Ok(out)
    }
}
