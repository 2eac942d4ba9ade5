//! Scenes: what the user describes (`format`), resolved and validated into what the prepass draws.

mod camera;
mod format;
mod from_gltf;
mod lights;
mod load;
mod shading;

pub use crate::mesh::TriMesh;
pub use crate::terrain::{HeightMap, Terrain};
pub use crate::texture::TextureUsage;
pub use camera::Camera;
pub use format::{
    Formula, LevelMetric, PlanSettings, ReflectionPolicy, ReflectionSettings, RenderTarget,
    Resolution, SceneFile, SubdivisionSettings, TerrainMesher, TransparencySettings, UnseenPolicy,
    UvTransform, SUPERSAMPLED_TEXELS_PER_PIXEL,
};
pub use from_gltf::{gltf_json_uv_transform, gltf_uv_transform};
pub use lights::{Lighting, DEFAULT_LIGHTING};
pub use load::{is_gltf, load_scene, load_scene_str, GLTF_RENDER};
pub use shading::{AlphaMode, Shading, DEFAULT_IOR};

use std::collections::BTreeMap;
use std::path::PathBuf;

/// A loaded scene: every path resolved, every reference checked, every mesh in world space.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene file it was loaded from (relative paths resolved against its folder).
    pub path: PathBuf,
    /// Size of the final render.
    pub render: Resolution,
    /// Size of the prepass raster.
    pub raster: Resolution,
    /// Every view: the scene's cameras, then the samples of its camera path.
    pub cameras: Vec<Camera>,
    /// One per camera, for reports ("camera 1", "path 0.50 s", or the camera's own name).
    pub camera_names: Vec<String>,
    /// Every texture, the derived terrain normal maps included.
    pub textures: Vec<Texture>,
    /// Every material.
    pub materials: Vec<Material>,
    /// Every object, in world space.
    pub objects: Vec<Object>,
    /// The sun and the sky.
    pub lights: Lighting,
    /// Planning settings.
    pub plan: PlanSettings,
}

impl Scene {
    /// Which of texture `texture`'s texels its materials show, so what its resized colour
    /// averages over: by alpha if any material blends it, the texels at or above the lowest
    /// cut-off if any cuts it out (a cut-off of 0 shows them all), otherwise every texel.
    pub fn colour_weight(&self, texture: usize) -> crate::texture::ColourWeight {
        use crate::texture::ColourWeight;
        let users = (self.materials.iter()).filter(|m| m.slots.values().any(|&t| t == texture));
        let mut weight = ColourWeight::Every;
        for material in users {
            weight = match (material.shading.alpha, weight) {
                (AlphaMode::Blend, _) | (_, ColourWeight::Alpha) => ColourWeight::Alpha,
                (AlphaMode::Mask { cutoff }, ColourWeight::AtLeast(other)) => {
                    ColourWeight::AtLeast(cutoff.min(other))
                }
                (AlphaMode::Mask { cutoff }, ColourWeight::Every) if cutoff > 0.0 => {
                    ColourWeight::AtLeast(cutoff)
                }
                (_, weight) => weight,
            };
        }
        weight
    }

    /// A hash of what this scene is: every field as loaded but its own path (cameras, lights,
    /// settings, every material, texture parameter, mesh vertex and height sample), and the
    /// bytes of every image file it reads, which the loaded scene holds only by path. The same
    /// files loaded from the same path give the same hash, an edit to any of them another: what
    /// `merge` holds shards to, beside the plan's hash.
    pub fn content_hash(&self) -> String {
        use std::fmt::Write as _;
        let mut hash = crate::fnv::Fnv1a::default();
        let _ = write!(
            hash,
            "{:?}{:?}{:?}{:?}{:?}{:?}{:?}{:?}{:?}",
            self.render,
            self.raster,
            self.cameras,
            self.camera_names,
            self.textures,
            self.materials,
            self.objects,
            self.lights,
            self.plan
        );
        for texture in &self.textures {
            if let TextureSource::Image {
                origin: crate::texture::ImageOrigin::File(path),
                ..
            } = &texture.source
            {
                hash.bytes(&std::fs::read(path).unwrap_or_default());
            }
        }
        hash.hex()
    }

    /// Where texture `texture`'s texels come from, as the bake makes them.
    pub fn texel_source(&self, texture: usize) -> crate::texture::TexelSource<'_> {
        use crate::texture::{NormalSpace, TexelSource};
        match &self.textures[texture].source {
            TextureSource::Procedural { function, .. } => TexelSource::Procedural(function),
            TextureSource::Image { origin, .. } => {
                TexelSource::Image(origin, self.colour_weight(texture))
            }
            TextureSource::TerrainNormal { object, .. } => {
                let Geometry::Terrain(terrain) = &self.objects[*object].geometry else {
                    unreachable!("terrain normal maps belong to terrains (scene::load)");
                };
                TexelSource::TerrainNormal(terrain, NormalSpace::World)
            }
        }
    }

    /// Keeps only the view called `name` (`--camera`); fails, listing the views, when there is
    /// none of that name.
    pub fn keep_view(&mut self, name: &str) -> anyhow::Result<()> {
        let Some(i) = self.camera_names.iter().position(|n| n == name) else {
            anyhow::bail!(
                "no view called {name:?}; the scene's views: {}",
                self.camera_names
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        };
        self.cameras = vec![self.cameras[i]];
        self.camera_names = vec![self.camera_names[i].clone()];
        Ok(())
    }
}

/// A texture of the scene.
#[derive(Debug, Clone)]
pub struct Texture {
    /// Its unique name.
    pub name: String,
    /// What it feeds.
    pub usage: TextureUsage,
    /// Where its texels come from.
    pub source: TextureSource,
}

/// Where a texture's texels come from.
#[derive(Debug, Clone)]
pub enum TextureSource {
    /// An image (a file, or bytes inside a glTF); its native size caps the plan (we never
    /// upscale).
    Image {
        /// Where its encoded bytes are.
        origin: crate::texture::ImageOrigin,
        /// Its native width.
        width: u32,
        /// Its native height.
        height: u32,
    },
    /// A generator and its parameters, stored until the plan fixes the size to bake at;
    /// `function` is the validated generator they describe.
    Procedural {
        /// The generator's name, as written.
        generator: String,
        /// Its parameters, as written.
        params: serde_json::Map<String, serde_json::Value>,
        /// The validated generator.
        function: crate::texture::Generator,
    },
    /// The normal map of terrain object `object`, derived from its height map. Its cap is the
    /// height map's size in the flat frame and four times it in the mesh's frame, where the
    /// glTF's copy also carries the mesh's frame, which turns at every triangle edge, and shows
    /// the bilinear surface's creases (`scene::load`). The object-space copy stops at the
    /// height map's size in both ([`Texture::baked_size`]).
    TerrainNormal {
        /// The terrain object (scene index).
        object: usize,
        /// The cap's width.
        width: u32,
        /// The cap's height.
        height: u32,
        /// The height map's width and height.
        samples: [u32; 2],
    },
}

impl Texture {
    /// The size this texture's file is baked at when it is planned at `size`: `size`, except a
    /// terrain normal map's object-space copy (the manifest's, the USD's, lodplan's renderer's),
    /// which stops at its height map's size, where its consumers were measured (no frame turns
    /// in it; at 4x the ground fixture's plan in lodplan's renderer needed 2.9x less memory than
    /// uniform instead of 22.8x, and whether its finer creases pay there is not measured). Only
    /// the mesh-frame copy is baked at `size` itself.
    pub fn baked_size(&self, size: [u32; 2]) -> [u32; 2] {
        match self.source {
            TextureSource::TerrainNormal { samples, .. } => {
                [size[0].min(samples[0]), size[1].min(samples[1])]
            }
            _ => size,
        }
    }
}

/// A material: textures by slot, a UV transform, glass or mirror.
#[derive(Debug, Clone)]
pub struct Material {
    /// Its unique name.
    pub name: String,
    /// Slot name to index into `Scene::textures`.
    pub slots: BTreeMap<String, usize>,
    /// Applied to UVs before every lookup.
    pub uv_transform: UvTransform,
    /// Glass.
    pub transparent: bool,
    /// A mirror.
    pub reflective: bool,
    /// Its shading factors, carried to the baked glTF.
    pub shading: Shading,
}

impl Material {
    /// Whether any slot holds a texture.
    pub fn is_textured(&self) -> bool {
        !self.slots.is_empty()
    }
}

/// An object of the scene.
#[derive(Debug, Clone)]
pub struct Object {
    /// Its unique name.
    pub name: String,
    /// Index into `Scene::materials`.
    pub material: usize,
    /// Its mesh or terrain.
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

    /// The terrain normal map whose glTF copy is baked against this terrain's own mesh
    /// (`normal_frame: mesh`), rather than in the flat frame beside the other textures.
    pub fn mesh_frame_normal_map(&self) -> Option<usize> {
        match &self.geometry {
            Geometry::Terrain(t) if t.normal_frame == crate::terrain::NormalFrame::Mesh => {
                self.normal_map
            }
            _ => None,
        }
    }
}

/// What an object is made of.
#[derive(Debug, Clone)]
pub enum Geometry {
    /// A triangle mesh in world space.
    Mesh(TriMesh),
    /// A height-mapped terrain.
    Terrain(Terrain),
}
