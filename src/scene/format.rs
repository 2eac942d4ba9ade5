//! The scene file as written by users: plain serde types, validated and resolved in `load.rs`.
//!
//! Unknown fields are rejected so that a misspelt option is an error, not a silent default.

use crate::texture::TextureUsage;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A scene file (`scene.json`) as written.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Resolution of the final photo-realistic render.
    pub render: Resolution,
    /// Resolution of the prepass; default: `render` scaled so its long side is 512.
    #[serde(default)]
    pub raster: Option<Resolution>,
    /// The views to plan for; at least one view (here or in `camera_path`) is needed.
    #[serde(default)]
    pub cameras: Vec<CameraFile>,
    /// An animated camera, sampled into views after `cameras`.
    #[serde(default)]
    pub camera_path: Option<CameraPathFile>,
    /// Image and procedural textures, referred to by name from materials.
    #[serde(default)]
    pub textures: Vec<TextureFile>,
    /// Materials, referred to by name from objects (a scene that only places glTF assets,
    /// which bring their own, needs none).
    #[serde(default)]
    pub materials: Vec<MaterialFile>,
    /// Meshes and terrains.
    pub objects: Vec<ObjectFile>,
    /// The sun and the sky; left out, lodplan's default rig.
    #[serde(default)]
    pub lights: LightsFile,
    /// Planning settings; every field has a default.
    #[serde(default)]
    pub plan: PlanSettings,
}

/// The lights as written; every field defaults to lodplan's rig (`scene::DEFAULT_LIGHTING`).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LightsFile {
    /// Towards the sun (any length), world space, y up.
    #[serde(default)]
    pub sun_direction: Option<[f32; 3]>,
    /// Sun irradiance, linear RGB; `[0, 0, 0]` for no sun.
    #[serde(default)]
    pub sun: Option<[f32; 3]>,
    /// Uniform sky irradiance, linear RGB.
    #[serde(default)]
    pub ambient: Option<[f32; 3]>,
    /// Sky radiance at the horizon and at the zenith, linear RGB (what rays that miss see).
    #[serde(default)]
    pub sky_horizon: Option<[f32; 3]>,
    /// See `sky_horizon`.
    #[serde(default)]
    pub sky_zenith: Option<[f32; 3]>,
}

/// An image size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Resolution {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// A camera as written: in `cameras` (with an optional `name`, no `time`) or as a keyframe of a
/// [`CameraPathFile`] (with a `time`, no `name`). One type for both keeps the fields and their
/// defaults in one place; `load` refuses a field in the wrong place.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// The camera's name in reports; cameras only.
    #[serde(default)]
    pub name: Option<String>,
    /// Seconds along a camera path; keyframes only.
    #[serde(default)]
    pub time: Option<f32>,
    /// Camera position, world space.
    pub eye: [f32; 3],
    /// The point looked at.
    pub target: [f32; 3],
    /// Up direction (default +y).
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Near clip distance (default 0.01).
    #[serde(default = "default_near")]
    pub near: f32,
    /// Far clip distance (default 10000).
    #[serde(default = "default_far")]
    pub far: f32,
}

/// Keyframes at increasing times, sampled at `samples` evenly spaced times from the first
/// keyframe's to the last's (both included); eye, target, up, field of view and clip planes
/// interpolate linearly between the keyframes around each time.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPathFile {
    /// At least two keyframes, with increasing `time`.
    pub keyframes: Vec<CameraFile>,
    /// Views sampled along the path, at least 2.
    pub samples: u32,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_near() -> f32 {
    0.01
}
fn default_far() -> f32 {
    10_000.0
}

/// A texture is either an image on disk or a procedural generator (synthesized after planning).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TextureFile {
    /// Its name, unique among textures.
    pub name: String,
    /// What it feeds.
    pub usage: TextureUsage,
    /// An image on disk (exactly one of `image` and `procedural`).
    #[serde(default)]
    pub image: Option<ImageSource>,
    /// A generator, synthesized at the planned size.
    #[serde(default)]
    pub procedural: Option<ProceduralSource>,
}

/// An image texture's file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ImageSource {
    /// PNG (or anything `image` decodes), relative to the scene file.
    pub path: String,
}

/// A procedural texture: a generator and its parameters (see `texture::GENERATORS`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralSource {
    /// The generator's name.
    pub generator: String,
    /// Its parameters; each has a default.
    #[serde(default)]
    pub params: serde_json::Map<String, serde_json::Value>,
}

/// A material: textures in slots, a UV transform, and whether it is glass or a mirror.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    /// Its name, unique among materials.
    pub name: String,
    /// Slot name (`diffuse`, `bump`, ...) to texture name.
    #[serde(default)]
    pub textures: BTreeMap<String, String>,
    /// Applied to the mesh's UVs before every texture lookup.
    #[serde(default)]
    pub uv_transform: UvTransform,
    /// Glass: planned in the transparent pass, and what lies behind it through the glass.
    #[serde(default)]
    pub transparent: bool,
    /// A mirror: what it reflects is planned from traced rays or a heuristic.
    #[serde(default)]
    pub reflective: bool,
}

/// `uv' = R(rotation) * (scale * uv) + offset`, applied before any texture lookup.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct UvTransform {
    /// Repeats per UV unit along u and v (default 1).
    #[serde(default = "unit_scale")]
    pub scale: [f32; 2],
    /// Rotation of the scaled UVs, degrees.
    #[serde(default)]
    pub rotation_deg: f32,
    /// Added after scaling and rotating.
    #[serde(default)]
    pub offset: [f32; 2],
}

fn unit_scale() -> [f32; 2] {
    [1.0, 1.0]
}

impl UvTransform {
    /// The linear part `R * scale`.
    pub fn linear(self) -> glam::Mat2 {
        glam::Mat2::from_angle(self.rotation_deg.to_radians())
            * glam::Mat2::from_diagonal(self.scale.into())
    }

    /// The affine map `uv -> R * (scale * uv) + offset`.
    pub fn mapper(self) -> impl Fn(glam::Vec2) -> glam::Vec2 {
        let linear = self.linear();
        let offset = glam::Vec2::from(self.offset);
        move |uv| linear * uv + offset
    }
}

impl Default for UvTransform {
    fn default() -> Self {
        Self {
            scale: unit_scale(),
            rotation_deg: 0.0,
            offset: [0.0, 0.0],
        }
    }
}

/// An object: a mesh, a terrain or a glTF file, its material and its transform.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// Its name, unique among objects (a glTF's objects are named `<name>/<node>`).
    pub name: String,
    /// Its material's name (meshes and terrains; a glTF brings its own materials).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// An OBJ mesh (exactly one of `mesh`, `terrain` and `gltf`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshSource>,
    /// A height-mapped terrain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terrain: Option<TerrainSource>,
    /// A glTF 2.0 file (`.gltf` or `.glb`): its meshes, materials and textures, flattened to
    /// world space and then moved by `transform`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gltf: Option<GltfSource>,
    /// Object-to-world transform (a terrain is built centred on the origin, then moved).
    #[serde(default)]
    pub transform: TransformFile,
}

/// An OBJ mesh file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSource {
    /// OBJ file, relative to the scene file.
    pub path: String,
}

/// A glTF 2.0 file as an object source.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GltfSource {
    /// `.gltf` (with its buffers and images beside it) or `.glb`, relative to the scene file.
    pub path: String,
    /// Also plan for the file's cameras (after the scene's own).
    #[serde(default)]
    pub cameras: bool,
}

/// A height-mapped terrain on the xz plane: x in `[-size.0/2, size.0/2]`, z likewise, y up.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainSource {
    /// 8/16-bit grayscale PNG; the normalized value `h` in [0, 1] becomes `y = offset + h * height_scale`.
    pub heightmap: String,
    /// World extent along x and z.
    pub size: [f32; 2],
    /// World height of a normalized sample of 1.
    pub height_scale: f32,
    /// World height of a normalized sample of 0.
    #[serde(default)]
    pub height_offset: f32,
    /// An explicit grid of regions along x and z, each with its own subdivision level. Left
    /// out, the plan chooses the regions from the prepass (a quadtree: small near the camera,
    /// large far away).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regions: Option<[u32; 2]>,
    /// Base-mesh cells (two triangles each) per region along x and z, before subdivision.
    #[serde(default = "one_cell")]
    pub cells_per_region: [u32; 2],
    /// How the height map is interpolated between samples (default bilinear).
    #[serde(default)]
    pub sampling: crate::terrain::Sampling,
    /// Plan and bake a normal map of the terrain from its height map (texture
    /// `<object>.normal`, usage `normal`, on the terrain's own UVs).
    #[serde(default = "yes")]
    pub normal_map: bool,
    /// The frame the glTF's tangent-space normal map is baked in: `mesh` (the default: the
    /// mesh's own normals and tangents, the map baked against them, one per tile: what Blender
    /// 3.x's Cycles shades right) or `flat` (the undisplaced plane's, one map for every mesh
    /// and tile). Given, it needs a normal map.
    #[serde(default)]
    pub normal_frame: Option<crate::terrain::NormalFrame>,
}

fn yes() -> bool {
    true
}

fn one_cell() -> [u32; 2] {
    [1, 1]
}

/// Object-to-world transform: scale, then rotate about x, y, z (degrees), then translate.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TransformFile {
    /// World offset, applied last.
    #[serde(default)]
    pub translate: [f32; 3],
    /// Rotation about x, then y, then z, degrees.
    #[serde(default)]
    pub rotate_deg: [f32; 3],
    /// Scale per axis, applied first.
    #[serde(default = "unit_scale3")]
    pub scale: [f32; 3],
}

fn unit_scale3() -> [f32; 3] {
    [1.0, 1.0, 1.0]
}

impl Default for TransformFile {
    fn default() -> Self {
        Self {
            translate: [0.0; 3],
            rotate_deg: [0.0; 3],
            scale: unit_scale3(),
        }
    }
}

/// Which per-pixel resolution formula to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Formula {
    /// rho = max(|J_x|, |J_y|): the Vulkan/OpenGL isotropic LOD scale factor (default).
    #[default]
    Isotropic,
    /// The paper's eq. 1-4: du/dx and dv/dy only (wrong for rotated UVs; for comparison).
    Paper,
}

/// The renderer family a plan is for: how the renderer that draws the bake filters a texture,
/// which decides how many texels a pixel needs (the plan's texel contract).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum RenderTarget {
    /// Lookups filtered over a mip chain at the pixel's footprint: rasterizers' trilinear
    /// filtering, and ray-differential renderers (pbrt, Arnold, RenderMan). One texel per pixel
    /// is all such a filter shows (default).
    #[default]
    MipFiltered,
    /// Many samples per pixel, each a bilinear lookup on the full-size texture and no mips
    /// (Blender Cycles): the samples integrate the pixel, so finer texels still change its
    /// average, up to [`RenderTarget::texels_per_pixel`].
    Supersampled,
}

impl RenderTarget {
    /// Texels per rendered pixel (per axis) a plan for this target gives its most demanding
    /// pixel. Supersampled: 2 (the guide, docs/src/texel-contracts.md): a bilinear lookup on
    /// level 0 passes 81 % of the pixel's Nyquist frequency at 2 texels a pixel (41 % at 1), and
    /// on the alley under the supersampled referee the error fell 3.3x from 1 to 2 texels per
    /// pixel for 3.1x the memory.
    pub fn texels_per_pixel(self) -> f64 {
        match self {
            Self::MipFiltered => 1.0,
            Self::Supersampled => SUPERSAMPLED_TEXELS_PER_PIXEL,
        }
    }
}

/// See [`RenderTarget::texels_per_pixel`].
pub const SUPERSAMPLED_TEXELS_PER_PIXEL: f64 = 2.0;

/// What a texture that no pixel uses gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UnseenPolicy {
    /// The minimum size (default): nothing on screen needs it.
    #[default]
    Min,
    /// The reference size: the source size of an image, `procedural_reference_size` otherwise.
    Reference,
}

/// The `plan` block: texture sizing, subdivision, reflections, glass.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanSettings {
    /// The renderer family the plan is for: how many texels a pixel needs.
    pub target: RenderTarget,
    /// Texels per pixel per axis at the most demanding pixel; overrides the target's own
    /// ([`RenderTarget::texels_per_pixel`]), for a renderer measured otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texels_per_pixel: Option<f64>,
    /// The texture-size formula.
    pub formula: Formula,
    /// The smallest planned texture side.
    pub min_size: u32,
    /// The largest planned texture side.
    pub max_size: u32,
    /// Round planned sizes up to powers of two.
    pub power_of_two: bool,
    /// Round planned sizes up onto the reference's own mip chain (the reference halved a whole
    /// number of times, both axes alike): a mip filter then reads exactly the reference's
    /// levels wherever the plan suffices. Default: the target's ([`PlanSettings::mip_chain`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mip_chain: Option<bool>,
    /// Extra levels per usage (positive: finer); overrides `TextureUsage::default_bias`.
    pub usage_bias: BTreeMap<TextureUsage, i32>,
    /// What an unseen texture gets.
    pub unseen: UnseenPolicy,
    /// Side of the square that a procedural texture is baked at without a plan (the reference).
    pub procedural_reference_size: u32,
    /// How terrain regions get their levels.
    pub subdivision: SubdivisionSettings,
    /// How objects seen in mirrors are planned.
    pub reflections: ReflectionSettings,
    /// How glass is planned.
    pub transparency: TransparencySettings,
    /// Margin drawn around every view's frustum, as a fraction of the image's width and height
    /// added on each side: geometry that far off-screen is planned as if it were on screen (like
    /// Arnold's frustum padding). Default 0.05.
    pub guard_band: f32,
}

/// How objects seen only in mirrors are planned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ReflectionPolicy {
    /// The paper's: an object no view sees directly, while some mirror is visible, gets the
    /// detail it would need if it filled the screen.
    ScreenCap,
    /// The paper's: such an object gets the detail of the largest visible mirror's finest pixel.
    LargestMirror,
    /// Trace reflected rays from the prepass pixels of reflective materials (default).
    #[default]
    Traced,
}

/// The `plan.reflections` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReflectionSettings {
    /// How objects seen only in mirrors are planned.
    pub policy: ReflectionPolicy,
    /// Mirror bounces a traced ray may take (policy `traced`), at least 1.
    pub max_bounces: u32,
}

impl Default for ReflectionSettings {
    fn default() -> Self {
        Self {
            policy: ReflectionPolicy::default(),
            max_bounces: 4,
        }
    }
}

/// The `plan.transparency` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransparencySettings {
    /// How much a transparent surface blurs what is seen through it, as a footprint factor of at
    /// least 1: 1 is clear glass (what lies behind needs its full detail), 2 halves the
    /// resolution textures behind it need.
    pub refraction_blur: f32,
}

impl Default for TransparencySettings {
    fn default() -> Self {
        Self {
            refraction_blur: 1.0,
        }
    }
}

/// How a region's subdivision level is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum LevelMetric {
    /// The paper's: subdivided edges project to at most `pixel_error` rendered pixels (capped
    /// at the height map's texel).
    Edge,
    /// The default: the mesh deviates from the continuous displaced surface by at most
    /// `pixel_error` rendered pixels (a position bound; shading comes from the normals).
    #[default]
    Error,
}

/// How a terrain's planned mesh is made from its regions' plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TerrainMesher {
    /// The default: one greedy TIN of the whole terrain (`terrain::tin`: Garland-Heckbert
    /// insertion, what hmm, Delatin and the terrain tools for Cesium and Mapbox tiles make),
    /// every grid point within its region's tolerance (`pixel_error` times the region's finest
    /// footprint, vertically): the triangles go where the surface and the view need them. With
    /// `tin_tolerance`, within that one tolerance everywhere: blind to the view, the peer a
    /// terrain user would use instead of a plan.
    #[default]
    Tin,
    /// One right-triangulated irregular network over the whole terrain (`terrain::rtin`), a
    /// triangle split wherever the surface strays from it by more than its region's tolerance:
    /// the last release's default (measured against the TIN in the guide, docs/src/terrain.md).
    Rtin,
    /// Every region refined to its planned level by `scheme`, the regions stitched: the paper's
    /// mesh, and what a level means.
    Regions,
    /// The height map's texel grid, every texel cut into `texel_grid_cells`^2 cells of two
    /// triangles, whatever the view: the converged surface (exact along the texel lines, where
    /// a bilinear height field is kinked) that `compare` measures every point against, baked
    /// for rendering it elsewhere (Cycles). Not a plan: levels and tolerances do not move it.
    TexelGrid,
}

/// The `plan.subdivision` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SubdivisionSettings {
    /// How a terrain's planned mesh is made: an RTIN held to each region's tolerance, or each
    /// region at its level.
    pub mesher: TerrainMesher,
    /// How terrain regions are refined; levels count this scheme's steps.
    pub scheme: crate::subdiv::Scheme,
    /// How a region's level is chosen.
    pub metric: LevelMetric,
    /// Rendered pixels an edge (metric `edge`) or a deviation (metric `error`) may span.
    pub pixel_error: f32,
    /// Level of regions no pixel sees, and the least any region gets.
    pub min_level: u32,
    /// The most steps any region gets.
    pub max_level: u32,
    /// With `mesher: tin`, one vertical deviation (world units) the TIN is held to everywhere,
    /// whatever the view; absent, each region's own tolerance (`pixel_error` times its finest
    /// footprint, as the RTIN's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tin_tolerance: Option<f64>,
    /// With `mesher: texel_grid`, cells per height-map texel side (1 to 64; absent: 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texel_grid_cells: Option<u32>,
    /// The fraction of `pixel_error` a terrain's outline (where it meets the sky or covers
    /// farther ground, `prepass::silhouette`) is held to, in (0, 1]; 1 holds it as the rest.
    /// Default 0.5: measured in Cycles at equal MSE, the plans then needed 4.9-6.1x less
    /// geometry than the greedy TIN on the ground fixture (3.3-5.9x at 1) and 13-22x on the
    /// Andes (9.6-17.3x), the demo within 6 % of where it was.
    pub silhouette_error: f32,
}

impl Default for SubdivisionSettings {
    fn default() -> Self {
        Self {
            mesher: TerrainMesher::Tin,
            scheme: crate::subdiv::Scheme::Sqrt3,
            metric: LevelMetric::Error,
            pixel_error: 1.0,
            min_level: 0,
            max_level: 12,
            tin_tolerance: None,
            texel_grid_cells: None,
            silhouette_error: 0.5,
        }
    }
}

impl Default for PlanSettings {
    fn default() -> Self {
        Self {
            target: RenderTarget::default(),
            texels_per_pixel: None,
            formula: Formula::default(),
            min_size: 1,
            max_size: 16384,
            power_of_two: false,
            mip_chain: None,
            usage_bias: BTreeMap::new(),
            unseen: UnseenPolicy::default(),
            procedural_reference_size: 4096,
            subdivision: SubdivisionSettings::default(),
            reflections: ReflectionSettings::default(),
            transparency: TransparencySettings::default(),
            guard_band: 0.05,
        }
    }
}

impl PlanSettings {
    /// Texels per pixel per axis the plan gives its most demanding pixel: `texels_per_pixel`,
    /// else the target's.
    pub fn texels_per_pixel(&self) -> f64 {
        (self.texels_per_pixel).unwrap_or(self.target.texels_per_pixel())
    }

    /// Whether sizes go onto the reference's mip chain: `mip_chain`, else yes for the
    /// mip-filtered target, whose filter reproduces the reference exactly on its own chain and
    /// resamples everything off it (the guide, docs/src/texel-contracts.md: at equal memory the
    /// chain scores 20 to 150 times lower error under that referee on the alley and the
    /// dungeon), and no for the supersampled target, whose samples read level 0 of whatever
    /// size they are given.
    pub fn mip_chain(&self) -> bool {
        (self.mip_chain).unwrap_or(self.target == RenderTarget::MipFiltered)
    }

    /// The bias of `usage`: `usage_bias`'s entry, else the usage's default.
    pub fn bias(&self, usage: TextureUsage) -> i32 {
        self.usage_bias
            .get(&usage)
            .copied()
            .unwrap_or(usage.default_bias())
    }
}
