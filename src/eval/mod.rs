//! Evaluation: how good a plan is. A deterministic reference renderer on `obvhs` turns a scene
//! plus baked content into an image; image metrics (MSE, PSNR, FLIP) and geometric ones (height
//! error, Hausdorff distance) measure it against a reference; `compare` runs the whole sweep of
//! uniform levels and planned targets that `lodplan compare` and `lodplan demo` report, and
//! `chart` draws it.

pub mod chart;
pub mod compare;
mod metrics;
mod mip;
mod render;
pub mod stability;
mod surface;

pub use metrics::{image_error, mse, ImageError};
pub use mip::MipTexture;
pub use render::{tone_map, Renderer, DEFAULT_ALBEDO};
pub use surface::{hausdorff, terrain_error, HausdorffTarget, TerrainError};

use crate::bake::texture_requests;
use crate::scene::Scene;
use crate::texture::{bake_textures, BakedTexture};
use anyhow::{Context, Result};
use std::path::Path;

/// Bakes every texture of `scene` at `sizes` (scene order) into `dir` and loads the results as
/// mip chains, in the same order.
pub fn bake_texture_set(
    scene: &Scene,
    sizes: &[[u32; 2]],
    dir: &Path,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<(Vec<BakedTexture>, Vec<MipTexture>)> {
    let baked = bake_textures(&texture_requests(scene, sizes), dir, on_texel_row)?;
    let textures = baked
        .iter()
        .zip(&scene.textures)
        .map(|(bake, texture)| {
            MipTexture::load(&dir.join(&bake.path), texture.usage)
                .with_context(|| format!("texture {:?}", texture.name))
        })
        .collect::<Result<_>>()?;
    Ok((baked, textures))
}
