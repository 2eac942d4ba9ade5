//! Edges of an indexed triangle mesh, found by sorting half-edges (no hash maps, no per-element
//! allocation) or given by a refinement that knows them, with the one or two faces beside each.

use anyhow::{bail, Result};
use rayon::prelude::*;

/// Marks the missing second face of a boundary edge (and its missing second half-edge).
pub const NO_FACE: u32 = u32::MAX;

/// Every undirected edge once, in a deterministic order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EdgeTable {
    /// `[a, b]` as traversed by `faces[0]` (so `faces[0]` has the directed edge a -> b).
    pub ends: Vec<[u32; 2]>,
    /// The face with a -> b, and the face with b -> a (or [`NO_FACE`] on the boundary).
    pub faces: Vec<[u32; 2]>,
    /// The edge's index k (from corner k to corner k + 1) within `faces[0]` and `faces[1]`.
    pub corners: Vec<[u8; 2]>,
    /// Per face, the edge id of its edge k (from corner k to corner k + 1).
    pub face_edges: Vec<[u32; 3]>,
}

impl EdgeTable {
    /// Builds the table, edges ordered by vertex pair; fails on non-manifold edges (three or
    /// more faces) and on edges that two faces traverse in the same direction (inconsistent
    /// winding), naming the first one.
    pub fn new(triangles: &[[u32; 3]]) -> Result<Self> {
        let half = sorted_half_edges(triangles);
        let mut halves = Vec::with_capacity(half.len() / 2 + 1);
        let corner = |he: u32| triangles[(he / 3) as usize][(he % 3) as usize];
        let mut i = 0;
        while i < half.len() {
            let key = half[i].0;
            let mut j = i + 1;
            while j < half.len() && half[j].0 == key {
                j += 1;
            }
            let (a, b) = ((key >> 32) as u32, key as u32);
            if j - i > 2 {
                bail!(
                    "edge {}-{} is shared by {} faces (non-manifold)",
                    a + 1,
                    b + 1,
                    j - i
                );
            }
            let he = half[i].1;
            if a == b {
                bail!("face {} has a repeated vertex {}", he / 3 + 1, a + 1);
            }
            let mut pair = [he, NO_FACE];
            if j - i == 2 {
                let other = half[i + 1].1;
                if corner(other) == corner(he) {
                    bail!(
                        "edge {}-{} is traversed in the same direction by faces {} and {} (inconsistent winding)",
                        corner(he) + 1,
                        corner(he - he % 3 + (he % 3 + 1) % 3) + 1,
                        he / 3 + 1,
                        other / 3 + 1
                    );
                }
                pair[1] = other;
            }
            halves.push(pair);
            i = j;
        }
        Ok(Self::from_halves(triangles, &halves))
    }

    /// The table of a mesh whose edges are already paired: per edge, its half-edges as
    /// `3 * face + k` (the face's edge from corner k to corner k + 1), the second [`NO_FACE`] on
    /// the boundary. Edges keep the order of `halves`. A refinement that knows how its new
    /// triangles meet (sqrt(3)'s flip) builds the next table this way instead of sorting.
    pub fn from_halves(triangles: &[[u32; 3]], halves: &[[u32; 2]]) -> Self {
        let split = |he: u32| ((he / 3) as usize, (he % 3) as usize);
        let n = halves.len();
        let (mut ends, mut faces, mut corners) =
            (vec![[0; 2]; n], vec![[0; 2]; n], vec![[0; 2]; n]);
        ends.par_iter_mut()
            .zip(faces.par_iter_mut())
            .zip(corners.par_iter_mut())
            .zip(halves)
            .for_each(|(((ends, faces), corners), &[h0, h1])| {
                let (f, k) = split(h0);
                let t = triangles[f];
                *ends = [t[k], t[(k + 1) % 3]];
                (*faces, *corners) = if h1 == NO_FACE {
                    ([f as u32, NO_FACE], [k as u8, 0])
                } else {
                    ([f as u32, h1 / 3], [k as u8, (h1 % 3) as u8])
                };
            });
        let mut face_edges = vec![[0u32; 3]; triangles.len()];
        for (e, pair) in halves.iter().enumerate() {
            for &he in pair.iter().filter(|&&he| he != NO_FACE) {
                let (f, k) = split(he);
                face_edges[f][k] = e as u32;
            }
        }
        Self {
            ends,
            faces,
            corners,
            face_edges,
        }
    }

    /// Whether `edge` has one face only.
    pub fn is_boundary(&self, edge: u32) -> bool {
        self.faces[edge as usize][1] == NO_FACE
    }
}

/// Every half-edge as `(min << 32 | max, 3 * face + corner)`, sorted. A counting sort by the
/// smaller vertex (linear, one pass to count and one to scatter) and then a sort of each
/// vertex's few half-edges: the comparison sort of all `3F` half-edges this replaces was most
/// of a sqrt(3) step's time (`perf`: 60 % at 2.2M triangles).
pub(super) fn sorted_half_edges(triangles: &[[u32; 3]]) -> Vec<(u64, u32)> {
    let vertices = triangles
        .iter()
        .flatten()
        .max()
        .map_or(0, |&m| m as usize + 1);
    let mut start = vec![0u32; vertices + 1];
    for t in triangles {
        for k in 0..3 {
            start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
        }
    }
    for v in 0..vertices {
        start[v + 1] += start[v];
    }
    let mut next = start.clone();
    let mut half = vec![(0u64, 0u32); 3 * triangles.len()];
    for (f, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let slot = &mut next[a.min(b) as usize];
            half[*slot as usize] = (
                (a.min(b) as u64) << 32 | a.max(b) as u64,
                (f * 3 + k) as u32,
            );
            *slot += 1;
        }
    }
    // Each vertex's run is short (about three half-edges): sort the runs in parallel chunks.
    let mut runs: Vec<&mut [(u64, u32)]> = Vec::with_capacity(vertices);
    let mut rest = half.as_mut_slice();
    for v in 0..vertices {
        let (run, tail) = rest.split_at_mut((start[v + 1] - start[v]) as usize);
        runs.push(run);
        rest = tail;
    }
    runs.par_iter_mut()
        .with_min_len(4096)
        .for_each(|run| run.sort_unstable());
    half
}
