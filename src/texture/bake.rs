//! Baking every texture of a plan into files: synthesis for procedural textures, resizing for
//! images, both at the planned size.

use super::{encode_png, resize_image, synthesize};
use crate::lod::Plan;
use crate::scene::{Geometry, Scene, TextureSource};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::collections::BTreeSet;
use std::path::Path;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct TextureBake {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Relative to the bake directory.
    pub path: String,
    /// In-memory size as the plan counts it (uncompressed, no mip chain).
    pub bytes: u64,
    pub reference_bytes: u64,
    /// Size of the PNG file.
    pub file_bytes: u64,
    pub millis: f64,
}

/// A file name for a texture name: letters, digits, `-`, `_` and `.` kept, the rest `_`.
fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes `textures/<name>.png` under `dir` for every texture of `plan`. `on_texel_row` is
/// called per finished row of synthesis (progress).
pub fn bake_textures(
    scene: &Scene,
    plan: &Plan,
    dir: &Path,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Vec<TextureBake>> {
    let folder = dir.join("textures");
    std::fs::create_dir_all(&folder)
        .with_context(|| format!("cannot create {}", folder.display()))?;
    let mut stems = BTreeSet::new();
    scene
        .textures
        .iter()
        .zip(&plan.textures)
        .map(|(texture, planned)| {
            let stem = file_stem(&texture.name);
            if !stems.insert(stem.clone()) {
                bail!(
                    "textures {:?} and another map to the same file name {stem}.png",
                    texture.name
                );
            }
            let start = Instant::now();
            let (width, height, texels) = match &texture.source {
                TextureSource::Procedural { function, .. } => {
                    let texels = synthesize(function, planned.width, planned.height, on_texel_row)
                        .with_context(|| format!("texture {:?}", texture.name))?;
                    (planned.width, planned.height, texels)
                }
                TextureSource::Image { path, .. } => {
                    resize_image(path, texture.usage, planned.width, planned.height)
                        .with_context(|| format!("texture {:?}", texture.name))?
                }
                TextureSource::TerrainNormal { object, .. } => {
                    let Geometry::Terrain(terrain) = &scene.objects[*object].geometry else {
                        unreachable!("terrain normal maps belong to terrains (scene::load)");
                    };
                    let normals = terrain.normal_map(planned.width, planned.height);
                    let texels = normals.iter().map(|n| *n * 0.5 + 0.5).collect();
                    (planned.width, planned.height, texels)
                }
            };
            let png = encode_png(texture.usage, width, height, &texels)?;
            let relative = format!("textures/{stem}.png");
            let path = dir.join(&relative);
            std::fs::write(&path, &png)
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(TextureBake {
                name: texture.name.clone(),
                width,
                height,
                path: relative,
                bytes: planned.bytes,
                reference_bytes: planned.reference_bytes,
                file_bytes: png.len() as u64,
                millis: start.elapsed().as_secs_f64() * 1e3,
            })
        })
        .collect()
}
