//! Evaluation: how good a plan is. A deterministic reference renderer on `obvhs` turns a scene
//! plus baked content into an image; image metrics (MSE, PSNR, FLIP) and geometric ones (height
//! error, Hausdorff distance) measure it against a reference; `compare` runs the whole sweep of
//! uniform levels and planned targets that `lodplan compare` and `lodplan demo` report, and
//! `chart` draws it.

mod cell_guess;
pub mod chart;
pub mod compare;
pub mod cycles;
mod differentials;
mod metrics;
mod mip;
mod referee;
mod render;
pub mod stability;
mod surface;

pub use metrics::{converged_mse, image_error, mse, psnr, ImageError, SeedNoise};
pub use mip::MipTexture;
pub use referee::{Referee, SUPERSAMPLED_RAYS};
pub use render::{tone_map, Renderer, Sampling, DEFAULT_ALBEDO};
pub use surface::{hausdorff, terrain_error, HausdorffTarget, TerrainError};

use crate::bake::texture_requests;
use crate::scene::Scene;
use crate::texture::{bake_textures, BakedTexture};
use anyhow::{Context, Result};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Every texture a sweep has baked, by (scene texture, size), with its file and mip chain: a
/// point that asks for a texture at a size already made gets a copy of the file and the shared
/// chain instead of a second synthesis (seconds for a large procedural texture).
#[derive(Default)]
pub struct TextureCache {
    made: HashMap<(usize, [u32; 2]), (BakedTexture, PathBuf, MipTexture)>,
    /// Textures taken from the cache.
    pub hits: usize,
    /// Textures made.
    pub made_count: usize,
}

/// Bakes every texture of `scene` at `sizes` (scene order) into `dir` and loads the results as
/// mip chains, in the same order; what `cache` already holds is copied, what it lacks is made
/// and added.
pub fn bake_texture_set(
    scene: &Scene,
    sizes: &[[u32; 2]],
    dir: &Path,
    cache: &mut TextureCache,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<(Vec<BakedTexture>, Vec<MipTexture>)> {
    let requests = texture_requests(scene, sizes);
    // By the size baked, not the size planned: a terrain's object-space map planned at two
    // sizes past its height map's is one file.
    let key = |i: usize| (i, [requests[i].width, requests[i].height]);
    let missing: Vec<usize> = (0..requests.len())
        .filter(|&i| !cache.made.contains_key(&key(i)))
        .collect();
    let to_make: Vec<_> = missing.iter().map(|&i| requests[i]).collect();
    let made = bake_textures(&to_make, dir, None, None, on_texel_row)?;
    let loaded: Vec<Result<_>> = (missing.par_iter().zip(made))
        .map(|(&i, bake)| {
            let path = dir.join(&bake.path);
            let texture = MipTexture::load(&path, scene.textures[i].usage)
                .with_context(|| format!("texture {:?}", scene.textures[i].name))?;
            Ok((i, bake, path, texture))
        })
        .collect();
    for loaded in loaded {
        let (i, bake, path, texture) = loaded?;
        cache.made.insert(key(i), (bake, path, texture));
        cache.made_count += 1;
    }
    let mut baked = Vec::with_capacity(sizes.len());
    let mut textures = Vec::with_capacity(sizes.len());
    for i in 0..sizes.len() {
        let (bake, made_at, texture) = &cache.made[&key(i)];
        let here = dir.join(&bake.path);
        if *made_at != here {
            if let Some(folder) = here.parent() {
                std::fs::create_dir_all(folder)
                    .with_context(|| format!("cannot create {}", folder.display()))?;
            }
            std::fs::copy(made_at, &here).with_context(|| {
                format!("cannot copy {} to {}", made_at.display(), here.display())
            })?;
            cache.hits += 1;
        }
        baked.push(bake.clone());
        textures.push(texture.clone());
    }
    Ok((baked, textures))
}
