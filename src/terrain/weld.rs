//! The vocabulary the stitch and the lattice share: lattice keys, where a region lies on the
//! welding lattice, and a region made by a scheme's steps as lists.

use glam::DVec3;

/// A lattice point: integer (u, v) in units of a third of the finest border segment.
pub(super) type Key = (i64, i64);

/// A border segment: its vertices `[a, b]` in the region and their keys.
pub(super) type Segment = ([u32; 2], [Key; 2]);

/// Where a region lies on the welding lattice and how its base grid is cut.
#[derive(Debug, Clone, Copy)]
pub(super) struct RegionFrame {
    /// Lattice key of the region's (u, v) minimum corner.
    pub origin: Key,
    /// Base cells along u and v.
    pub cells: [u32; 2],
    /// Lattice units per base cell along u and v (a multiple of `3^(level / 2 + 1)`).
    pub cell_units: [i64; 2],
}

/// A region made by a scheme's steps: its vertices and triangles as lists.
pub(super) struct ListedRegion {
    /// Every vertex's lattice key (of its nearest lattice point when it is off the lattice).
    pub keys: Vec<Key>,
    /// Every vertex's (u, v, 0) when a scheme moves interior vertices off the lattice (Loop
    /// and Catmull-Clark smooth within the plane); `None` when every vertex is its key.
    pub off_lattice: Option<Vec<DVec3>>,
    /// Triangles over them.
    pub triangles: Vec<[u32; 3]>,
    /// Boundary edges `[a, b]`, directed as their triangle runs.
    pub border: Vec<[u32; 2]>,
}
