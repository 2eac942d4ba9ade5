//! What fitting a budget did to a plan: the plan file's `budget` record (apart from the fitting
//! itself, so that the plan's contract does not depend on how it is fitted).

use serde::{Deserialize, Serialize};

/// What fitting a budget did to a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetReport {
    /// The budget asked for.
    pub budget_bytes: u64,
    /// The unconstrained plan's textures and terrain geometry.
    pub need_bytes: u64,
    /// This plan's (at most the budget).
    pub planned_bytes: u64,
    /// The smallest plan there is: every texture at `min_size`, every region at `min_level`.
    pub minimum_bytes: u64,
    /// Whether texture bytes count a mip chain: no, the texels at the planned size as the
    /// renderer holds them uncompressed (`TexturePlan::bytes`); terrain geometry as baked
    /// (f32 position, normal and UV per vertex, u32 indices; estimated before stitching).
    pub mip_chains: bool,
    /// Levels short per rendered pixel (all views), a texture's weighted by its content in
    /// the bands lost (`detail`), summed over what the pixel shows:
    /// 0 for the unconstrained plan.
    pub predicted_error: f64,
    /// What was given up, sorted by item name.
    pub given_up: Vec<GivenUp>,
}

/// One texture or region made coarser.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GivenUp {
    /// A texture's name, or a region's `<object>#<index>`.
    pub item: String,
    /// Axis halvings off a texture (two per power of two), levels off a region.
    pub steps: u32,
    /// Bytes it saved.
    pub bytes_saved: u64,
    /// Its share of the predicted error (before the per-pixel normalization).
    pub predicted_error: f64,
}
