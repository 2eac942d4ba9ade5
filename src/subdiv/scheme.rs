//! The subdivision schemes a plan can use and what one step of each does to a mesh: the rules
//! level selection and terrain stitching need, apart from the code that refines
//! ([`super::subdivide`]).

use serde::{Deserialize, Serialize};

/// A subdivision scheme.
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

/// The code that refines a scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refiner {
    /// lodplan's own sqrt(3).
    Native,
    /// OpenMesh's `Sqrt3T`.
    OpenMesh,
    OpenSubdiv(OsdScheme),
}

/// The schemes lodplan asks OpenSubdiv for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OsdScheme {
    Loop,
    CatmullClark,
}

impl Scheme {
    /// Its name on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sqrt3 => "sqrt3",
            Self::Sqrt3Openmesh => "sqrt3-openmesh",
            Self::Loop => "loop",
            Self::CatmullClark => "catmull-clark",
        }
    }

    /// The code that refines it.
    pub fn refiner(self) -> Refiner {
        match self {
            Self::Sqrt3 => Refiner::Native,
            Self::Sqrt3Openmesh => Refiner::OpenMesh,
            Self::Loop => Refiner::OpenSubdiv(OsdScheme::Loop),
            Self::CatmullClark => Refiner::OpenSubdiv(OsdScheme::CatmullClark),
        }
    }

    /// Whether this build has the scheme's library (its cargo feature).
    pub fn is_built(self) -> bool {
        match self.refiner() {
            Refiner::Native => true,
            Refiner::OpenMesh => cfg!(feature = "openmesh"),
            Refiner::OpenSubdiv(_) => cfg!(feature = "opensubdiv"),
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
