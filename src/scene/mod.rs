//! Scenes: what the user describes (`format`), resolved and validated into what the prepass draws.

mod camera;
mod format;
mod lights;
mod load;

pub use crate::mesh::TriMesh;
pub use crate::terrain::{HeightMap, Terrain};
pub use crate::texture::TextureUsage;
pub use camera::Camera;
pub use format::{
    Formula, LevelMetric, PlanSettings, ReflectionPolicy, ReflectionSettings, Resolution,
    SceneFile, SubdivisionSettings, TransparencySettings, UnseenPolicy, UvTransform,
};
pub use lights::{Lighting, DEFAULT_LIGHTING};
pub use load::{load_scene, load_scene_str};

use std::collections::BTreeMap;
use std::path::PathBuf;

/// A loaded scene: every path resolved, every reference checked, every mesh in world space.
#[derive(Debug, Clone)]
pub struct Scene {
    pub path: PathBuf,
    pub render: Resolution,
    pub raster: Resolution,
    /// Every view: the scene's cameras, then the samples of its camera path.
    pub cameras: Vec<Camera>,
    /// One per camera, for reports ("camera 1", "path 0.50 s", or the camera's own name).
    pub camera_names: Vec<String>,
    pub textures: Vec<Texture>,
    pub materials: Vec<Material>,
    pub objects: Vec<Object>,
    pub lights: Lighting,
    pub plan: PlanSettings,
}

#[derive(Debug, Clone)]
pub struct Texture {
    pub name: String,
    pub usage: TextureUsage,
    pub source: TextureSource,
}

#[derive(Debug, Clone)]
pub enum TextureSource {
    /// An image on disk; its native size caps the plan (we never upscale).
    Image {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    /// A generator and its parameters, stored until the plan fixes the size to bake at;
    /// `function` is the validated generator they describe.
    Procedural {
        generator: String,
        params: serde_json::Map<String, serde_json::Value>,
        function: crate::texture::Generator,
    },
    /// The normal map of terrain object `object`, derived from its height map; that map's size
    /// caps the plan (finer normals than the height map's samples carry no information).
    TerrainNormal {
        object: usize,
        width: u32,
        height: u32,
    },
}

#[derive(Debug, Clone)]
pub struct Material {
    pub name: String,
    /// Slot name to index into `Scene::textures`.
    pub slots: BTreeMap<String, usize>,
    pub uv_transform: UvTransform,
    pub transparent: bool,
    pub reflective: bool,
}

impl Material {
    pub fn is_textured(&self) -> bool {
        !self.slots.is_empty()
    }
}

#[derive(Debug, Clone)]
pub struct Object {
    pub name: String,
    /// Index into `Scene::materials`.
    pub material: usize,
    pub geometry: Geometry,
    /// The terrain normal map lodplan derives for this object (index into `Scene::textures`),
    /// sampled on the terrain's own UVs, before the material's `uv_transform`.
    pub normal_map: Option<usize>,
}

impl Object {
    /// Cells the prepass measures footprints on: a terrain's leaves, one for a mesh.
    pub fn leaf_count(&self) -> usize {
        match &self.geometry {
            Geometry::Terrain(t) => (t.leaves[0] * t.leaves[1]) as usize,
            Geometry::Mesh(_) => 1,
        }
    }
}

#[derive(Debug, Clone)]
pub enum Geometry {
    Mesh(TriMesh),
    Terrain(Terrain),
}
