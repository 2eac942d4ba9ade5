//! Where a region's border vertices get their welded ids: by lattice key in the weld map, or,
//! on a side two lattice regions share exactly, by their place along it (no lookup).

use super::border_lines::{line_of, span, BorderLines};
use super::region_mesh::RegionMesh;
use super::weld::{Key, KeyHashing, Segment};
use glam::Vec2;
use std::collections::HashMap;

/// The sides of a lattice region, in its border's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Side {
    Bottom,
    Top,
    Left,
    Right,
}

/// Per region, per [`Side`], the index of the side it shares exactly with another emitted
/// lattice region (the same span on the same line, and neither side holding any other point:
/// so both hold the same points, and no third region touches them), and how many such pairs
/// there are. Such a side's inner vertices belong to the two regions alone, so they are welded
/// by their place along the side, not looked up by key: the weld map keeps the rest (corners,
/// split sides, listed regions, a tile's neighbours).
pub(super) fn shared_sides(
    regions: &[RegionMesh],
    emitted: &[bool],
    borders: &[Vec<Segment>],
    lines: &BorderLines,
) -> (Vec<[Option<u32>; 4]>, usize) {
    let mut shared = vec![[None; 4]; regions.len()];
    let mut open: HashMap<(bool, i64, i64, i64), (usize, usize), KeyHashing> = HashMap::default();
    let mut pairs = 0;
    for (r, (region, border)) in regions.iter().zip(borders).enumerate() {
        let RegionMesh::Lattice(l) = region else {
            continue;
        };
        if !emitted[r] {
            continue;
        }
        let mut rest = border.as_slice();
        for (side, count) in l.side_segments().into_iter().enumerate() {
            let (run, after) = rest.split_at(count);
            rest = after;
            if !lines.holds_only_its_ends(run) {
                continue;
            }
            let (along_u, at) = line_of(run[0].1);
            let (lo, hi) = span(run, along_u);
            match open.remove(&(along_u, at, lo, hi)) {
                Some((other, other_side)) => {
                    shared[other][other_side] = Some(pairs as u32);
                    shared[r][side] = Some(pairs as u32);
                    pairs += 1;
                }
                None => {
                    open.insert((along_u, at, lo, hi), (r, side));
                }
            }
        }
    }
    (shared, pairs)
}

/// Where one region's border vertices get their welded ids.
pub(super) struct BorderIds<'a> {
    /// By lattice key, for every border vertex not on a shared side's inside.
    pub welded: &'a mut HashMap<Key, u32, KeyHashing>,
    /// Per shared side, its inner vertices' ids in order along it, filled by the first of its
    /// two regions to be welded.
    pub side_ids: &'a mut [Vec<u32>],
    /// This region's shared sides ([`shared_sides`]).
    pub shared: [Option<u32>; 4],
}

impl BorderIds<'_> {
    /// The id of the border vertex at `key` and `uv`, the `index`th inside `side` (none for a
    /// corner), appending it to `uvs` when it is new.
    pub fn place(
        &mut self,
        uvs: &mut Vec<Vec2>,
        key: Key,
        uv: Vec2,
        on: Option<(Side, usize)>,
    ) -> u32 {
        let mut add = || {
            uvs.push(uv);
            uvs.len() as u32 - 1
        };
        match on.and_then(|(side, index)| Some((self.shared[side as usize]?, index))) {
            Some((pair, index)) => {
                let ids = &mut self.side_ids[pair as usize];
                match ids.get(index) {
                    Some(&id) => id,
                    None => {
                        debug_assert_eq!(ids.len(), index, "a side is welded in order");
                        let id = add();
                        ids.push(id);
                        id
                    }
                }
            }
            None => *self.welded.entry(key).or_insert_with(add),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{shared_sides, Side};
    use crate::terrain::border_lines::BorderLines;
    use crate::terrain::lattice::LatticeRegion;
    use crate::terrain::region_mesh::RegionMesh;
    use crate::terrain::weld::RegionFrame;

    #[test]
    fn two_regions_share_a_side_only_where_they_hold_the_same_points() {
        let region = |x0, level| {
            let frame = RegionFrame {
                origin: (x0, 0),
                cells: [1, 1],
                cell_units: [81, 81],
            };
            RegionMesh::Lattice(LatticeRegion::new(&frame, level))
        };
        for (levels, paired) in [([2, 2], true), ([2, 4], false), ([3, 3], true)] {
            let regions = [region(0, levels[0]), region(81, levels[1])];
            let borders: Vec<_> = regions.iter().map(RegionMesh::border).collect();
            let ends: Vec<_> = borders.iter().flatten().map(|s| s.1).collect();
            let lines = BorderLines::of_segments(&ends);
            let (shared, pairs) = shared_sides(&regions, &[true, true], &borders, &lines);
            // The left region's right side against the right region's left, nothing else.
            let (right, left) = (
                shared[0][Side::Right as usize],
                shared[1][Side::Left as usize],
            );
            assert_eq!(right.is_some(), paired, "levels {levels:?}");
            assert_eq!(right, left, "levels {levels:?}");
            assert_eq!(pairs, usize::from(paired), "levels {levels:?}");
            // A region a tile lists only for its border (not emitted) shares nothing.
            let (_, pairs) = shared_sides(&regions, &[true, false], &borders, &lines);
            assert_eq!(pairs, 0);
        }
    }
}
