//! A starting guess for closest-point searches on a surface that is mostly a height field: a grid
//! over the mesh's two widest axes holding, per cell, one triangle whose centroid lies in or
//! near it. A point's cell names a triangle a few cells' widths from it at most, found by one
//! division per axis and no descent.
//!
//! Why: the Hausdorff search gives a point up as soon as some triangle lies nearer than the
//! largest distance found so far, and it first tries the triangle nearest to the previous
//! point. Consecutive samples of a coarse mesh (a greedy TIN's triangles, in insertion order;
//! a grid of samples per large triangle) lie farther apart than the reference's triangles are
//! wide, so that guess was usually too far and nearly every sample descended the reference's
//! BVH from its root: two thirds of `compare`'s Hausdorff time on the demo. The grid's guess
//! is only ever a starting bound: the search stays exact.

use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// No triangle's centroid in or near the cell (only in a grid with no triangle).
const EMPTY: u32 = u32::MAX;

/// Per cell of a grid over two axes, a triangle near it (see the module's comment).
pub(super) struct CellGuess {
    /// The axes the grid spans: the centroids' two widest.
    axes: [usize; 2],
    /// The grid's lower corner along `axes`.
    origin: [f32; 2],
    /// Cells per unit length (0 when the centroids span no length: one cell).
    per_unit: f32,
    /// Cells along `axes`.
    dims: [usize; 2],
    /// Row-major along `axes[0]`: a triangle index, or [`EMPTY`].
    cells: Vec<u32>,
}

impl CellGuess {
    /// The grid over `count` triangles, `centroid(t)` each: about two centroids a cell, each
    /// cell holding its smallest triangle index (the same grid whatever the threads do), and
    /// every cell without one given its nearest filled neighbour along its row, or a row with
    /// none the nearest filled row's.
    pub fn new(count: usize, centroid: impl Fn(usize) -> Vec3 + Sync) -> Self {
        let (lo, hi) = (0..count)
            .into_par_iter()
            .map(|t| {
                let c = centroid(t);
                (c, c)
            })
            .reduce(
                || (Vec3::INFINITY, Vec3::NEG_INFINITY),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        let extent = (hi - lo).max(Vec3::ZERO);
        let mut order = [0, 1, 2];
        order.sort_by(|&a, &b| extent[b].total_cmp(&extent[a]));
        let axes = [order[0], order[1]];
        let [wide, narrow] = axes.map(|a| extent[a]);
        // Square cells, about two centroids each; a flat set of centroids gets a row of cells.
        let cells_wanted = (count / 2).max(1) as f32;
        let side = (wide * narrow / cells_wanted)
            .sqrt()
            .max(wide / cells_wanted);
        let per_unit = if side > 0.0 && side.is_finite() {
            1.0 / side
        } else {
            0.0
        };
        let dims = [wide, narrow].map(|e| ((e * per_unit).floor() as usize + 1).max(1));
        let origin = axes.map(|a| if lo[a].is_finite() { lo[a] } else { 0.0 });
        let mut guess = Self {
            axes,
            origin,
            per_unit,
            dims,
            cells: Vec::new(),
        };
        let cells: Vec<AtomicU32> = (0..dims[0] * dims[1])
            .map(|_| AtomicU32::new(EMPTY))
            .collect();
        (0..count).into_par_iter().for_each(|t| {
            cells[guess.cell(centroid(t))].fetch_min(t as u32, Ordering::Relaxed);
        });
        guess.cells = cells.into_iter().map(AtomicU32::into_inner).collect();
        guess.fill_empty_cells();
        guess
    }

    /// A triangle whose centroid lies in or near `p`'s cell; `None` only for a grid over no
    /// triangle.
    pub fn triangle(&self, p: Vec3) -> Option<usize> {
        match self.cells[self.cell(p)] {
            EMPTY => None,
            t => Some(t as usize),
        }
    }

    /// The cell holding `p` (points outside the grid take its nearest edge cell).
    fn cell(&self, p: Vec3) -> usize {
        let [i, j] = [0, 1].map(|k| {
            let at = (p[self.axes[k]] - self.origin[k]) * self.per_unit;
            // A NaN lands on cell 0 too: `as` saturates and maps NaN to 0.
            (at.max(0.0) as usize).min(self.dims[k] - 1)
        });
        j * self.dims[0] + i
    }

    /// Gives every empty cell the triangle of its nearest filled cell along its row, then every
    /// row with none the nearest filled row's (ties to the lower index).
    fn fill_empty_cells(&mut self) {
        let width = self.dims[0];
        let full: Vec<usize> = (self.cells.chunks_mut(width).enumerate())
            .filter_map(|(r, row)| fill_nearest(row).then_some(r))
            .collect();
        if full.is_empty() {
            return;
        }
        for r in 0..self.dims[1] {
            let i = full.partition_point(|&f| f < r);
            let nearest = match (i.checked_sub(1).map(|b| full[b]), full.get(i)) {
                (_, Some(&f)) if f == r => continue,
                (Some(b), Some(&a)) => match r - b <= a - r {
                    true => b,
                    false => a,
                },
                (Some(f), None) | (None, Some(&f)) => f,
                (None, None) => unreachable!("some row is full"),
            };
            self.cells
                .copy_within(nearest * width..(nearest + 1) * width, r * width);
        }
    }
}

/// Fills each [`EMPTY`] of `row` with its nearest filled value (ties to the lower index);
/// whether it had any.
fn fill_nearest(row: &mut [u32]) -> bool {
    // Per cell, the nearest filled cell at or before it.
    let mut last = None;
    let before: Vec<Option<(usize, u32)>> = (row.iter().enumerate())
        .map(|(i, &c)| {
            if c != EMPTY {
                last = Some((i, c));
            }
            last
        })
        .collect();
    let Some(_) = last else { return false };
    let mut after = None;
    for i in (0..row.len()).rev() {
        if row[i] != EMPTY {
            after = Some((i, row[i]));
            continue;
        }
        row[i] = match (before[i], after) {
            (Some((b, vb)), Some((a, va))) => match i - b <= a - i {
                true => vb,
                false => va,
            },
            (Some((_, v)), None) | (None, Some((_, v))) => v,
            (None, None) => unreachable!("the row has a filled cell"),
        };
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_cell_names_a_triangle_whose_centroid_is_near() {
        // Centroids on a 40 x 10 lattice in the x-z plane, y small: the grid spans x and z, and
        // the guess for a point at a centroid lies within two lattice steps of it.
        let centroid =
            |t: usize| Vec3::new((t % 40) as f32, 0.01 * (t % 3) as f32, (t / 40) as f32);
        let guess = CellGuess::new(400, centroid);
        assert_eq!(guess.axes, [0, 2]);
        for t in 0..400 {
            let p = centroid(t);
            let g = guess.triangle(p).expect("every cell is filled");
            assert!(centroid(g).distance(p) <= 2.0 * 2f32.sqrt(), "{t} -> {g}");
        }
        // Far outside: the nearest edge cell, not a panic.
        assert!(guess.triangle(Vec3::new(-1e9, 0.0, 1e9)).is_some());
        assert!(guess.triangle(Vec3::NAN).is_some());
    }

    #[test]
    fn empty_cells_and_rows_take_their_nearest_filled_ones() {
        let mut row = [EMPTY, 7, EMPTY, EMPTY, EMPTY, 9, EMPTY];
        assert!(fill_nearest(&mut row));
        assert_eq!(row, [7, 7, 7, 7, 9, 9, 9]);
        let mut empty = [EMPTY; 3];
        assert!(!fill_nearest(&mut empty));
        assert_eq!(empty, [EMPTY; 3]);
        // 50 centroids along the bottom edge (x = 0..49, z = 0) and one at the top left
        // (z = 45): square cells of 9.4, a 6 x 5 grid whose rows 1 to 3 are empty.
        let centroid = |t: usize| match t {
            50 => Vec3::new(0.0, 0.0, 45.0),
            t => Vec3::new(t as f32, 0.0, 0.0),
        };
        let guess = CellGuess::new(51, centroid);
        assert_eq!((guess.axes, guess.dims), ([0, 2], [6, 5]));
        // Row 1 is nearer the bottom row: its cell at x = 25 is the bottom row's third, whose
        // smallest triangle is 19.
        assert_eq!(guess.triangle(Vec3::new(25.0, 0.0, 15.0)), Some(19));
        // Row 3 is nearer the top row, which triangle 50 fills alone.
        assert_eq!(guess.triangle(Vec3::new(25.0, 0.0, 35.0)), Some(50));
        assert_eq!(guess.triangle(Vec3::new(45.0, 0.0, 45.0)), Some(50));
    }

    #[test]
    fn degenerate_sets_still_answer() {
        assert_eq!(CellGuess::new(0, |_| Vec3::ZERO).triangle(Vec3::ONE), None);
        let one_point = CellGuess::new(5, |_| Vec3::splat(2.0));
        assert_eq!(one_point.triangle(Vec3::ZERO), Some(0));
        // All on a line: one row of cells, each about two centroids wide.
        let line = CellGuess::new(100, |t| Vec3::new(0.0, t as f32, 0.0));
        assert_eq!(line.dims[1], 1);
        let g = line.triangle(Vec3::new(0.0, 60.0, 0.0)).expect("filled");
        assert!((58..=61).contains(&g), "{g}");
    }
}
