//! Tiles: the unit a terrain is baked, written and sharded in. A tile is a square of the leaf
//! grid, `side` leaves across, and holds the regions whose first leaf lies in it (a region
//! larger than a tile belongs to one tile). A tile is built with its neighbours' borders only
//! (`build::build_terrain_tile`), so its memory is the tile's, and its triangles are exactly
//! the whole terrain's: stitching looks at nothing but the neighbours' border vertices, which
//! every tile computes from the same lattice key, bit for bit.

use super::{LeafRect, Partition};

/// One tile of a terrain's partition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tile {
    /// Its column and row in the tile grid.
    pub cell: [u32; 2],
    /// Its regions, indices into the partition's, ascending.
    pub regions: Vec<u32>,
}

/// The non-empty tiles of `partition`, `side` leaves across (`None`: one tile, the whole
/// terrain), row by row.
pub fn tiles(partition: &Partition, side: Option<u32>) -> Vec<Tile> {
    let side = side.unwrap_or(u32::MAX).max(1);
    let columns = partition.leaves[0].div_ceil(side);
    let mut cells: std::collections::BTreeMap<(u32, u32), Vec<u32>> = Default::default();
    for (r, rect) in partition.regions.iter().enumerate() {
        let cell = (rect.z0 / side, rect.x0 / side);
        cells.entry(cell).or_default().push(r as u32);
    }
    debug_assert!(cells.keys().all(|&(_, column)| column < columns));
    (cells.into_iter())
        .map(|((row, column), regions)| Tile {
            cell: [column, row],
            regions,
        })
        .collect()
}

/// The regions a tile's stitching sees, ascending: its own (`true`) and every region touching
/// their bounding rectangle (`false`), whose border vertices its border triangles may meet.
pub(super) fn with_neighbours(partition: &Partition, tile: &[u32]) -> (Vec<u32>, Vec<bool>) {
    if tile.len() == partition.regions.len() {
        return (tile.to_vec(), vec![true; tile.len()]);
    }
    let rects = tile.iter().map(|&r| partition.regions[r as usize]);
    let bounds = rects
        .reduce(|a, b| LeafRect {
            x0: a.x0.min(b.x0),
            z0: a.z0.min(b.z0),
            x1: a.x1.max(b.x1),
            z1: a.z1.max(b.z1),
        })
        .expect("a tile has regions");
    let touches = |r: &LeafRect| {
        r.x0 <= bounds.x1 && bounds.x0 <= r.x1 && r.z0 <= bounds.z1 && bounds.z0 <= r.z1
    };
    let mut own = tile.iter().peekable();
    let mut ids = Vec::new();
    let mut emitted = Vec::new();
    for (r, rect) in partition.regions.iter().enumerate() {
        let r = r as u32;
        let is_own = own.next_if_eq(&&r).is_some();
        if is_own || touches(rect) {
            ids.push(r);
            emitted.push(is_own);
        }
    }
    assert!(own.next().is_none(), "a tile's regions are ascending");
    (ids, emitted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_hold_the_regions_that_start_in_them() {
        // 4x2 leaves: a 2x2 region at the origin, then single leaves.
        let mut regions = vec![LeafRect {
            x0: 0,
            z0: 0,
            x1: 2,
            z1: 2,
        }];
        for z in 0..2 {
            for x in 2..4 {
                regions.push(LeafRect::leaf(x, z));
            }
        }
        let partition = Partition {
            leaves: [4, 2],
            regions,
        };
        let whole = tiles(&partition, None);
        assert_eq!(whole.len(), 1);
        assert_eq!(whole[0].regions, [0, 1, 2, 3, 4]);
        let split = tiles(&partition, Some(1));
        let cells: Vec<[u32; 2]> = split.iter().map(|t| t.cell).collect();
        // Leaves (1, 0), (0, 1) and (1, 1) are the big region's: no tile there.
        assert_eq!(cells, [[0, 0], [2, 0], [3, 0], [2, 1], [3, 1]]);
        let (ids, emitted) = with_neighbours(&partition, &split[2].regions);
        // Leaf (3, 0): the big region does not touch it, the three leaves beside it do (one
        // only at a corner).
        assert_eq!(ids, [1, 2, 3, 4]);
        assert_eq!(emitted, [false, true, false, false]);
    }
}
