//! The sizes a budget may step a texture through: **one axis halved at a time**, so a step
//! halves the texture's bytes instead of quartering them. With whole powers of two a budget
//! could only stop at a quarter of the memory it had, and it left up to three quarters of the
//! last texture's share unspent (the alley in Cycles at 25 % of the need: 2.53 MB spent of
//! 2.98, and the global bias won with the rest).
//!
//! That is for a target whose filter resolves each axis (`spare::Filter::PerAxis`); a mip
//! filter reads one level for both, so its textures step both axes at once, as before.
//!
//! Which axis goes first is the prepass's to say (the one whose halving costs fewer predicted
//! levels), so a street seen at a grazing angle loses its along-street texels before its
//! across-street ones. The sizes considered are the lattice of `i` halvings of the width and `j`
//! of the height with `|i - j| <= 1` (the plan's aspect kept to one power of two), and beyond
//! that only where one axis has reached the floor.

use super::coarser_size;
use super::spare::Filter;

/// A texture's candidate sizes: `(i, j)` halvings of width and height and the size they give.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SizeLattice {
    points: Vec<([u32; 2], [u32; 2])>,
}

impl SizeLattice {
    /// Every size the `filter`'s steps can reach from `size`, none below `floor` per axis: one
    /// axis at a time, or both at once.
    pub fn of(size: [u32; 2], floor: u32, filter: Filter) -> Self {
        let axis = |s: u32| -> Vec<u32> {
            let mut sizes = vec![s];
            while let Some(&last) = sizes.last().filter(|&&s| s > floor) {
                sizes.push(coarser_size([last, last], floor)[0]);
            }
            sizes
        };
        let (widths, heights) = (axis(size[0]), axis(size[1]));
        let (last_i, last_j) = (widths.len() - 1, heights.len() - 1);
        let reachable = |i: usize, j: usize| match filter {
            // Both at once, each axis until its floor.
            Filter::Isotropic => i == j.min(last_i) || j == i.min(last_j),
            // Within one halving of each other, then the axis left after the other's floor.
            Filter::PerAxis => {
                i.abs_diff(j) <= 1 || (i == last_i && j >= i) || (j == last_j && i >= j)
            }
        };
        let mut points = Vec::new();
        for (i, &width) in widths.iter().enumerate() {
            for (j, &height) in heights.iter().enumerate() {
                if reachable(i, j) {
                    points.push(([i as u32, j as u32], [width, height]));
                }
            }
        }
        Self { points }
    }

    /// The candidate sizes, in lattice order (the plan's own first).
    pub fn sizes(&self) -> impl Iterator<Item = [u32; 2]> + '_ {
        self.points.iter().map(|(_, size)| *size)
    }

    /// The steps from the plan's size to the smallest: at each, the axis whose halving costs the
    /// less predicted error (both at once where the lattice has no single-axis step) (`errors`, one per candidate in [`Self::sizes`] order; ties: the
    /// wider axis, then the width). Returns the indices of the sizes visited, the plan's first.
    pub fn path(&self, errors: &[f64]) -> Vec<usize> {
        let find = |ij: [u32; 2]| self.points.iter().position(|(p, _)| *p == ij);
        let mut at = 0;
        let mut path = vec![at];
        loop {
            let ([i, j], [width, height]) = self.points[at];
            let halve_width = find([i + 1, j]);
            let halve_height = find([i, j + 1]);
            let next = match (halve_width, halve_height) {
                (Some(u), Some(v)) => {
                    let by_error = errors[u].total_cmp(&errors[v]);
                    if by_error.then(height.cmp(&width)).is_le() {
                        u
                    } else {
                        v
                    }
                }
                (Some(u), None) => u,
                (None, Some(v)) => v,
                (None, None) => match find([i + 1, j + 1]) {
                    Some(both) => both,
                    None => return path,
                },
            };
            path.push(next);
            at = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lattice_keeps_the_aspect_within_one_halving_until_an_axis_floors() {
        let lattice = SizeLattice::of([64, 16], 8, Filter::PerAxis);
        let sizes: Vec<[u32; 2]> = lattice.sizes().collect();
        assert_eq!(sizes[0], [64, 16]);
        assert!(sizes.contains(&[32, 16]) && sizes.contains(&[64, 8]) && sizes.contains(&[32, 8]));
        assert!(
            !sizes.contains(&[16, 16]),
            "two halvings of one axis, none of the other"
        );
        assert!(
            sizes.contains(&[16, 8]) && sizes.contains(&[8, 8]),
            "past the floor of v"
        );
        // Every step of the path halves one axis, down to the floor.
        let path = lattice.path(&vec![0.0; sizes.len()]);
        let visited: Vec<[u32; 2]> = path.iter().map(|&k| sizes[k]).collect();
        assert_eq!(visited, [[64, 16], [32, 16], [32, 8], [16, 8], [8, 8]]);
    }

    #[test]
    fn the_path_halves_the_axis_that_costs_less_error() {
        let lattice = SizeLattice::of([16, 16], 4, Filter::PerAxis);
        let sizes: Vec<[u32; 2]> = lattice.sizes().collect();
        // Halving the height costs nothing, the width one level per halving.
        let errors: Vec<f64> = (lattice.points.iter())
            .map(|([i, _], _)| *i as f64)
            .collect();
        let path = lattice.path(&errors);
        let visited: Vec<[u32; 2]> = path.iter().map(|&k| sizes[k]).collect();
        // Never two halvings of one axis ahead of the other.
        assert_eq!(visited, [[16, 16], [16, 8], [8, 8], [8, 4], [4, 4]]);
    }

    #[test]
    fn a_mip_filter_steps_both_axes_as_coarser_size_does() {
        let lattice = SizeLattice::of([64, 16], 8, Filter::Isotropic);
        let sizes: Vec<[u32; 2]> = lattice.sizes().collect();
        let visited: Vec<[u32; 2]> = (lattice.path(&vec![0.0; sizes.len()]).iter())
            .map(|&k| sizes[k])
            .collect();
        let mut expected = vec![[64, 16]];
        while expected.last() != Some(&[8, 8]) {
            expected.push(coarser_size(*expected.last().unwrap(), 8));
        }
        assert_eq!(visited, expected);
        assert_eq!(sizes.len(), expected.len(), "nothing off the path measured");
    }
}
