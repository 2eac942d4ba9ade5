//! Level of detail: from prepass frames to a plan (texture sizes now, subdivision levels later).

mod levels;
mod plan;
mod texture;

pub use levels::{region_footprints, region_levels, LevelLimit, RegionPlan};
pub use plan::{
    build_plan, ObjectPlan, Plan, PrepassInfo, Stages, TextureLimit, TexturePlan, Visibility,
};
pub use texture::{texture_requirements, Requirement};
