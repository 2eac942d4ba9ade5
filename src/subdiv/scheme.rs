//! The subdivision schemes a plan can use, what one step of each does to a mesh, and the one
//! entry point that runs any of them.

use super::{sqrt3, Smoothing};
use anyhow::Result;
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// lodplan's own sqrt(3) (Kobbelt 2000): 1-to-3 split and edge flips.
    #[default]
    Sqrt3,
    /// OpenMesh's `Sqrt3T` (feature `openmesh`): the same scheme, for comparison.
    Sqrt3Openmesh,
    /// Loop through OpenSubdiv (feature `opensubdiv`): 1-to-4 split of triangles.
    Loop,
    /// Catmull-Clark through OpenSubdiv (feature `opensubdiv`): triangles become three quads
    /// on the first step, quads four; the output is triangulated.
    CatmullClark,
}

impl Scheme {
    pub fn name(self) -> &'static str {
        match self {
            Self::Sqrt3 => "sqrt3",
            Self::Sqrt3Openmesh => "sqrt3-openmesh",
            Self::Loop => "loop",
            Self::CatmullClark => "catmull-clark",
        }
    }

    /// Whether this build has the scheme's library (its cargo feature).
    pub fn is_built(self) -> bool {
        match self {
            Self::Sqrt3 => true,
            Self::Sqrt3Openmesh => cfg!(feature = "openmesh"),
            Self::Loop | Self::CatmullClark => cfg!(feature = "opensubdiv"),
        }
    }

    /// How much one step shrinks edges: what the level selection divides by.
    pub fn edge_shrink(self) -> f64 {
        match self {
            Self::Sqrt3 | Self::Sqrt3Openmesh => 3f64.sqrt(),
            Self::Loop | Self::CatmullClark => 2.0,
        }
    }

    /// Triangles that one base triangle becomes after `steps` (Catmull-Clark's quads counted
    /// as two triangles each).
    pub fn triangles_per_base_triangle(self, steps: u32) -> u64 {
        match (self, steps) {
            (_, 0) => 1,
            (Self::Sqrt3 | Self::Sqrt3Openmesh, s) => 3u64.saturating_pow(s),
            (Self::Loop, s) => 4u64.saturating_pow(s),
            (Self::CatmullClark, s) => 6u64.saturating_mul(4u64.saturating_pow(s - 1)),
        }
    }

    /// Segments a boundary edge is cut into after `steps`: sqrt(3) trisects boundaries every
    /// second step, the others halve them every step. Within a scheme these nest (a coarser
    /// border's points are among a finer one's), which is what terrain stitching relies on.
    pub fn border_segments(self, steps: u32) -> i64 {
        match self {
            Self::Sqrt3 | Self::Sqrt3Openmesh => 3i64.pow(steps / 2),
            Self::Loop | Self::CatmullClark => 1i64 << steps,
        }
    }
}

/// A triangle mesh to refine, with the corners that must not move (region corners of a
/// terrain; OpenSubdiv would otherwise round a boundary corner shared by two faces).
pub struct Base<'a> {
    pub positions: &'a [DVec3],
    pub triangles: &'a [[u32; 3]],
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
    match scheme {
        Scheme::Sqrt3 => sqrt3(base.positions, base.triangles, steps, smoothing),
        Scheme::Sqrt3Openmesh => openmesh(base, steps),
        Scheme::Loop | Scheme::CatmullClark => opensubdiv(scheme, base, steps),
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
fn opensubdiv(scheme: Scheme, base: &Base, steps: u32) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    super::opensubdiv::refine(scheme, base, steps)
}

#[cfg(not(feature = "opensubdiv"))]
fn opensubdiv(scheme: Scheme, _: &Base, _: u32) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    anyhow::bail!(
        "scheme {} needs lodplan built with `--features opensubdiv` (and cmake, libclang-dev)",
        scheme.name()
    )
}
