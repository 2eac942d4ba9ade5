//! Shards: a bake cut into independent pieces that a scheduler (a Slurm job array, a render
//! farm's task list) runs one command each, balanced by their predicted output. The table is
//! written into the plan with the plan's hash, so a shard never bakes from another plan.
//!
//! The pieces are the bake's own units: one texture (with its tangent-space twin, for a terrain
//! normal map), or one terrain tile (planned or uniform reference). Every unit's files depend on
//! the plan alone, so the shards' files together are a single-process bake's, byte for byte.

use super::Plan;
use crate::scene::{Geometry, Scene};
use crate::terrain::{estimate_geometry_bytes, tiles, Tile};
use serde::{Deserialize, Serialize};

/// Which uniform reference a bake writes beside the planned meshes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UniformReference {
    /// The plan's finest level on the leaf grid (what one would bake without a plan).
    Finest,
    /// This level on the leaf grid.
    Level(u32),
    /// None: a large terrain's uniform reference can dwarf its plan (the demo's at 1920 x 1080
    /// is 24x its triangles), and a bake for rendering does not need it.
    Skip,
}

/// How a bake cuts and writes its terrains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BakeLayout {
    /// Tile side in leaves; `None`: every terrain is one tile (one file per mesh).
    pub tile_leaves: Option<u32>,
    /// The uniform reference beside the plan.
    pub uniform: UniformReference,
}

impl BakeLayout {
    /// The uniform reference level of `object`, a terrain, when one is baked.
    pub fn uniform_level(&self, scene: &Scene, plan: &Plan, object: usize) -> Option<u32> {
        match self.uniform {
            UniformReference::Finest => {
                Some(plan.objects[object].finest_uniform_level(scene.plan.subdivision.scheme))
            }
            UniformReference::Level(level) => Some(level),
            UniformReference::Skip => None,
        }
    }
}

/// One unit of baking work.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum BakeItem {
    /// Texture `texture` of the scene (a terrain normal map: both of its files).
    Texture {
        /// Index in the scene's textures.
        texture: usize,
    },
    /// One tile of terrain `object`: the planned mesh's, or the uniform reference's.
    Tile {
        /// Index in the scene's objects.
        object: usize,
        /// The tile's column and row.
        cell: [u32; 2],
        /// The uniform reference's tile (on the leaf grid) rather than the plan's.
        uniform: bool,
    },
}

/// The shards of a bake, as written into the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardTable {
    /// The plan's hash ([`plan_hash`]): a shard refuses a plan that does not have it.
    pub plan_hash: String,
    /// How terrains are tiled and which uniform reference is baked.
    pub layout: BakeLayout,
    /// Per shard, its items and predicted output.
    pub shards: Vec<Shard>,
}

/// One shard's work.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shard {
    /// Predicted bytes it makes (textures uncompressed, meshes at 28 bytes a triangle).
    pub predicted_bytes: u64,
    /// What it bakes, in the order a single-process bake would.
    pub items: Vec<BakeItem>,
}

/// Every item of a bake of `plan` with `layout`, in bake order, with its predicted bytes.
pub fn bake_items(scene: &Scene, plan: &Plan, layout: &BakeLayout) -> Vec<(BakeItem, u64)> {
    let scheme = scene.plan.subdivision.scheme;
    let mut items = Vec::new();
    for (object, o) in scene.objects.iter().enumerate() {
        let Geometry::Terrain(terrain) = &o.geometry else {
            continue;
        };
        let object_plan = &plan.objects[object];
        let Some(partition) = object_plan.partition() else {
            continue;
        };
        let levels = object_plan.levels();
        // By the regions' levels, whatever the mesher: what balances shards needs no mesh.
        let tile_bytes = |tile: &Tile, levels: &dyn Fn(u32) -> u32| -> u64 {
            (tile.regions.iter())
                .map(|&r| estimate_geometry_bytes(terrain, &[levels(r)], scheme))
                .sum()
        };
        for tile in tiles(&partition, layout.tile_leaves) {
            let bytes = tile_bytes(&tile, &|r| levels[r as usize]);
            items.push((
                BakeItem::Tile {
                    object,
                    cell: tile.cell,
                    uniform: false,
                },
                bytes,
            ));
        }
        if let Some(level) = layout.uniform_level(scene, plan, object) {
            for tile in tiles(&terrain.leaf_grid(), layout.tile_leaves) {
                let bytes = tile_bytes(&tile, &|_| level);
                items.push((
                    BakeItem::Tile {
                        object,
                        cell: tile.cell,
                        uniform: true,
                    },
                    bytes,
                ));
            }
        }
    }
    for (texture, t) in plan.textures.iter().enumerate() {
        items.push((BakeItem::Texture { texture }, t.bytes));
    }
    items
}

/// Cuts the bake of `plan` into `count` shards of about equal predicted bytes: the largest
/// item first onto the least loaded shard (ties to the lower shard), each shard's items then in
/// bake order. The same plan gives the same table.
pub fn split_into_shards(scene: &Scene, plan: &Plan, layout: BakeLayout, count: u32) -> ShardTable {
    assert!(count > 0, "at least one shard");
    let items = bake_items(scene, plan, &layout);
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(items[i].1), i));
    let mut shards = vec![(0u64, Vec::new()); count as usize];
    for i in order {
        let lightest = (0..shards.len())
            .min_by_key(|&s| (shards[s].0, s))
            .expect("count > 0");
        shards[lightest].0 += items[i].1;
        shards[lightest].1.push(i);
    }
    ShardTable {
        plan_hash: plan_hash(plan),
        layout,
        shards: (shards.into_iter())
            .map(|(predicted_bytes, mut indices)| {
                indices.sort_unstable();
                Shard {
                    predicted_bytes,
                    items: indices.into_iter().map(|i| items[i].0).collect(),
                }
            })
            .collect(),
    }
}

/// The plan's hash: 64-bit FNV-1a over its JSON without its shard table, in hex. It guards
/// against shards of different plans meeting in one bake, not against forgery.
pub fn plan_hash(plan: &Plan) -> String {
    let unsharded = Plan {
        shards: None,
        ..plan.clone()
    };
    let mut hash = crate::fnv::Fnv1a::default();
    hash.bytes(&serde_json::to_vec(&unsharded).expect("a plan serializes"));
    hash.hex()
}
