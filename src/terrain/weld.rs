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

/// Hashing for lattice keys and vertex pairs: a multiply-rotate mix (the keys are not chosen by
/// an adversary, so std's SipHash, built against hash flooding, only cost time: it was a large
/// part of welding under `perf`). Deterministic, like everything else in a bake.
pub(super) type KeyHashing = std::hash::BuildHasherDefault<KeyHasher>;

#[derive(Default)]
pub(super) struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(26) ^ n).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }

    fn write_i64(&mut self, n: i64) {
        self.write_u64(n as u64);
    }

    fn write_u32(&mut self, n: u32) {
        self.write_u64(u64::from(n));
    }

    fn write_usize(&mut self, n: usize) {
        self.write_u64(n as u64);
    }

    fn finish(&self) -> u64 {
        // The high bits are the best mixed; hashbrown takes its control bits from the top.
        self.0 ^ (self.0 >> 29)
    }
}
