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

use super::weld::{Key, ListedRegion, RegionFrame};
use crate::mesh::EdgeTable;
use glam::{DVec3, Vec2};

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

    /// Calls `f` with every vertex's key and (u, v), in vertex order. `u_of` and `v_of` map a
    /// key's coordinates to the flat domain; they run once per column and once per row, not
    /// per vertex (their divisions per vertex were a third of welding's samples under `perf`).
    pub fn for_each_key_uv(
        &self,
        u_of: impl Fn(i64) -> f32,
        v_of: impl Fn(i64) -> f32,
        mut f: impl FnMut(Key, Vec2),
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
        let mut row = |columns: &[(i64, f32)], z: i64| {
            let kz = self.key_at(0, z).1;
            let v = v_of(kz);
            for &(kx, u) in columns {
                f((kx, kz), Vec2::new(u, v));
            }
        };
        for j in 0..=mz {
            row(&nodes, 3 * j);
            if self.odd && j < mz {
                row(&a, 3 * j + 1);
                row(&b, 3 * j + 2);
            }
        }
    }

    /// The boundary edges, directed as their triangles run (counter-clockwise around the
    /// region).
    pub fn border(&self) -> Vec<[u32; 2]> {
        let [mx, mz] = self.fine;
        let node = |i, j| self.node(i, j);
        let mut border = Vec::with_capacity(2 * (mx + mz));
        border.extend((0..mx).map(|i| [node(i + 1, 0), node(i, 0)]));
        border.extend((0..mx).map(|i| [node(i, mz), node(i + 1, mz)]));
        border.extend((0..mz).map(|j| [node(0, j), node(0, j + 1)]));
        border.extend((0..mz).map(|j| [node(mx, j + 1), node(mx, j)]));
        border
    }

    /// Calls `f` with every triangle in canonical order, and whether one of its sides lies on
    /// the border (only those can need stitching).
    pub fn for_each_triangle(&self, f: impl FnMut([u32; 3], bool)) {
        if self.odd {
            self.flipped_grid(f)
        } else {
            self.grid(f)
        }
    }

    /// The fine grid split along the base grid's diagonal.
    fn grid(&self, mut f: impl FnMut([u32; 3], bool)) {
        let [mx, mz] = self.fine;
        let node = |i, j| self.node(i, j);
        for j in 0..mz {
            // Centroids at a third of the row, then at two thirds.
            for i in 0..mx {
                f(
                    [node(i, j), node(i, j + 1), node(i + 1, j)],
                    j == 0 || i == 0,
                );
            }
            for i in 0..mx {
                let on_border = j + 1 == mz || i + 1 == mx;
                f(
                    [node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)],
                    on_border,
                );
            }
        }
    }

    /// The fine grid after one more sqrt(3) step: per cell the centroids `A` (of the triangle
    /// below the diagonal, at a third of the cell) and `B` (above it, at two thirds); every
    /// interior edge flipped into the two triangles joining its ends to the centroids beside it,
    /// every boundary edge one triangle with its centroid.
    fn flipped_grid(&self, mut f: impl FnMut([u32; 3], bool)) {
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
                (0..mx).for_each(|i| f([node(i, 0), a(i, 0), node(i + 1, 0)], true));
            } else {
                // The flips of the horizontal edges at v = j.
                for i in 0..mx {
                    f([b(i, j - 1), node(i, j), a(i, j)], false);
                    f([b(i, j - 1), a(i, j), node(i + 1, j)], false);
                }
            }
            // The first triangles of the diagonals' and the vertical edges' flips, then the
            // left and right borders' triangles.
            f([node(1, j), a(0, j), b(0, j)], false);
            for i in 1..mx {
                f([node(i, j), b(i - 1, j), a(i, j)], false);
                f([node(i + 1, j), a(i, j), b(i, j)], false);
            }
            f([node(0, j), node(0, j + 1), a(0, j)], true);
            f([node(mx, j), b(mx - 1, j), node(mx, j + 1)], true);
            // The flips' second triangles.
            f([a(0, j), node(0, j + 1), b(0, j)], false);
            for i in 1..mx {
                f([a(i, j), b(i - 1, j), node(i, j + 1)], false);
                f([a(i, j), node(i, j + 1), b(i, j)], false);
            }
            if j + 1 == mz {
                // The top border's triangles.
                (0..mx).for_each(|i| f([b(i, j), node(i, mz), node(i + 1, mz)], true));
            }
        }
    }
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
