//! The plan: what lodplan decided, as written to `plan.json`.

use super::levels::{leaf_needs, object_footprints, region_levels, RegionFootprint, RegionPlan};
use super::partition::choose_partition;
use super::texture::{texture_requirements, Requirement};
use crate::prepass::{Footprints, PrepassOutput, Source, StageTimings};
use crate::scene::{
    Geometry, PlanSettings, ReflectionSettings, Scene, TextureSource, TextureUsage,
    TransparencySettings, UnseenPolicy,
};
use crate::terrain::{Partition, Regions};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub scene: String,
    pub prepass: PrepassInfo,
    pub textures: Vec<TexturePlan>,
    pub objects: Vec<ObjectPlan>,
    pub totals: Totals,
    /// Each view's own requirement (`lodplan plan --per-view`); the plan above is their
    /// element-wise maximum.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub views: Option<Vec<ViewPlan>>,
}

/// What one view alone asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewPlan {
    pub camera: String,
    /// Planned `[width, height]` per texture, in the order of `Plan::textures`.
    pub textures: Vec<[u32; 2]>,
    /// Per object, in the order of `Plan::objects`: its source and its regions' levels.
    pub objects: Vec<ViewObject>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewObject {
    pub source: Source,
    pub levels: Vec<u32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrepassInfo {
    /// `"gpu"` or `"cpu"`.
    pub backend: String,
    pub adapter: String,
    /// Why `--backend auto` fell back to the CPU, when it did.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub fallback_reason: Option<String>,
    pub raster: [u32; 2],
    pub render: [u32; 2],
    pub cameras: usize,
    pub formula: crate::scene::Formula,
    pub subdivision: crate::scene::SubdivisionSettings,
    pub reflections: ReflectionSettings,
    pub transparency: TransparencySettings,
    pub guard_band: f32,
    /// Rays traced to plan reflections, and the BVH build.
    pub tracing: crate::prepass::TraceStats,
    /// Total prepass time: device, setup, raster, readback and reduction.
    pub millis: f64,
    pub stages: Stages,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stages {
    pub device_ms: f64,
    pub setup_ms: f64,
    pub raster_ms: f64,
    pub readback_ms: f64,
    /// Glass sorting and reflections (BVH build and tracing, or the heuristics).
    pub trace_ms: f64,
    pub reduce_ms: f64,
}

impl Stages {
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

    pub fn total_ms(&self) -> f64 {
        self.device_ms
            + self.setup_ms
            + self.raster_ms
            + self.readback_ms
            + self.trace_ms
            + self.reduce_ms
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Visibility {
    Seen,
    Unseen,
}

/// What bounded a planned size, when something other than the requirement did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureLimit {
    /// The plan's `max_size`: the requirement was larger (or infinite).
    MaxSize,
    /// The image's own size: lodplan never upscales.
    Source,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TexturePlan {
    pub name: String,
    pub usage: TextureUsage,
    /// `"image"`, `"procedural"` or `"terrain-normal"` (a terrain's normal map, derived from its
    /// height map).
    pub kind: String,
    /// The reference size: an image's native size, or `procedural_reference_size` squared.
    pub reference: [u32; 2],
    pub width: u32,
    pub height: u32,
    pub status: Visibility,
    /// Where the most demanding footprint was observed.
    pub source: Source,
    /// The continuous requirement before bias, rounding and clamping; `null` when infinite.
    pub required: Option<[f64; 2]>,
    pub bias: i32,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub limited_by: Option<TextureLimit>,
    pub pixels: u64,
    /// Uncompressed bytes, no mip chain, at `TextureUsage::bytes_per_texel`.
    pub bytes: u64,
    pub reference_bytes: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectPlan {
    pub name: String,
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

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    pub texture_bytes: u64,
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
    /// Rows of texels that baking this plan synthesizes (the unit of its progress bar).
    pub fn procedural_texel_rows(&self) -> u64 {
        self.textures
            .iter()
            .filter(|t| t.kind == "procedural")
            .map(|t| t.height as u64)
            .sum()
    }
}

/// What one view (or several, merged) asks of every texture and every object's regions.
#[derive(Debug, Clone)]
struct Requirements {
    textures: Vec<Option<Requirement>>,
    objects: Vec<Vec<RegionFootprint>>,
}

impl Requirements {
    fn of_view(scene: &Scene, view: &[Footprints]) -> Self {
        Self {
            textures: texture_requirements(scene, view, scene.plan.formula),
            objects: object_footprints(scene, view),
        }
    }

    /// The element-wise maximum: every texture's larger size, every region's finer footprint.
    fn max(self, other: &Self) -> Self {
        Self {
            textures: (self.textures.iter().zip(&other.textures))
                .map(|(&a, &b)| Requirement::max(a, b))
                .collect(),
            objects: (self.objects.iter().zip(&other.objects))
                .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x.merge(*y)).collect())
                .collect(),
        }
    }

    fn textures(&self, scene: &Scene) -> Vec<TexturePlan> {
        scene
            .textures
            .iter()
            .zip(&self.textures)
            .map(|(texture, &req)| plan_texture(texture, req, &scene.plan))
            .collect()
    }

    /// The objects' plans; `textures` (from [`Self::textures`]) tells which reached `max_size`.
    /// A terrain's regions are `partitions[o]` when given (a view's levels on the merged
    /// plan's regions), else its own: the quadtree its leaves ask for, or the given ones.
    fn objects(
        &self,
        scene: &Scene,
        textures: &[TexturePlan],
        partitions: Option<&[Option<Partition>]>,
    ) -> Vec<ObjectPlan> {
        let settings = &scene.plan.subdivision;
        scene
            .objects
            .iter()
            .zip(&self.objects)
            .enumerate()
            .map(|(index, (o, leaves))| {
                let whole = leaves
                    .iter()
                    .fold(RegionFootprint::UNSEEN, |a, b| a.merge(*b));
                let (leaf_grid, regions) = match &o.geometry {
                    Geometry::Terrain(t) => {
                        let needs = leaf_needs(t, leaves);
                        let partition =
                            match (partitions.and_then(|p| p[index].clone()), &t.regions) {
                                (Some(merged), _) => merged,
                                (None, Regions::Given(given)) => {
                                    assert_eq!(
                                        given.leaves, t.leaves,
                                        "terrain {:?}: given regions must tile its leaf grid",
                                        o.name
                                    );
                                    given.clone()
                                }
                                (None, Regions::Quadtree) => choose_partition(t, &needs, settings),
                            };
                        let regions = region_levels(t, &partition, &needs, settings);
                        (Some(partition.leaves), regions)
                    }
                    Geometry::Mesh(_) => (None, Vec::new()),
                };
                let slots = &scene.materials[o.material].slots;
                let at_cap = if slots
                    .values()
                    .any(|&t| textures[t].limited_by == Some(TextureLimit::MaxSize))
                {
                    Some(ObjectCap::MaxSize)
                } else if regions
                    .iter()
                    .any(|r| r.limited_by == Some(super::LevelLimit::MaxLevel))
                {
                    Some(ObjectCap::MaxLevel)
                } else {
                    None
                };
                ObjectPlan {
                    name: o.name.clone(),
                    status: visibility(whole.pixels),
                    source: whole.source,
                    pixels: whole.pixels,
                    leaves: leaf_grid,
                    regions,
                    at_cap,
                }
            })
            .collect()
    }
}

/// Turns the prepass's footprints into a plan: per view its requirements, then their maximum.
/// `per_view` keeps each view's own plan too. `info.stages.reduce_ms` is filled in here.
pub fn build_plan(
    scene: &Scene,
    output: &PrepassOutput,
    mut info: PrepassInfo,
    per_view: bool,
) -> Plan {
    let start = std::time::Instant::now();
    let views: Vec<Requirements> = output
        .views
        .iter()
        .map(|view| Requirements::of_view(scene, view))
        .collect();
    let all = views
        .iter()
        .skip(1)
        .fold(views[0].clone(), |acc, v| acc.max(v));
    let textures = all.textures(scene);
    let objects = all.objects(scene, &textures, None);
    let partitions: Vec<Option<Partition>> = objects.iter().map(ObjectPlan::partition).collect();
    let views = per_view.then(|| {
        views
            .iter()
            .zip(&scene.camera_names)
            .map(|(v, camera)| {
                let textures = v.textures(scene);
                (v, camera, textures)
            })
            .map(|(v, camera, textures)| ViewPlan {
                camera: camera.clone(),
                textures: textures.iter().map(|t| [t.width, t.height]).collect(),
                objects: (v.objects(scene, &textures, Some(&partitions)).into_iter())
                    .map(|o| ViewObject {
                        source: o.source,
                        levels: o.regions.iter().map(|r| r.level).collect(),
                    })
                    .collect(),
            })
            .collect()
    });
    info.stages.reduce_ms = crate::prepass::gpu::elapsed_ms(start);
    info.millis = info.stages.total_ms();
    let totals = Totals {
        texture_bytes: textures.iter().map(|t| t.bytes).sum(),
        reference_texture_bytes: textures.iter().map(|t| t.reference_bytes).sum(),
    };
    Plan {
        scene: scene.path.display().to_string(),
        prepass: info,
        textures,
        objects,
        totals,
        views,
    }
}

fn visibility(pixels: u64) -> Visibility {
    if pixels > 0 {
        Visibility::Seen
    } else {
        Visibility::Unseen
    }
}

fn plan_texture(
    texture: &crate::scene::Texture,
    requirement: Option<Requirement>,
    settings: &PlanSettings,
) -> TexturePlan {
    let (kind, reference, source) = match &texture.source {
        TextureSource::Image { width, height, .. } => {
            ("image", [*width, *height], Some([*width, *height]))
        }
        TextureSource::Procedural { .. } => {
            let r = settings.procedural_reference_size;
            ("procedural", [r, r], None)
        }
        TextureSource::TerrainNormal { width, height, .. } => {
            ("terrain-normal", [*width, *height], Some([*width, *height]))
        }
    };
    let bias = settings.bias(texture.usage);
    let mut limited_by = None;
    let size = match requirement {
        None => match settings.unseen {
            UnseenPolicy::Min => [settings.min_size; 2],
            UnseenPolicy::Reference => reference,
        },
        Some(req) => {
            let factor = 2f64.powi(bias);
            [req.width, req.height].map(|r| {
                let (size, hit_max) = round_and_clamp(r * factor, settings);
                if hit_max {
                    limited_by = Some(TextureLimit::MaxSize);
                }
                size
            })
        }
    };
    let size = match source {
        Some(src) if size[0] > src[0] || size[1] > src[1] => {
            limited_by = Some(TextureLimit::Source);
            [size[0].min(src[0]), size[1].min(src[1])]
        }
        _ => size,
    };
    let bytes_per_texel = texture.usage.bytes_per_texel();
    let texels = |s: [u32; 2]| s[0] as u64 * s[1] as u64;
    TexturePlan {
        name: texture.name.clone(),
        usage: texture.usage,
        kind: kind.to_string(),
        reference,
        width: size[0],
        height: size[1],
        status: visibility(requirement.map_or(0, |r| r.pixels)),
        source: requirement.map_or(Source::Unseen, |r| r.source),
        required: requirement
            .map(|r| [r.width, r.height])
            .filter(|r| r.iter().all(|v| v.is_finite())),
        bias,
        limited_by,
        pixels: requirement.map_or(0, |r| r.pixels),
        bytes: texels(size) * bytes_per_texel,
        reference_bytes: texels(reference) * bytes_per_texel,
    }
}

/// Relative slack below which a requirement counts as the integer under it: f32 derivatives
/// carry about 1e-7 of noise, which must not turn an exact 256 into 257.
const ROUNDING_SLACK: f64 = 1e-5;

/// Rounds a continuous size up (optionally to a power of two) and clamps it to
/// `[min_size, max_size]`; says whether `max_size` bound it. NaN counts as infinite.
fn round_and_clamp(size: f64, settings: &PlanSettings) -> (u32, bool) {
    let max = settings.max_size as f64;
    if size.is_nan() || size * (1.0 - ROUNDING_SLACK) > max {
        return (settings.max_size, true);
    }
    let mut rounded = (size * (1.0 - ROUNDING_SLACK)).ceil().max(1.0) as u32;
    if settings.power_of_two {
        rounded = rounded.next_power_of_two();
    }
    let hit_max = rounded > settings.max_size;
    (rounded.clamp(settings.min_size, settings.max_size), hit_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_ignores_float_noise_but_rounds_real_excess_up() {
        let s = PlanSettings::default();
        assert_eq!(round_and_clamp(256.0, &s), (256, false));
        assert_eq!(round_and_clamp(256.0 * (1.0 + 1e-7), &s), (256, false));
        assert_eq!(round_and_clamp(256.01, &s), (257, false));
        assert_eq!(round_and_clamp(0.2, &s), (1, false));
        assert_eq!(round_and_clamp(f64::INFINITY, &s), (16384, true));
        assert_eq!(round_and_clamp(f64::NAN, &s), (16384, true));
        let pow2 = PlanSettings {
            power_of_two: true,
            max_size: 1000,
            ..PlanSettings::default()
        };
        assert_eq!(round_and_clamp(300.0, &pow2), (512, false));
        assert_eq!(round_and_clamp(600.0, &pow2), (1000, true));
    }
}
