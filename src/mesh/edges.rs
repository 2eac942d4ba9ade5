//! Edges of an indexed triangle mesh, found by sorting half-edges (no hash maps, no per-element
//! allocation), with the one or two faces beside each.

use anyhow::{bail, Result};
use rayon::prelude::*;

/// Marks the missing second face of a boundary edge.
pub const NO_FACE: u32 = u32::MAX;

/// Every undirected edge once, in a deterministic order (by vertex pair).
#[derive(Debug, Clone)]
pub struct EdgeTable {
    /// `[a, b]` as traversed by `faces[0]` (so `faces[0]` has the directed edge a -> b).
    pub ends: Vec<[u32; 2]>,
    /// The face with a -> b, and the face with b -> a (or [`NO_FACE`] on the boundary).
    pub faces: Vec<[u32; 2]>,
    /// Per face, the edge id of its edge k (from corner k to corner k + 1).
    pub face_edges: Vec<[u32; 3]>,
}

impl EdgeTable {
    /// Builds the table; fails on non-manifold edges (three or more faces) and on edges that two
    /// faces traverse in the same direction (inconsistent winding), naming the first one.
    pub fn new(triangles: &[[u32; 3]]) -> Result<Self> {
        let half = sorted_half_edges(triangles);
        let mut ends = Vec::with_capacity(half.len() / 2 + 1);
        let mut faces = Vec::with_capacity(half.len() / 2 + 1);
        let mut face_edges = vec![[0u32; 3]; triangles.len()];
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
            let id = ends.len() as u32;
            let he = half[i].1;
            let (f, k) = (he / 3, he % 3);
            let t = triangles[f as usize];
            let from = t[k as usize];
            let to = t[(k as usize + 1) % 3];
            let mut pair = [f, NO_FACE];
            if j - i == 2 {
                let other = half[i + 1].1;
                let (g, kg) = (other / 3, other % 3);
                let tg = triangles[g as usize];
                if tg[kg as usize] == from {
                    bail!(
                        "edge {}-{} is traversed in the same direction by faces {} and {} (inconsistent winding)",
                        from + 1,
                        to + 1,
                        f + 1,
                        g + 1
                    );
                }
                pair[1] = g;
                face_edges[g as usize][kg as usize] = id;
            }
            if from == to {
                bail!("face {} has a repeated vertex {}", f + 1, from + 1);
            }
            face_edges[f as usize][k as usize] = id;
            ends.push([from, to]);
            faces.push(pair);
            i = j;
        }
        Ok(Self {
            ends,
            faces,
            face_edges,
        })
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
