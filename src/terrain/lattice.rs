//! A region's sqrt(3) refinement written down directly: in the flat (u, v) domain the result of
//! `L` steps on the base grid is a known lattice, so it is generated in output order, with no
//! edge table and no topological step.
//!
//! Two steps of flat sqrt(3) on a grid of cells split along one diagonal give the same grid with
//! a third of the spacing (the interior rotates by 30 degrees per step, so twice is the grid's
//! own lattice again; the boundary, untouched on the even step and trisected on the odd one,
//! becomes the finer grid's boundary). So level `2k` is the grid refined `3^k` times, and level
//! `2k + 1` is that grid after one more (even) step: two centroids per cell, every interior edge
//! flipped into the two triangles joining its ends to the centroids beside it, every boundary
//! edge one triangle with its centroid. `tests/suite/terrain.rs` checks the lattice against the
//! topological steps, vertex for vertex and triangle for triangle.
//!
//! Both refinements hand the stitch the same canonical mesh ([`from_steps`]): vertices in
//! lattice-key order (rows of v, then u), each triangle starting at its smallest vertex, and
//! triangles in the order of their centroids (rows of v, then u). The lattice emits exactly that
//! order, row by row, so it never sorts, and it stores nothing: the stitch asks it for each
//! vertex and triangle as it writes the welded mesh.

use super::weld::{Key, ListedRegion, RegionFrame, Segment};
use crate::mesh::EdgeTable;
use glam::DVec3;

/// A region refined `level` steps, known as a lattice: its vertices, triangles and border are
/// formulas of their index, so nothing is stored until the stitch writes the welded mesh.
#[derive(Debug, Clone, Copy)]
pub(super) struct LatticeRegion {
    origin: Key,
    /// Fine cells along u and v: the base cells refined `3^(level / 2)` times.
    fine: [usize; 2],
    /// A third of a fine cell in lattice units: where an odd level's centroids lie.
    third: [i64; 2],
    /// Whether the level is odd (the fine grid after one more step).
    odd: bool,
}

impl LatticeRegion {
    /// `frame`'s region refined `level` steps.
    pub fn new(frame: &RegionFrame, level: u32) -> Self {
        let refine = 3i64.pow(level / 2);
        Self {
            origin: frame.origin,
            fine: frame.cells.map(|c| c as usize * refine as usize),
            third: [0, 1].map(|a| {
                debug_assert_eq!(frame.cell_units[a] % (3 * refine), 0);
                frame.cell_units[a] / (3 * refine)
            }),
            odd: level % 2 == 1,
        }
    }

    /// Vertices per row of nodes: the nodes, then (odd levels) the A and B centroids of the
    /// cells above them.
    fn stride(&self) -> usize {
        let mx = self.fine[0];
        if self.odd {
            3 * mx + 1
        } else {
            mx + 1
        }
    }

    fn node(&self, i: usize, j: usize) -> u32 {
        (j * self.stride() + i) as u32
    }

    /// The key of the point `(x, z)` thirds of a fine cell from the origin.
    fn key_at(&self, x: i64, z: i64) -> Key {
        (
            self.origin.0 + self.third[0] * x,
            self.origin.1 + self.third[1] * z,
        )
    }

    /// How many vertices the region has.
    pub fn vertex_count(&self) -> usize {
        let [mx, mz] = self.fine;
        self.stride() * mz + mx + 1
    }

    /// How many triangles the region has.
    pub fn triangle_count(&self) -> usize {
        let [mx, mz] = self.fine;
        if self.odd {
            3 * 2 * mx * mz
        } else {
            2 * mx * mz
        }
    }

    /// Vertex `v`'s key.
    pub fn key(&self, v: u32) -> Key {
        let mx = self.fine[0] as i64;
        let stride = self.stride() as i64;
        let (j, r) = (v as i64 / stride, v as i64 % stride);
        match r {
            r if r <= mx => self.key_at(3 * r, 3 * j),
            r if r <= 2 * mx => self.key_at(3 * (r - mx - 1) + 1, 3 * j + 1),
            r => self.key_at(3 * (r - 2 * mx - 1) + 2, 3 * j + 2),
        }
    }

    /// Calls `f` with every row of vertices, in vertex order. `u_of` and `v_of` map a key's
    /// coordinates to the flat domain; they run once per column and once per row, not per
    /// vertex (their divisions per vertex were a third of welding's samples under `perf`).
    /// A row says which of its vertices lie on the border, so that welding looks up only
    /// those and copies the rest a row at a time.
    pub fn for_each_row(
        &self,
        u_of: impl Fn(i64) -> f32,
        v_of: impl Fn(i64) -> f32,
        mut f: impl FnMut(&LatticeRow<'_>),
    ) {
        let [mx, mz] = self.fine.map(|m| m as i64);
        // A row's columns, at `offset` thirds of a fine cell: nodes (0), A (1) and B (2)
        // centroids.
        let columns = |offset: i64, count: i64| -> Vec<(i64, f32)> {
            (0..count)
                .map(|i| {
                    let kx = self.key_at(3 * i + offset, 0).0;
                    (kx, u_of(kx))
                })
                .collect()
        };
        let nodes = columns(0, mx + 1);
        let [a, b] = match self.odd {
            true => [columns(1, mx), columns(2, mx)],
            false => [Vec::new(), Vec::new()],
        };
        let mut row = |columns: &[(i64, f32)], z: i64, border| {
            let kz = self.key_at(0, z).1;
            f(&LatticeRow {
                kz,
                v: v_of(kz),
                columns,
                border,
            });
        };
        for j in 0..=mz {
            let edge = j == 0 || j == mz;
            let border = if edge {
                RowBorder::All
            } else {
                RowBorder::Ends
            };
            row(&nodes, 3 * j, border);
            if self.odd && j < mz {
                row(&a, 3 * j + 1, RowBorder::None);
                row(&b, 3 * j + 2, RowBorder::None);
            }
        }
    }

    /// How many segments of [`Self::border`] lie on each side, in its order: bottom, top,
    /// left, right.
    pub fn side_segments(&self) -> [usize; 4] {
        let [mx, mz] = self.fine;
        [mx, mx, mz, mz]
    }

    /// The boundary edges, directed as their triangles run (counter-clockwise around the
    /// region), with their ends' keys: made from the nodes' indices, with no division per
    /// vertex as [`Self::key`] takes (4-6 % of a 1024-region stitch's samples under `perf`).
    pub fn border(&self) -> Vec<Segment> {
        let [mx, mz] = self.fine;
        let end = |i: usize, j: usize| (self.node(i, j), self.key_at(3 * i as i64, 3 * j as i64));
        let segment = |(a, ka): (u32, Key), (b, kb): (u32, Key)| ([a, b], [ka, kb]);
        let mut border = Vec::with_capacity(2 * (mx + mz));
        border.extend((0..mx).map(|i| segment(end(i + 1, 0), end(i, 0))));
        border.extend((0..mx).map(|i| segment(end(i, mz), end(i + 1, mz))));
        border.extend((0..mz).map(|j| segment(end(0, j), end(0, j + 1))));
        border.extend((0..mz).map(|j| segment(end(mx, j + 1), end(mx, j))));
        border
    }

    /// Calls `f` with every triangle in canonical order, in runs: a row's interior is one run
    /// (its triangles are a pattern shifted one vertex at a time), which the stitch writes
    /// without a branch or a bounds check per triangle; what may touch the border comes one
    /// triangle at a time.
    pub fn for_each_run(&self, f: impl FnMut(TriangleRun)) {
        if self.odd {
            self.flipped_grid(f)
        } else {
            self.grid(f)
        }
    }

    /// The fine grid split along the base grid's diagonal.
    fn grid(&self, mut f: impl FnMut(TriangleRun)) {
        let [mx, mz] = self.fine;
        let node = |i, j| self.node(i, j);
        for j in 0..mz {
            // Centroids at a third of the row, then at two thirds.
            let below = |i| [node(i, j), node(i, j + 1), node(i + 1, j)];
            let above = |i| [node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)];
            if j == 0 {
                (0..mx).for_each(|i| f(TriangleRun::One(below(i), true)));
            } else {
                f(TriangleRun::One(below(0), true));
                f(TriangleRun::strip(below(1), mx - 1));
            }
            if j + 1 == mz {
                (0..mx).for_each(|i| f(TriangleRun::One(above(i), true)));
            } else {
                f(TriangleRun::strip(above(0), mx - 1));
                f(TriangleRun::One(above(mx - 1), true));
            }
        }
    }

    /// The fine grid after one more sqrt(3) step: per cell the centroids `A` (of the triangle
    /// below the diagonal, at a third of the cell) and `B` (above it, at two thirds); every
    /// interior edge flipped into the two triangles joining its ends to the centroids beside it,
    /// every boundary edge one triangle with its centroid.
    fn flipped_grid(&self, mut f: impl FnMut(TriangleRun)) {
        let [mx, mz] = self.fine;
        let stride = self.stride();
        let node = |i, j| self.node(i, j);
        let a = |i: usize, j: usize| (j * stride + mx + 1 + i) as u32;
        let b = |i: usize, j: usize| (j * stride + 2 * mx + 1 + i) as u32;
        for j in 0..mz {
            // Centroid rows in increasing v (in ninths of a cell: 9j, 9j + 1, 3, 4, 5, 6, 8) and
            // increasing u within each: the canonical order.
            if j == 0 {
                // The bottom border's triangles.
                (0..mx).for_each(|i| {
                    f(TriangleRun::One(
                        [node(i, 0), a(i, 0), node(i + 1, 0)],
                        true,
                    ))
                });
            } else {
                // The flips of the horizontal edges at v = j.
                f(TriangleRun::pairs(
                    [b(0, j - 1), node(0, j), a(0, j)],
                    [b(0, j - 1), a(0, j), node(1, j)],
                    mx,
                ));
            }
            // The first triangles of the diagonals' and the vertical edges' flips, then the
            // left and right borders' triangles.
            f(TriangleRun::One([node(1, j), a(0, j), b(0, j)], false));
            f(TriangleRun::pairs(
                [node(1, j), b(0, j), a(1, j)],
                [node(2, j), a(1, j), b(1, j)],
                mx - 1,
            ));
            f(TriangleRun::One(
                [node(0, j), node(0, j + 1), a(0, j)],
                true,
            ));
            f(TriangleRun::One(
                [node(mx, j), b(mx - 1, j), node(mx, j + 1)],
                true,
            ));
            // The flips' second triangles.
            f(TriangleRun::One([a(0, j), node(0, j + 1), b(0, j)], false));
            f(TriangleRun::pairs(
                [a(1, j), b(0, j), node(1, j + 1)],
                [a(1, j), node(1, j + 1), b(1, j)],
                mx - 1,
            ));
            if j + 1 == mz {
                // The top border's triangles.
                (0..mx).for_each(|i| {
                    f(TriangleRun::One(
                        [b(i, j), node(i, mz), node(i + 1, mz)],
                        true,
                    ))
                });
            }
        }
    }
}

/// Triangles of a lattice region, as [`LatticeRegion::for_each_run`] hands them out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum TriangleRun {
    /// One triangle, and whether one of its sides may lie on the border (only those can need
    /// stitching).
    One([u32; 3], bool),
    /// `count` repeats of `pattern`'s first `per_repeat` triangles (1 or 2), every vertex one
    /// further at each repeat; none has a side on the border.
    Interior {
        pattern: [[u32; 3]; 2],
        per_repeat: usize,
        count: usize,
    },
}

impl TriangleRun {
    fn strip(first: [u32; 3], count: usize) -> Self {
        Self::Interior {
            pattern: [first; 2],
            per_repeat: 1,
            count,
        }
    }

    fn pairs(first: [u32; 3], second: [u32; 3], count: usize) -> Self {
        Self::Interior {
            pattern: [first, second],
            per_repeat: 2,
            count,
        }
    }
}

/// One row of a lattice region's vertices: the key's `kz` and its v, and per vertex its `kx`
/// and u.
pub(super) struct LatticeRow<'a> {
    pub kz: i64,
    pub v: f32,
    pub columns: &'a [(i64, f32)],
    pub border: RowBorder,
}

/// Which of a lattice row's vertices lie on its region's border ([`LatticeRegion::border`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum RowBorder {
    /// Every one: the first and the last row of nodes.
    All,
    /// The first and the last: the other rows of nodes.
    Ends,
    /// None: the rows of centroids.
    None,
}

/// A refinement made by a scheme's steps, listed: native sqrt(3)'s in the canonical
/// order the lattice emits (vertices by key, v then u; each triangle rotated to start at its
/// smallest vertex, which keeps its winding; triangles by their centroid, v then u), the other
/// schemes' (whose interior vertices leave the lattice) as they come. `units` scales a flat
/// (u, v) position to its lattice key.
pub(super) fn from_steps(
    uv: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    units: [i64; 2],
    on_lattice: bool,
) -> anyhow::Result<ListedRegion> {
    let keys: Vec<Key> = (uv.iter())
        .map(|p| {
            (
                (p.x * units[0] as f64).round() as i64,
                (p.y * units[1] as f64).round() as i64,
            )
        })
        .collect();
    let (keys, triangles, off_lattice) = if on_lattice {
        let (keys, triangles) = canonical(&keys, &triangles);
        (keys, triangles, None)
    } else {
        (keys, triangles, Some(uv))
    };
    let edges = EdgeTable::new(&triangles)?;
    let border = (0..edges.ends.len())
        .filter(|&e| edges.is_boundary(e as u32))
        .map(|e| edges.ends[e])
        .collect();
    Ok(ListedRegion {
        keys,
        off_lattice,
        triangles,
        border,
    })
}

/// Lattice points `raw` and triangles over them in canonical order.
fn canonical(raw: &[Key], triangles: &[[u32; 3]]) -> (Vec<Key>, Vec<[u32; 3]>) {
    let mut order: Vec<u32> = (0..raw.len() as u32).collect();
    order.sort_unstable_by_key(|&v| (raw[v as usize].1, raw[v as usize].0));
    let mut rank = vec![0u32; raw.len()];
    for (new, &old) in order.iter().enumerate() {
        rank[old as usize] = new as u32;
    }
    let keys: Vec<Key> = order.iter().map(|&v| raw[v as usize]).collect();
    let mut canonical: Vec<[u32; 3]> = (triangles.iter())
        .map(|t| {
            let t = t.map(|v| rank[v as usize]);
            let first = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
            [t[first], t[(first + 1) % 3], t[(first + 2) % 3]]
        })
        .collect();
    let centroid = |t: &[u32; 3]| {
        let sum = |f: fn(&Key) -> i64| t.iter().map(|&v| f(&keys[v as usize])).sum::<i64>();
        (sum(|k| k.1), sum(|k| k.0))
    };
    canonical.sort_unstable_by_key(centroid);
    (keys, canonical)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Every triangle a region hands out, and whether it came as one that may touch the border.
    fn triangles(region: &LatticeRegion) -> Vec<([u32; 3], bool)> {
        let mut out = Vec::new();
        region.for_each_run(|run| match run {
            TriangleRun::One(t, on_border) => out.push((t, on_border)),
            TriangleRun::Interior {
                pattern,
                per_repeat,
                count,
            } => {
                for i in 0..count as u32 {
                    for t in &pattern[..per_repeat] {
                        out.push((t.map(|v| v + i), false));
                    }
                }
            }
        });
        out
    }

    /// The stitch looks up only what the lattice says touches the border: the rows flag exactly
    /// the border's vertices, and no triangle handed out as interior has a side on the border
    /// (the stitch would leave a T-junction there). Every triangle comes once, as counted.
    #[test]
    fn rows_and_runs_say_exactly_what_touches_the_border() {
        for cells in [[1, 1], [1, 3], [2, 2], [4, 3]] {
            for level in 0..6 {
                let frame = RegionFrame {
                    origin: (0, 0),
                    cells,
                    cell_units: [81, 81],
                };
                let region = LatticeRegion::new(&frame, level);
                let border = region.border();
                let border_vertices: HashSet<u32> = border.iter().flat_map(|s| s.0).collect();
                for &(edge, ends) in &border {
                    assert_eq!(ends, edge.map(|v| region.key(v)), "a border end's key");
                }
                let mut flagged = HashSet::new();
                let mut vertex = 0u32;
                region.for_each_row(
                    |kx| kx as f32,
                    |kz| kz as f32,
                    |row| {
                        let n = row.columns.len() as u32;
                        for k in 0..n {
                            let on = match row.border {
                                RowBorder::All => true,
                                RowBorder::Ends => k == 0 || k + 1 == n,
                                RowBorder::None => false,
                            };
                            if on {
                                flagged.insert(vertex + k);
                            }
                        }
                        vertex += n;
                    },
                );
                let what = format!("cells {cells:?}, level {level}");
                assert_eq!(vertex as usize, region.vertex_count(), "{what}");
                assert_eq!(flagged, border_vertices, "{what}");
                let sides: HashSet<[u32; 2]> = border
                    .iter()
                    .map(|&([a, b], _)| [a.min(b), a.max(b)])
                    .collect();
                let all = triangles(&region);
                assert_eq!(all.len(), region.triangle_count(), "{what}");
                let distinct: HashSet<[u32; 3]> = all.iter().map(|&(t, _)| t).collect();
                assert_eq!(distinct.len(), all.len(), "{what}: a triangle twice");
                for (t, on_border) in all {
                    let touches = (0..3).any(|k| {
                        let (a, b) = (t[k], t[(k + 1) % 3]);
                        sides.contains(&[a.min(b), a.max(b)])
                    });
                    assert!(on_border || !touches, "{what}: {t:?} has a border side");
                }
            }
        }
    }
}
