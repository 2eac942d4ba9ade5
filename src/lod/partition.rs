//! Choosing a terrain's regions from the prepass: a quadtree over its leaves.
//!
//! A region's level is the finest any of its leaves asks for at the region's cell size
//! ([`super::levels::region_plan`]), so a region that holds both near and far ground is as fine
//! everywhere as its nearest pixel needs. Splitting it into quadrants lets each quadrant follow
//! its own pixels. Bottom-up, each node keeps whichever is cheaper in triangles: itself at its
//! own level, or its quadrants' best partitions; a tie keeps the node (fewer regions, fewer
//! stitches). Every region, whatever the choice, meets every one of its leaves' bounds, so the
//! choice moves cost, never the guarantee; except that a node whose own level `max_level` caps
//! cannot meet them, and it is split whatever the cost (its quadrants' cells are smaller, so
//! they can): the cap is for ground too close for any mesh, not for a region made too large.

use super::levels::{region_plan, LeafNeed};
use crate::scene::SubdivisionSettings;
use crate::terrain::{root_side, LeafRect, Partition, Terrain};

/// The cheapest quadtree partition of `terrain`'s leaves for their `needs`.
pub fn choose_partition(
    terrain: &Terrain,
    needs: &[LeafNeed],
    settings: &SubdivisionSettings,
) -> Partition {
    let leaves = terrain.leaves;
    let side = root_side(leaves);
    let grid = Partition::leaf_grid(leaves);
    let mut regions = Vec::new();
    for z in (0..leaves[1]).step_by(side as usize) {
        for x in (0..leaves[0]).step_by(side as usize) {
            let root = LeafRect {
                x0: x,
                z0: z,
                x1: x + side,
                z1: z + side,
            };
            regions.extend(cheapest(terrain, &grid, &root, needs, settings).1);
        }
    }
    Partition { leaves, regions }
}

/// The cheapest partition of `rect` and its triangle count.
fn cheapest(
    terrain: &Terrain,
    grid: &Partition,
    rect: &LeafRect,
    needs: &[LeafNeed],
    settings: &SubdivisionSettings,
) -> (u64, Vec<LeafRect>) {
    let plan = region_plan(terrain, grid, 0, rect, needs, settings);
    let capped = plan.limited_by == Some(super::LevelLimit::MaxLevel);
    let [cx, cz] = terrain.cells_per_region.map(u64::from);
    let own = 2 * cx * cz * settings.scheme.triangles_per_base_triangle(plan.level);
    if rect.size() == [1, 1] {
        return (own, vec![*rect]);
    }
    let (split_cost, split) = rect
        .quadrants()
        .iter()
        .map(|q| cheapest(terrain, grid, q, needs, settings))
        .fold((0u64, Vec::new()), |(cost, mut all), (c, r)| {
            all.extend(r);
            (cost.saturating_add(c), all)
        });
    if split_cost < own || capped {
        (split_cost, split)
    } else {
        (own, vec![*rect])
    }
}
