//! Level of detail: from prepass frames to a plan (texture sizes now, subdivision levels later).

mod plan;
mod texture;

pub use plan::{
    build_plan, ObjectPlan, Plan, PrepassInfo, RegionPlan, Stages, TextureLimit, TexturePlan,
    Visibility,
};
pub use texture::{texture_requirements, Requirement};
