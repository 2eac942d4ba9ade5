//! The one entry point that refines a mesh with any scheme: native sqrt(3), or a peer library
//! when its feature is built.

use super::scheme::{OsdScheme, Refiner};
use super::{sqrt3, Scheme, Smoothing};
use anyhow::Result;
use glam::DVec3;

/// A triangle mesh to refine, with the corners that must not move (region corners of a
/// terrain; OpenSubdiv would otherwise round a boundary corner shared by two faces).
pub struct Base<'a> {
    /// Vertex positions.
    pub positions: &'a [DVec3],
    /// Triangles over them.
    pub triangles: &'a [[u32; 3]],
    /// Vertices to keep in place.
    pub sharp_corners: &'a [u32],
}

/// Refines `base` by `steps` of `scheme`. `Smoothing::Flat` (the terrain's flat (u, v) domain)
/// is native sqrt(3)'s linear mode; OpenMesh and OpenSubdiv always smooth, which on a planar,
/// regular grid with straight borders and sharp corners moves points only within the plane.
/// Fails with the feature to enable when the scheme's library was not built in.
pub fn subdivide(
    scheme: Scheme,
    base: &Base,
    steps: u32,
    smoothing: Smoothing,
) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    match scheme.refiner() {
        Refiner::Native => sqrt3(base.positions, base.triangles, steps, smoothing),
        Refiner::OpenMesh => openmesh(base, steps),
        Refiner::OpenSubdiv(osd) => opensubdiv(osd, base, steps),
    }
}

#[cfg(feature = "openmesh")]
fn openmesh(base: &Base, steps: u32) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    super::openmesh::sqrt3(base.positions, base.triangles, steps)
}

#[cfg(not(feature = "openmesh"))]
fn openmesh(_: &Base, _: u32) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    anyhow::bail!("scheme sqrt3-openmesh needs lodplan built with `--features openmesh` (and libopenmesh-dev)")
}

#[cfg(feature = "opensubdiv")]
fn opensubdiv(scheme: OsdScheme, base: &Base, steps: u32) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let Base {
        positions,
        triangles,
        sharp_corners,
    } = *base;
    super::opensubdiv::refine(scheme, positions, triangles, sharp_corners, steps)
}

#[cfg(not(feature = "opensubdiv"))]
fn opensubdiv(scheme: OsdScheme, _: &Base, _: u32) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let name = match scheme {
        OsdScheme::Loop => Scheme::Loop,
        OsdScheme::CatmullClark => Scheme::CatmullClark,
    }
    .name();
    anyhow::bail!(
        "scheme {name} needs lodplan built with `--features opensubdiv` (and cmake, libclang-dev)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On every build: a scheme whose library is built refines, one that is not names the
    /// feature to enable (the default build takes the second branch for three schemes).
    #[test]
    fn every_scheme_refines_or_names_its_missing_feature() {
        let (positions, triangles) = crate::subdiv::regular_grid(2, |_, _| 0.0);
        let base = Base {
            positions: &positions,
            triangles: &triangles,
            sharp_corners: &[],
        };
        for scheme in [
            Scheme::Sqrt3,
            Scheme::Sqrt3Openmesh,
            Scheme::Loop,
            Scheme::CatmullClark,
        ] {
            match subdivide(scheme, &base, 1, Smoothing::Smooth) {
                Ok((_, t)) => {
                    assert!(scheme.is_built(), "{scheme:?}");
                    assert!(t.len() > triangles.len(), "{scheme:?}");
                }
                Err(e) => {
                    assert!(!scheme.is_built(), "{scheme:?}: {e:#}");
                    assert!(e.to_string().contains("--features"), "{e:#}");
                }
            }
        }
    }
}
