//! Baking a list of items (a whole bake, or one shard's) into a directory: each terrain tile in
//! turn, then the textures; the [`Fragment`] says what was written, for the manifest.

use super::tile::{bake_tile, BakedTile};
use super::{texture_requests, BakeSettings, TextureBake};
use crate::lod::{BakeItem, Plan};
use crate::scene::Scene;
use crate::texture::{bake_textures, NormalSpace, TexelSource, TextureRequest, TextureUsage};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a list of items baked: the whole bake's, or one shard's (`fragment.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fragment {
    /// The scene file, as the command was given it (the manifest's `scene`).
    pub scene: String,
    /// The same, absolute: where a merge reads it.
    pub scene_file: std::path::PathBuf,
    /// The hash of the plan it baked (`lod::plan_hash`).
    pub plan_hash: String,
    /// The hash of the scene it baked, loaded from `scene_file` (`Scene::content_hash`; empty
    /// for a bake that is not a shard).
    #[serde(default)]
    pub scene_hash: String,
    /// Shard `[k, n]` (1-based), when it is one.
    pub shard: Option<[u32; 2]>,
    /// What it baked, in bake order.
    pub items: Vec<BakeItem>,
    /// Its textures.
    pub textures: Vec<BakedTextureItem>,
    /// Its terrain tiles.
    pub tiles: Vec<BakedTile>,
    /// Every file it wrote, relative to the bake directory, with its size: what a merge checks.
    pub files: Vec<(String, u64)>,
    /// Wall time (0 with `--reproducible`).
    pub bake_ms: f64,
    /// The process's peak resident memory (0 with `--reproducible`).
    pub peak_rss_bytes: u64,
}

/// A baked texture, as a fragment lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BakedTextureItem {
    /// The texture's index in the scene.
    pub texture: usize,
    /// Its manifest entry.
    pub bake: TextureBake,
    /// A terrain normal map's tangent-space file.
    pub tangent_path: Option<String>,
}

/// Bakes `items` of `plan` into `dir`.
pub(super) fn bake_part(
    scene: &Scene,
    plan: &Plan,
    items: &[BakeItem],
    dir: &Path,
    settings: &BakeSettings,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Fragment> {
    let start = std::time::Instant::now();
    distinct_terrain_files(scene)?;
    let mut tiles = Vec::new();
    let mut texture_items = Vec::new();
    for &item in items {
        match item {
            BakeItem::Tile {
                object,
                cell,
                uniform,
            } => tiles.push(bake_tile(
                scene,
                plan,
                settings,
                (object, cell, uniform),
                dir,
            )?),
            BakeItem::Texture { texture } => texture_items.push(texture),
        }
    }
    let textures = bake_texture_items(scene, plan, &texture_items, dir, settings, on_texel_row)?;
    let mut files = Vec::new();
    for t in &textures {
        files.push(t.bake.path.clone());
        files.extend(t.tangent_path.clone());
    }
    for t in &tiles {
        files.extend([t.tile.obj.clone(), t.tile.ply.clone()]);
        files.extend(t.tile.bin.clone());
        files.extend(t.tile.normal_map.as_ref().map(|m| m.path.clone()));
    }
    let files = (files.into_iter())
        .map(|name| {
            let path = dir.join(&name);
            let bytes = (std::fs::metadata(&path))
                .with_context(|| format!("cannot read back {}", path.display()))?
                .len();
            Ok((name, bytes))
        })
        .collect::<Result<Vec<_>>>()?;
    let (bake_ms, peak_rss_bytes) = if settings.reproducible {
        (0.0, 0)
    } else {
        (start.elapsed().as_secs_f64() * 1e3, super::peak_rss_bytes())
    };
    Ok(Fragment {
        scene: scene.path.display().to_string(),
        scene_file: scene.path.clone(),
        plan_hash: crate::lod::plan_hash(plan),
        scene_hash: String::new(),
        shard: None,
        items: items.to_vec(),
        textures,
        tiles,
        files,
        bake_ms,
        peak_rss_bytes,
    })
}

/// Bakes textures `indices` of the scene at their planned sizes, each terrain normal map also
/// in its terrain's tangent frame (glTF's `normalTexture`).
fn bake_texture_items(
    scene: &Scene,
    plan: &Plan,
    indices: &[usize],
    dir: &Path,
    settings: &BakeSettings,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Vec<BakedTextureItem>> {
    let sizes: Vec<[u32; 2]> = plan.textures.iter().map(|t| [t.width, t.height]).collect();
    let all = texture_requests(scene, &sizes);
    let mut requests: Vec<TextureRequest> = indices.iter().map(|&t| all[t]).collect();
    // A map in the flat frame is the texture's twin; one in a mesh's frame is its tile's.
    let normal_maps: Vec<usize> = (indices.iter().copied())
        .filter(|&t| {
            (scene.objects.iter())
                .any(|o| o.normal_map == Some(t) && o.mesh_frame_normal_map().is_none())
        })
        .collect();
    let tangent_names: Vec<String> = (normal_maps.iter())
        .map(|&t| format!("{}.tangent", scene.textures[t].name))
        .collect();
    for (&t, name) in normal_maps.iter().zip(&tangent_names) {
        let TexelSource::TerrainNormal(terrain, _) = all[t].source else {
            unreachable!("a terrain's normal map is a terrain normal texture (scene::load)");
        };
        requests.push(TextureRequest {
            name,
            usage: TextureUsage::Normal,
            source: TexelSource::TerrainNormal(terrain, NormalSpace::Tangent),
            ..all[t]
        });
    }
    let mut baked = bake_textures(
        &requests,
        dir,
        settings.texture_format,
        settings.max_memory_bytes(),
        on_texel_row,
    )?;
    let tangent_maps = baked.split_off(indices.len());
    let mut tangent_paths = normal_maps
        .iter()
        .zip(tangent_maps.into_iter().map(|b| b.path));
    Ok((indices.iter().zip(baked))
        .map(|(&texture, baked)| {
            let planned = &plan.textures[texture];
            let reference = scene.textures[texture].baked_size(planned.reference);
            let mut bake = TextureBake::new(baked, planned.usage.bytes_at(reference));
            if settings.reproducible {
                bake.millis = 0.0;
            }
            let tangent_path = (normal_maps.contains(&texture))
                .then(|| tangent_paths.next().expect("one per normal map").1);
            BakedTextureItem {
                texture,
                bake,
                tangent_path,
            }
        })
        .collect())
}

/// Refuses two terrains whose names make the same file stem (`a/b` and `a_b`): one's tiles
/// would overwrite the other's.
fn distinct_terrain_files(scene: &Scene) -> Result<()> {
    let mut stems = std::collections::BTreeMap::new();
    let terrains =
        (scene.objects.iter()).filter(|o| matches!(o.geometry, crate::scene::Geometry::Terrain(_)));
    for object in terrains {
        let stem = crate::file_name::stem(&object.name, false);
        if let Some(other) = stems.insert(stem.clone(), &object.name) {
            anyhow::bail!(
                "terrains {other:?} and {:?} map to the same file name {stem}: rename one",
                object.name
            );
        }
    }
    Ok(())
}
