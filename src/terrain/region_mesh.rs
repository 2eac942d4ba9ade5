//! A region after subdivision, in the flat domain, as the stitch reads it: a lattice known by
//! formula or a scheme's lists, behind one interface.

use super::lattice::{LatticeRegion, TriangleRun};
use super::weld::{Key, ListedRegion, Segment};
use glam::DVec3;

/// One region after subdivision, in the flat domain.
pub(super) enum RegionMesh {
    /// Native sqrt(3): known by formula.
    Lattice(LatticeRegion),
    /// Made by a scheme's steps.
    Listed(ListedRegion),
}

impl RegionMesh {
    pub fn vertex_count(&self) -> usize {
        match self {
            Self::Lattice(l) => l.vertex_count(),
            Self::Listed(l) => l.keys.len(),
        }
    }

    pub fn triangle_count(&self) -> usize {
        match self {
            Self::Lattice(l) => l.triangle_count(),
            Self::Listed(l) => l.triangles.len(),
        }
    }

    pub fn key(&self, v: u32) -> Key {
        match self {
            Self::Lattice(l) => l.key(v),
            Self::Listed(l) => l.keys[v as usize],
        }
    }

    /// The border segments with their ends' keys.
    pub fn border(&self) -> Vec<Segment> {
        match self {
            Self::Lattice(l) => l.border(),
            Self::Listed(l) => (l.border.iter())
                .map(|&e| (e, e.map(|v| l.keys[v as usize])))
                .collect(),
        }
    }

    pub fn off_lattice(&self) -> Option<&[DVec3]> {
        match self {
            Self::Lattice(_) => None,
            Self::Listed(l) => l.off_lattice.as_deref(),
        }
    }

    /// Calls `f` with every triangle, in runs ([`TriangleRun`]).
    pub fn for_each_run(&self, mut f: impl FnMut(TriangleRun)) {
        match self {
            Self::Lattice(l) => l.for_each_run(f),
            Self::Listed(l) => (l.triangles.iter()).for_each(|&t| f(TriangleRun::One(t, true))),
        }
    }
}
