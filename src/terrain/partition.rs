//! How a terrain is cut into regions, each of which gets its own subdivision level.
//!
//! The prepass measures footprints per *leaf*, a cell of a fixed grid over the terrain's (u, v)
//! square; a [`Partition`] groups leaves into rectangular regions. An explicit `regions` grid in
//! the scene is the partition whose regions are its leaves; otherwise the plan chooses a
//! quadtree over the leaf grid (see `lod::partition`), so near ground gets small regions and far
//! ground large ones. Every region has the same `cells_per_region` base cells whatever its
//! size: a large region has large cells and starts coarse.

use glam::Vec2;
use serde::{Deserialize, Serialize};

/// A rectangle of leaves, half-open: leaves `x0..x1` along u and `z0..z1` along v.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct LeafRect {
    /// First leaf column.
    pub x0: u32,
    /// First leaf row.
    pub z0: u32,
    /// One past the last leaf column.
    pub x1: u32,
    /// One past the last leaf row.
    pub z1: u32,
}

impl LeafRect {
    /// The one leaf `(x, z)`.
    pub fn leaf(x: u32, z: u32) -> Self {
        Self {
            x0: x,
            z0: z,
            x1: x + 1,
            z1: z + 1,
        }
    }

    /// Leaves along u and v.
    pub fn size(&self) -> [u32; 2] {
        [self.x1 - self.x0, self.z1 - self.z0]
    }

    /// The four quadrants (a side of one leaf is not halved), row-major.
    pub fn quadrants(&self) -> Vec<LeafRect> {
        let split = |a: u32, b: u32| {
            if b - a > 1 {
                vec![(a, (a + b) / 2), ((a + b) / 2, b)]
            } else {
                vec![(a, b)]
            }
        };
        let mut out = Vec::with_capacity(4);
        for &(z0, z1) in &split(self.z0, self.z1) {
            for &(x0, x1) in &split(self.x0, self.x1) {
                out.push(LeafRect { x0, z0, x1, z1 });
            }
        }
        out
    }

    /// Leaf indices (row-major, x fastest, in a grid `leaves[0]` wide) inside the rectangle.
    pub fn leaf_indices(&self, leaves: [u32; 2]) -> impl Iterator<Item = usize> + '_ {
        (self.z0..self.z1)
            .flat_map(move |z| (self.x0..self.x1).map(move |x| (z * leaves[0] + x) as usize))
    }
}

/// Regions as rectangles of a leaf grid; they tile the grid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Partition {
    /// Leaves along u and v.
    pub leaves: [u32; 2],
    /// The regions, each a rectangle of leaves.
    pub regions: Vec<LeafRect>,
}

impl Partition {
    /// Every leaf its own region, row-major: the explicit `regions` grid, and uniform
    /// subdivision's partition.
    pub fn leaf_grid(leaves: [u32; 2]) -> Self {
        let regions = (0..leaves[1])
            .flat_map(|z| (0..leaves[0]).map(move |x| LeafRect::leaf(x, z)))
            .collect();
        Self { leaves, regions }
    }

    /// Per leaf (row-major, x fastest), the index of the region holding it.
    pub fn region_of_leaf(&self) -> Vec<u32> {
        let mut of_leaf = vec![0; (self.leaves[0] * self.leaves[1]) as usize];
        for (r, rect) in self.regions.iter().enumerate() {
            rect.leaf_indices(self.leaves)
                .for_each(|l| of_leaf[l] = r as u32);
        }
        of_leaf
    }

    /// The (u, v) rectangle `(lo, hi)` of a leaf rectangle.
    pub fn uv_rect(&self, rect: &LeafRect) -> (Vec2, Vec2) {
        let [nx, nz] = self.leaves.map(|n| n as f32);
        (
            Vec2::new(rect.x0 as f32 / nx, rect.z0 as f32 / nz),
            Vec2::new(rect.x1 as f32 / nx, rect.z1 as f32 / nz),
        )
    }

    /// Checks that the regions tile the leaf grid exactly once: what a plan read from a file
    /// must satisfy before it is baked.
    pub fn validate(&self) -> Result<(), String> {
        let [nx, nz] = self.leaves;
        if nx == 0 || nz == 0 {
            return Err(format!("leaf grid {:?} is empty", self.leaves));
        }
        let mut covered = vec![false; (nx * nz) as usize];
        for (i, r) in self.regions.iter().enumerate() {
            if r.x0 >= r.x1 || r.z0 >= r.z1 || r.x1 > nx || r.z1 > nz {
                return Err(format!(
                    "region {i} {r:?} is empty or outside the {nx}x{nz} leaf grid"
                ));
            }
            for leaf in r.leaf_indices(self.leaves) {
                if std::mem::replace(&mut covered[leaf], true) {
                    return Err(format!("region {i} {r:?} overlaps an earlier region"));
                }
            }
        }
        match covered.iter().position(|&c| !c) {
            Some(leaf) => Err(format!(
                "leaf ({}, {}) belongs to no region",
                leaf as u32 % nx,
                leaf as u32 / nx
            )),
            None => Ok(()),
        }
    }
}

/// The leaf grid lodplan measures on when the scene names no `regions`: square roots of
/// `2^D` leaves (as many roots along the longer axis as the aspect asks), a leaf at least two
/// height-map cells wide, and at most 64 leaves along the shorter axis: finer than a quadtree
/// region ever needs to be, coarse enough that every leaf is a few proxy cells.
pub fn adaptive_leaf_grid(heightmap_cells: [u32; 2]) -> [u32; 2] {
    let [cx, cz] = heightmap_cells.map(|n| n.max(1) as f64);
    let (short, long) = (cx.min(cz), cx.max(cz));
    let depth = (short / 2.0).log2().floor().clamp(0.0, 6.0) as u32;
    let roots = ((long / short).round() as u32).max(1);
    let side = 1u32 << depth;
    if cx >= cz {
        [roots * side, side]
    } else {
        [side, roots * side]
    }
}

/// The side, in leaves, of the square quadtree roots a leaf grid is made of: the largest power
/// of two dividing both of its sides.
pub fn root_side(leaves: [u32; 2]) -> u32 {
    1 << leaves[0].trailing_zeros().min(leaves[1].trailing_zeros())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrants_tile_their_parent() {
        let r = LeafRect {
            x0: 4,
            z0: 2,
            x1: 8,
            z1: 3,
        };
        let q = r.quadrants();
        assert_eq!(q.len(), 2, "a one-leaf-high rectangle splits along u only");
        let p = Partition {
            leaves: [8, 3],
            regions: [
                q,
                vec![
                    LeafRect {
                        x0: 0,
                        z0: 0,
                        x1: 8,
                        z1: 2,
                    },
                    LeafRect {
                        x0: 0,
                        z0: 2,
                        x1: 4,
                        z1: 3,
                    },
                ],
            ]
            .concat(),
        };
        p.validate().unwrap();
    }

    #[test]
    fn adaptive_grids_have_square_power_of_two_roots() {
        assert_eq!(adaptive_leaf_grid([127, 95]), [32, 32]);
        assert_eq!(adaptive_leaf_grid([4095, 2047]), [128, 64]);
        assert_eq!(adaptive_leaf_grid([2, 2]), [1, 1]);
        assert_eq!(root_side([128, 64]), 64);
        assert_eq!(root_side([6, 4]), 2);
    }

    #[test]
    fn overlaps_and_holes_are_refused() {
        let mut p = Partition::leaf_grid([2, 2]);
        p.validate().unwrap();
        p.regions[1] = p.regions[0];
        assert!(p.validate().unwrap_err().contains("overlaps"));
        p.regions.remove(1);
        assert!(p.validate().unwrap_err().contains("no region"));
    }
}
