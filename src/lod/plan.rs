//! The plan: what lodplan decided, as written to `plan.json` (the schema; [`super::reduce`]
//! builds it, [`super::size`] sizes its textures).

use super::levels::RegionPlan;
use crate::prepass::{Source, StageTimings};
use crate::scene::{ReflectionSettings, TextureUsage, TransparencySettings};
use crate::scene::{Scene, TerrainMesher};
use crate::terrain::{rtin_grid, Meshing, Partition, Terrain};
use serde::{Deserialize, Serialize};

/// What lodplan decided for a scene: `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The scene file planned.
    pub scene: String,
    /// How the prepass ran: backend, sizes, settings, timings.
    pub prepass: PrepassInfo,
    /// Every texture of the scene, in scene order.
    pub textures: Vec<TexturePlan>,
    /// Every object of the scene, in scene order.
    pub objects: Vec<ObjectPlan>,
    /// Texture memory, planned against reference.
    pub totals: Totals,
    /// Each view's own requirement (`lodplan plan --per-view`); the plan above is their
    /// element-wise maximum.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub views: Option<Vec<ViewPlan>>,
    /// What `--budget-mb` gave up to fit, when a budget was set.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub budget: Option<super::budget::report::BudgetReport>,
    /// The bake cut into shards (`lodplan plan --shards N`), with this plan's hash.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shards: Option<super::shards::ShardTable>,
}

/// What one view alone asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewPlan {
    /// The view's name (the camera's, or "camera N", or the path sample's time).
    pub camera: String,
    /// Planned `[width, height]` per texture, in the order of `Plan::textures`.
    pub textures: Vec<[u32; 2]>,
    /// Per object, in the order of `Plan::objects`: its source and its regions' levels.
    pub objects: Vec<ViewObject>,
}

/// One object as one view alone plans it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewObject {
    /// Where the view's finest footprint of it was observed.
    pub source: Source,
    /// Its regions' levels (on the merged plan's regions), in order.
    pub levels: Vec<u32>,
}

/// How the prepass ran and with which settings, so that a plan says what it rests on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrepassInfo {
    /// `"gpu"` or `"cpu"`.
    pub backend: String,
    /// The adapter that drew, in words.
    pub adapter: String,
    /// Why `--backend auto` fell back to the CPU, when it did.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub fallback_reason: Option<String>,
    /// Prepass raster `[width, height]`.
    pub raster: [u32; 2],
    /// Render `[width, height]` the plan is for.
    pub render: [u32; 2],
    /// Views planned (cameras and camera-path samples).
    pub cameras: usize,
    /// The texture-size formula.
    pub formula: crate::scene::Formula,
    /// The renderer family the textures are sized for (plans before it: mip-filtered).
    #[serde(default)]
    pub target: crate::scene::RenderTarget,
    /// Texels per pixel per axis the most demanding pixel got (the target's contract).
    #[serde(default = "one_texel")]
    pub texels_per_pixel: f64,
    /// The subdivision settings the levels follow.
    pub subdivision: crate::scene::SubdivisionSettings,
    /// How reflections were planned.
    pub reflections: ReflectionSettings,
    /// How glass was planned.
    pub transparency: TransparencySettings,
    /// Fraction of the raster added on each side to see just past the frame.
    pub guard_band: f32,
    /// Rays traced to plan reflections, and the BVH build.
    pub tracing: crate::prepass::TraceStats,
    /// Total prepass time: device, setup, raster, readback and reduction.
    pub millis: f64,
    /// The prepass time per stage.
    pub stages: Stages,
}

/// Plans written before the texel contract gave one texel per pixel.
fn one_texel() -> f64 {
    1.0
}

/// Prepass time per stage, in milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stages {
    /// Opening the backend (a GPU device is most of a small prepass).
    pub device_ms: f64,
    /// Building the draw list.
    pub setup_ms: f64,
    /// Rasterizing every view.
    pub raster_ms: f64,
    /// Reading the targets back.
    pub readback_ms: f64,
    /// Glass sorting and reflections (BVH build and tracing, or the heuristics).
    pub trace_ms: f64,
    /// Reducing footprints into the plan.
    pub reduce_ms: f64,
}

impl Stages {
    /// The stages of `t`, with the reduction's time.
    pub fn new(t: StageTimings, reduce_ms: f64) -> Self {
        Self {
            device_ms: t.device_ms,
            setup_ms: t.setup_ms,
            raster_ms: t.raster_ms,
            readback_ms: t.readback_ms,
            trace_ms: t.trace_ms,
            reduce_ms,
        }
    }

    /// Every stage together.
    pub fn total_ms(&self) -> f64 {
        self.device_ms
            + self.setup_ms
            + self.raster_ms
            + self.readback_ms
            + self.trace_ms
            + self.reduce_ms
    }
}

/// Whether any footprint showed something.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Visibility {
    /// At least one footprint.
    Seen,
    /// None: planned by the unseen policy (textures) or `min_level` (regions).
    Unseen,
}

impl Visibility {
    /// Seen when at least one footprint showed it.
    pub fn of_pixels(pixels: u64) -> Self {
        if pixels > 0 {
            Self::Seen
        } else {
            Self::Unseen
        }
    }
}

/// What bounded a planned size, when something other than the requirement did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureLimit {
    /// The plan's `max_size`: the requirement was larger (or infinite).
    MaxSize,
    /// The image's own size: lodplan never upscales.
    Source,
    /// A procedural texture's reference size (`plan.procedural_reference_size`): a plan finer
    /// than the reference it is judged against spends memory no render can show.
    Reference,
    /// `--budget-mb`: made coarser to fit (see the plan's `budget`).
    Budget,
}

/// One texture's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TexturePlan {
    /// The scene's texture name.
    pub name: String,
    /// What it feeds.
    pub usage: TextureUsage,
    /// `"image"`, `"procedural"` or `"terrain-normal"` (a terrain's normal map, derived from its
    /// height map).
    pub kind: String,
    /// The reference size: an image's native size, or `procedural_reference_size` squared.
    pub reference: [u32; 2],
    /// Planned width in texels.
    pub width: u32,
    /// Planned height in texels.
    pub height: u32,
    /// Whether any pixel showed it.
    pub status: Visibility,
    /// Where the most demanding footprint was observed.
    pub source: Source,
    /// The continuous requirement before bias, rounding and clamping; `null` when infinite.
    pub required: Option<[f64; 2]>,
    /// Mip levels of bias (positive: finer) applied to the requirement.
    pub bias: i32,
    /// What bounded the size, when not the requirement.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub limited_by: Option<TextureLimit>,
    /// Footprints that used the texture.
    pub pixels: u64,
    /// Uncompressed bytes, no mip chain, at `TextureUsage::bytes_per_texel`.
    pub bytes: u64,
    /// The same at the reference size.
    pub reference_bytes: u64,
}

/// One object's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectPlan {
    /// The scene's object name.
    pub name: String,
    /// Whether any footprint showed it.
    pub status: Visibility,
    /// Where its finest footprint was observed: what its level and texture detail rest on.
    pub source: Source,
    /// Footprints of the object: raster pixels plus traced or heuristic reflection samples, and
    /// for a terrain the footprints of its hidden ground and shadow casters (`seen` with such a
    /// `source` means planned from them).
    pub pixels: u64,
    /// The terrain's leaf grid `[along u, along v]`, which its regions tile; absent for meshes.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub leaves: Option<[u32; 2]>,
    /// Per-region subdivision levels and rectangles (terrain); empty for meshes.
    pub regions: Vec<RegionPlan>,
    /// The documented maximum that bounded it, when one did: it comes closer than its detail
    /// can follow (a camera at or inside it, a surface crossing the near plane).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub at_cap: Option<ObjectCap>,
}

/// Which maximum an object reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectCap {
    /// A texture of its material was clamped to `plan.max_size`.
    MaxSize,
    /// A region was clamped to `plan.subdivision.max_level`.
    MaxLevel,
}

/// Texture memory of a plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Planned texture bytes.
    pub texture_bytes: u64,
    /// Texture bytes at the reference sizes.
    pub reference_texture_bytes: u64,
}

impl ObjectPlan {
    /// The regions as a partition of the leaf grid (terrains only).
    pub fn partition(&self) -> Option<Partition> {
        self.leaves.map(|leaves| Partition {
            leaves,
            regions: self.regions.iter().map(|r| r.leaves).collect(),
        })
    }

    /// The regions' levels, in order.
    pub fn levels(&self) -> Vec<u32> {
        self.regions.iter().map(|r| r.level).collect()
    }

    /// Per leaf (row-major), the [`RegionPlan::leaf_level`] of the region holding it: the mesh
    /// density at every place, comparable between plans whatever their partitions.
    pub fn leaf_levels(&self, scheme: crate::subdiv::Scheme) -> Vec<f64> {
        let Some(leaves) = self.leaves else {
            return Vec::new();
        };
        let mut out = vec![0.0; (leaves[0] * leaves[1]) as usize];
        for r in &self.regions {
            let level = r.leaf_level(scheme);
            r.leaves.leaf_indices(leaves).for_each(|i| out[i] = level);
        }
        out
    }

    /// The uniform level (on the leaf grid) at least as fine as every region.
    pub fn finest_uniform_level(&self, scheme: crate::subdiv::Scheme) -> u32 {
        (self.regions.iter())
            .map(|r| (r.leaf_level(scheme) - 1e-9).ceil().max(0.0) as u32)
            .max()
            .unwrap_or(0)
    }
}

impl Plan {
    /// This plan with every texture at `sizes` (scene order) and, with `level`, every terrain
    /// at that level of the plan's scheme on its leaf grid, meshed region by region: what one
    /// bakes without lodplan (reference sizes, uniform subdivision), as a plan that a bake takes.
    pub fn with_content(&self, scene: &Scene, sizes: &[[u32; 2]], level: Option<u32>) -> Self {
        let mut plan = self.clone();
        for (t, &[width, height]) in plan.textures.iter_mut().zip(sizes) {
            (t.width, t.height) = (width, height);
            t.bytes = t.usage.bytes_at([width, height]);
        }
        plan.totals.texture_bytes = plan.textures.iter().map(|t| t.bytes).sum();
        let Some(level) = level else {
            return plan;
        };
        plan.prepass.subdivision.mesher = TerrainMesher::Regions;
        for (planned, object) in plan.objects.iter_mut().zip(&scene.objects) {
            let crate::scene::Geometry::Terrain(terrain) = &object.geometry else {
                continue;
            };
            let grid = terrain.leaf_grid();
            planned.leaves = Some(grid.leaves);
            planned.regions = (grid.regions.iter().enumerate())
                .map(|(index, rect)| RegionPlan::uniform(index as u32, *rect, &grid, level))
                .collect();
        }
        plan
    }

    /// How terrain `object`'s planned mesh is made under the plan's own `mesher` (what the bake
    /// and the comparison build): its regions at their levels, or the RTIN held to their
    /// tolerances. The plan's settings, not the scene's: a plan made with `--pixel-error 2` is
    /// baked at 2 pixels.
    pub fn meshing(&self, object: usize, terrain: &Terrain) -> Meshing {
        let settings = &self.prepass.subdivision;
        let planned = &self.objects[object];
        match settings.mesher {
            TerrainMesher::Regions => Meshing::Levels {
                scheme: settings.scheme,
                levels: planned.levels(),
            },
            TerrainMesher::Rtin => Meshing::Rtin {
                grid: rtin_grid(terrain),
                tolerances: (planned.regions.iter())
                    .map(|r| r.tolerance(settings))
                    .collect(),
            },
            TerrainMesher::Tin => Meshing::Tin {
                tolerances: (planned.regions.iter())
                    .map(|r| {
                        settings
                            .tin_tolerance
                            .unwrap_or_else(|| r.tolerance(settings))
                    })
                    .collect(),
            },
            TerrainMesher::TexelGrid => Meshing::TexelGrid {
                cells_per_texel: settings.texel_grid_cells.unwrap_or(1),
            },
        }
    }

    /// The plan with every terrain meshed as a greedy TIN held to `tolerance` (world units,
    /// vertical): the `tin` peer of a comparison, baked as a user would bake it.
    pub fn with_tin(mut self, tolerance: f64) -> Self {
        self.prepass.subdivision.mesher = TerrainMesher::Tin;
        self.prepass.subdivision.tin_tolerance = Some(tolerance);
        self
    }

    /// This plan with every texture at `sizes` and every terrain its texel grid at
    /// `cells_per_texel` cells per texel side, on its leaf grid: the converged reference of a
    /// comparison, as a plan that a bake takes.
    pub fn with_texel_grid(&self, scene: &Scene, sizes: &[[u32; 2]], cells_per_texel: u32) -> Self {
        let mut plan = self.with_content(scene, sizes, Some(0));
        plan.prepass.subdivision.mesher = TerrainMesher::TexelGrid;
        plan.prepass.subdivision.texel_grid_cells = Some(cells_per_texel);
        plan
    }

    /// Reads a plan file written by `lodplan plan` for `scene` and checks that it fits it (the
    /// same textures and objects, in order; every terrain's regions tiling its leaf grid; sizes
    /// and levels in range), so that a bake from it never fails half way.
    pub fn load(path: &std::path::Path, scene: &crate::scene::Scene) -> anyhow::Result<Self> {
        use anyhow::Context;
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read plan {}", path.display()))?;
        let plan: Plan = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a lodplan plan", path.display()))?;
        plan.check_fits(scene).with_context(|| {
            format!(
                "plan {} does not fit scene {}",
                path.display(),
                scene.path.display()
            )
        })?;
        Ok(plan)
    }

    /// Checks that the plan fits `scene` (what [`Plan::load`] checks): the same textures and
    /// objects, in order; every terrain's regions tiling its leaf grid; sizes and levels in
    /// range.
    pub fn check_fits(&self, scene: &crate::scene::Scene) -> anyhow::Result<()> {
        use anyhow::{bail, Context};
        let names = |a: Vec<&str>, b: Vec<&str>, what: &str| {
            if a != b {
                bail!("its {what} are {a:?}, the scene's {b:?}");
            }
            Ok(())
        };
        names(
            self.textures.iter().map(|t| t.name.as_str()).collect(),
            scene.textures.iter().map(|t| t.name.as_str()).collect(),
            "textures",
        )?;
        names(
            self.objects.iter().map(|o| o.name.as_str()).collect(),
            scene.objects.iter().map(|o| o.name.as_str()).collect(),
            "objects",
        )?;
        let max_size = scene.plan.max_size.max(1);
        for t in &self.textures {
            if t.width == 0 || t.height == 0 || t.width > max_size || t.height > max_size {
                bail!(
                    "texture {:?} is {}x{}, outside 1..={max_size}",
                    t.name,
                    t.width,
                    t.height
                );
            }
        }
        let max_level = scene.plan.subdivision.max_level;
        for (o, object) in self.objects.iter().zip(&scene.objects) {
            let crate::scene::Geometry::Terrain(terrain) = &object.geometry else {
                continue;
            };
            let partition = o
                .partition()
                .with_context(|| format!("terrain {:?} has no leaf grid", o.name))?;
            if partition.leaves != terrain.leaves {
                bail!(
                    "terrain {:?} has {:?} leaves, the scene's {:?}",
                    o.name,
                    partition.leaves,
                    terrain.leaves
                );
            }
            partition
                .validate()
                .map_err(|e| anyhow::anyhow!("terrain {:?}: {e}", o.name))?;
            if let Some(r) = o.regions.iter().find(|r| r.level > max_level) {
                bail!(
                    "terrain {:?} has a region at level {} past max_level {max_level}",
                    o.name,
                    r.level
                );
            }
        }
        Ok(())
    }

    /// Rows of texels that baking this plan synthesizes (the unit of its progress bar); with
    /// `shard` (`[k, n]`, 1-based, of its shard table), that shard's alone.
    pub fn procedural_texel_rows(&self, shard: Option<[u32; 2]>) -> u64 {
        let table = self.shards.as_ref();
        let in_shard = |texture: usize| match (shard, table) {
            (Some([k, _]), Some(table)) => (table.shards.get(k as usize - 1))
                .is_some_and(|s| s.items.contains(&super::BakeItem::Texture { texture })),
            _ => true,
        };
        (self.textures.iter().enumerate())
            .filter(|&(i, t)| t.kind == "procedural" && in_shard(i))
            .map(|(_, t)| t.height as u64)
            .sum()
    }
}
