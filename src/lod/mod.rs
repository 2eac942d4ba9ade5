//! Level of detail: from the prepass's footprints to a plan (texture sizes, subdivision levels).

mod levels;
mod partition;
mod plan;
mod run;
mod texture;

pub use levels::{
    leaf_needs, object_footprints, region_levels, LeafNeed, LevelLimit, RegionFootprint, RegionPlan,
};
pub use partition::choose_partition;
pub use plan::{
    build_plan, ObjectCap, ObjectPlan, Plan, PrepassInfo, Stages, TextureLimit, TexturePlan,
    ViewObject, ViewPlan, Visibility,
};
pub use run::{plan_loaded, PlanRun, Planner};
pub use texture::{texture_requirements, Requirement};
