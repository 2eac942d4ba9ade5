//! Level of detail: from the prepass's footprints to a plan (texture sizes, subdivision levels).

mod budget;
mod levels;
mod partition;
mod plan;
mod reduce;
mod run;
mod shards;
mod size;
mod texture;

pub use budget::{coarser_size, fit_budget, BudgetReport, GeometryCosts, GivenUp};
pub use levels::{
    leaf_needs, object_footprints, region_levels, LeafNeed, LevelLimit, RegionFootprint, RegionPlan,
};
pub use partition::choose_partition;
pub use plan::{
    ObjectCap, ObjectPlan, Plan, PrepassInfo, Stages, TextureLimit, TexturePlan, ViewObject,
    ViewPlan, Visibility,
};
pub use reduce::build_plan;
pub use run::{plan_from_prepass, plan_loaded, prepass_of, PlanRun, Planner};
pub use shards::{
    bake_items, plan_hash, split_into_shards, BakeItem, BakeLayout, Shard, ShardTable,
    UniformReference,
};
pub use texture::{texture_requirements, Requirement};
