//! Level of detail: from the prepass's footprints to a plan (texture sizes, subdivision levels).

mod levels;
mod plan;
mod run;
mod texture;

pub use levels::{object_footprints, region_levels, LevelLimit, RegionFootprint, RegionPlan};
pub use plan::{
    build_plan, ObjectCap, ObjectPlan, Plan, PrepassInfo, Stages, TextureLimit, TexturePlan,
    ViewObject, ViewPlan, Visibility,
};
pub use run::{plan_loaded, PlanRun};
pub use texture::{texture_requirements, Requirement};
