//! Baking a plan: every terrain's planned mesh and its uniform reference as OBJ and PLY, every
//! texture at its planned size, and the [`Manifest`] that lists them. The command (`lodplan
//! bake`) adds the staging directory, the plan file and the summary it prints.

mod assemble;
mod gltf_out;
mod manifest;
mod part;
mod shard;
mod tile;
mod usd_out;

pub use gltf_out::GLTF_FILE;
pub use usd_out::USD_FILE;

pub use manifest::{
    Manifest, NormalMapBake, ObjectBake, RegionBake, TextureBake, TileBake, TileNormalMap, Totals,
    UniformBake,
};
pub use part::{BakedTextureItem, Fragment};
pub use shard::{bake_shard, merge_shards, shard_dir_name, FRAGMENT_FILE};
pub use tile::BakedTile;

use crate::lod::{BakeLayout, Plan};
use crate::scene::Scene;
use crate::texture::TextureRequest;
use anyhow::Result;
use std::path::Path;

/// What a bake may do beyond following the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeSettings {
    /// How terrains are tiled, and the uniform reference written beside the plan.
    pub layout: BakeLayout,
    /// Refuse a terrain tile whose estimated geometry, or an image texture whose decode and
    /// resize, would exceed this many GB (10^9 bytes); the image decoder is held to it too.
    pub max_memory_gb: f64,
    /// Write 0 for every time, so that the same plan gives the same manifest.
    pub reproducible: bool,
    /// The texture file format; `None`: resized images keep their format's family, the rest
    /// is PNG.
    pub texture_format: Option<crate::texture::TextureFormat>,
}

impl BakeSettings {
    /// `max_memory_gb` in bytes; `None` when unlimited.
    pub fn max_memory_bytes(&self) -> Option<u64> {
        (self.max_memory_gb.is_finite()).then(|| (self.max_memory_gb.max(0.0) * 1e9) as u64)
    }
}

/// The requests that bake every texture of `scene` planned at `sizes` (scene order, one per
/// texture), each at its [`Texture::baked_size`](crate::scene::Texture::baked_size).
pub fn texture_requests<'a>(scene: &'a Scene, sizes: &[[u32; 2]]) -> Vec<TextureRequest<'a>> {
    assert_eq!(sizes.len(), scene.textures.len(), "one size per texture");
    scene
        .textures
        .iter()
        .zip(sizes)
        .enumerate()
        .map(|(t, (texture, &size))| {
            let [width, height] = texture.baked_size(size);
            TextureRequest {
                name: &texture.name,
                usage: texture.usage,
                source: scene.texel_source(t),
                width,
                height,
            }
        })
        .collect()
}

/// Writes every terrain mesh (planned and uniform, tile by tile) and every texture of `plan`
/// into `dir`, then the glTF scene, and returns the manifest (not written: the caller decides
/// where). `on_texel_row` is called per synthesized texel row ([`Plan::procedural_texel_rows`]
/// in all).
///
/// ```
/// use lodplan::bake::{bake, BakeSettings};
/// use lodplan::lod::{BakeLayout, Planner, UniformReference};
/// use lodplan::prepass::BackendChoice;
///
/// let demo = concat!(env!("CARGO_MANIFEST_DIR"), "/terrain_fixtures/demo/scene.json");
/// let mut scene = lodplan::scene::load_scene(std::path::Path::new(demo))?;
/// scene.render = lodplan::scene::Resolution { width: 160, height: 90 };
/// scene.plan.procedural_reference_size = 64;
/// let plan = Planner::open(BackendChoice::Cpu)?.reproducible(true).plan(&scene)?;
/// let dir = tempfile::tempdir()?;
/// let settings = BakeSettings {
///     layout: BakeLayout { tile_leaves: None, uniform: UniformReference::Skip },
///     max_memory_gb: 1.0,
///     reproducible: true,
///     texture_format: None,
/// };
/// let manifest = bake(&scene, &plan, dir.path(), &settings, &|| {})?;
/// let terrain = manifest.objects.iter().find(|o| o.name == "terrain").unwrap();
/// assert!(terrain.triangles > 0 && terrain.uniform.is_none());
/// assert!(dir.path().join("scene.gltf").is_file());
/// # anyhow::Ok(())
/// ```
pub fn bake(
    scene: &Scene,
    plan: &Plan,
    dir: &Path,
    settings: &BakeSettings,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Manifest> {
    let items: Vec<_> = (crate::lod::bake_items(scene, plan, &settings.layout).into_iter())
        .map(|(item, _)| item)
        .collect();
    let fragment = part::bake_part(scene, plan, &items, dir, settings, on_texel_row)?;
    assemble::assemble(scene, plan, &settings.layout, &[fragment], dir)
}

/// The process's peak resident set so far (`VmHWM` in `/proc/self/status`), 0 where there is
/// no such file.
pub fn peak_rss_bytes() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    vm_hwm_bytes(&status).unwrap_or(0)
}

/// The peak resident set (`VmHWM`) of a `/proc/PID/status` text, bytes.
pub fn vm_hwm_bytes(status: &str) -> Option<u64> {
    (status.lines())
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map(|kb| kb * 1024)
}
