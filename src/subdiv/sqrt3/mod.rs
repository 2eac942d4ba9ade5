//! Native sqrt(3) subdivision (Kobbelt, "sqrt(3)-subdivision", SIGGRAPH 2000).
//!
//! One step: insert a vertex in every face, connect it to the corners (1-to-3 split), flip every
//! old edge, and relax the old vertices with `alpha_n = (4 - 2 cos(2 pi / n)) / 9`. On the
//! boundary, old edges are never flipped; every second step (odd generations, counting from 0 at
//! the start of each call) trisects each boundary edge instead of splitting its face, with new
//! points at `(P1 + 16 P2 + 10 P3) / 27` and `(10 P2 + 16 P3 + P4) / 27` and old boundary
//! vertices relaxed to `(4 P_prev + 19 P + 4 P_next) / 27`. This is also what OpenMesh's
//! `Sqrt3T` does, so the two can be cross-checked step for step.
//!
//! The step is written as one pass over edges: every interior old edge becomes the two triangles
//! of its flip, every boundary edge one triangle, so faces go 3x per step with no mesh editing.
//! Only the input's edges are found by sorting: each step knows how its new triangles meet and
//! hands the next step its edge table ([`carry`]).

mod carry;
mod layout;

use crate::mesh::EdgeTable;
use anyhow::Result;
use glam::DVec3;
use layout::{Layout, Offsets};
use rayon::prelude::*;

/// How new vertices are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Smoothing {
    /// Kobbelt's relaxation: the limit surface is C2 (C1 at extraordinary vertices).
    Smooth,
    /// No relaxation, linear trisection: new points lie in the old faces. For a height field's
    /// flat (u, v) domain, so that displacement samples the height map exactly.
    Flat,
}

/// Subdivides a triangle mesh `steps` times. Fails, naming the first offending element, on
/// meshes sqrt(3) cannot take: non-manifold edges, inconsistent winding, repeated corners.
pub fn sqrt3(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    steps: u32,
    smoothing: Smoothing,
) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    // Only the input's edges are found by sorting; each step hands the next one its table.
    let mut edges = EdgeTable::new(triangles)?;
    let mut refined: Option<(Vec<DVec3>, Vec<[u32; 3]>)> = None;
    for generation in 0..steps {
        let (p, t) = refined.as_ref().map_or((positions, triangles), |(p, t)| {
            (p.as_slice(), t.as_slice())
        });
        let layout = Layout::new(&edges, t, p.len() as u32, generation % 2 == 1);
        let next_positions = place_vertices(p, &layout, smoothing);
        let next_triangles = connect(&layout);
        let next_edges =
            (generation + 1 < steps).then(|| carry::next_edge_table(&layout, &next_triangles));
        refined = Some((next_positions, next_triangles));
        if let Some(next) = next_edges {
            edges = next;
        }
    }
    Ok(refined.unwrap_or_else(|| (positions.to_vec(), triangles.to_vec())))
}

/// The new vertices: old ones relaxed, then centroids, then trisection points.
fn place_vertices(positions: &[DVec3], layout: &Layout, smoothing: Smoothing) -> Vec<DVec3> {
    let edges = layout.edges;
    let odd = layout.trisects();
    let rings = (smoothing == Smoothing::Smooth).then(|| Rings::new(positions, layout));
    let mut out = vec![DVec3::ZERO; layout.vertices as usize];
    let (old, new) = out.split_at_mut(layout.old_vertices as usize);
    old.par_iter_mut().enumerate().for_each(|(v, p)| {
        *p = rings
            .as_ref()
            .map_or(positions[v], |r| r.relaxed(positions, v, odd));
    });
    let slot = |v: u32| (v - layout.old_vertices) as usize;
    for (f, t) in layout.triangles.iter().enumerate() {
        if let Some(c) = layout.centroid(f) {
            let [a, b, c3] = t.map(|v| positions[v as usize]);
            new[slot(c)] = (a + b + c3) / 3.0;
        }
    }
    if odd {
        for e in (0..edges.ends.len()).filter(|&e| edges.is_boundary(e as u32)) {
            let [a, b] = edges.ends[e];
            let (p2, p3) = (positions[a as usize], positions[b as usize]);
            let (near, far) = match &rings {
                None => ((2.0 * p2 + p3) / 3.0, (p2 + 2.0 * p3) / 3.0),
                Some(r) => {
                    let p1 = r.boundary_sum[a as usize] - p3;
                    let p4 = r.boundary_sum[b as usize] - p2;
                    (
                        (p1 + 16.0 * p2 + 10.0 * p3) / 27.0,
                        (10.0 * p2 + 16.0 * p3 + p4) / 27.0,
                    )
                }
            };
            let first = layout.first_point(e);
            new[slot(first)] = near;
            new[slot(first + 1)] = far;
        }
    }
    out
}

/// Each old vertex's neighbour sums: all neighbours (interior rule) and boundary neighbours
/// (boundary rule; empty on a closed mesh).
struct Rings {
    sum: Vec<DVec3>,
    valence: Vec<u32>,
    boundary_sum: Vec<DVec3>,
    boundary_count: Vec<u32>,
}

impl Rings {
    fn new(positions: &[DVec3], layout: &Layout) -> Self {
        let edges = layout.edges;
        let n = positions.len();
        let mut sum = vec![DVec3::ZERO; n];
        let mut valence = vec![0u32; n];
        for &[a, b] in &edges.ends {
            let (a, b) = (a as usize, b as usize);
            sum[a] += positions[b];
            sum[b] += positions[a];
            valence[a] += 1;
            valence[b] += 1;
        }
        let (mut boundary_sum, mut boundary_count) = (Vec::new(), Vec::new());
        if layout.boundary_edges > 0 {
            boundary_sum = vec![DVec3::ZERO; n];
            boundary_count = vec![0u32; n];
            for e in (0..edges.ends.len()).filter(|&e| edges.is_boundary(e as u32)) {
                let [a, b] = edges.ends[e].map(|v| v as usize);
                boundary_sum[a] += positions[b];
                boundary_sum[b] += positions[a];
                boundary_count[a] += 1;
                boundary_count[b] += 1;
            }
        }
        Self {
            sum,
            valence,
            boundary_sum,
            boundary_count,
        }
    }

    /// Old vertex `v` relaxed: Kobbelt's interior rule, the boundary rule on odd steps, or left
    /// in place (boundary vertices on even steps, corners, isolated vertices).
    fn relaxed(&self, positions: &[DVec3], v: usize, odd: bool) -> DVec3 {
        let here = positions[v];
        let on_boundary = self.boundary_count.get(v).copied().unwrap_or(0);
        if on_boundary == 0 && self.valence[v] > 0 {
            let n = self.valence[v] as f64;
            let alpha = (4.0 - 2.0 * (2.0 * std::f64::consts::PI / n).cos()) / 9.0;
            (1.0 - alpha) * here + alpha / n * self.sum[v]
        } else if odd && on_boundary == 2 {
            (4.0 * self.boundary_sum[v] + 19.0 * here) / 27.0
        } else {
            here
        }
    }
}

/// The new triangles, written in place per old edge (every interior old edge becomes the two
/// triangles of its flip, every boundary edge one).
fn connect(layout: &Layout) -> Vec<[u32; 3]> {
    let edge_count = layout.edges.ends.len();
    let mut out = vec![[0u32; 3]; layout.triangle_start.at(edge_count) as usize];
    write_by_item(&mut out, edge_count, &layout.triangle_start, |e, slots| {
        for (slot, t) in slots
            .iter_mut()
            .zip(layout.new_triangles(e).into_iter().flatten())
        {
            *slot = t;
        }
    });
    out
}

/// Calls `write(i, outputs of i)` for items `0..items`, where item i's outputs are
/// `out[start.at(i)..start.at(i + 1)]`, in parallel chunks of items: variable-sized outputs
/// written in place, with no per-item allocation and no concatenation.
fn write_by_item<T: Send>(
    out: &mut [T],
    items: usize,
    start: &Offsets,
    write: impl Fn(usize, &mut [T]) + Sync,
) {
    const CHUNK: usize = 1 << 14;
    let mut chunks = Vec::with_capacity(items.div_ceil(CHUNK));
    let mut rest = out;
    for first in (0..items).step_by(CHUNK) {
        let last = (first + CHUNK).min(items);
        let (chunk, tail) = rest.split_at_mut((start.at(last) - start.at(first)) as usize);
        chunks.push((first..last, chunk));
        rest = tail;
    }
    chunks.into_par_iter().for_each(|(range, mut chunk)| {
        for i in range {
            let (mine, tail) = chunk.split_at_mut((start.at(i + 1) - start.at(i)) as usize);
            write(i, mine);
            chunk = tail;
        }
    });
}

#[cfg(test)]
mod tests;
