//! `manifest.json`: what a bake wrote and how a renderer wires it. Written by [`super::bake`],
//! read back by `lodplan render`, the tests and anyone scripting a renderer.

use crate::mesh::TopologyReport;
use crate::texture::BakedTexture;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub scene: String,
    /// The plan the bake followed, relative to the bake directory.
    pub plan: String,
    pub textures: Vec<TextureBake>,
    pub objects: Vec<ObjectBake>,
    pub totals: Totals,
    pub bake_ms: f64,
}

impl Manifest {
    /// Reads `manifest.json` from a bake directory.
    pub fn load(bake_dir: &Path) -> Result<Self> {
        let path = bake_dir.join("manifest.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("{} is not a lodplan bake manifest", path.display()))
    }
}

/// One texture's file, at its planned size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextureBake {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Relative to the bake directory.
    pub path: String,
    /// In-memory size as the plan counts it (uncompressed, no mip chain).
    pub bytes: u64,
    /// The same at the texture's reference size.
    pub reference_bytes: u64,
    /// Size of the PNG file.
    pub file_bytes: u64,
    pub millis: f64,
}

impl TextureBake {
    pub fn new(baked: BakedTexture, reference_bytes: u64) -> Self {
        Self {
            name: baked.name,
            width: baked.width,
            height: baked.height,
            path: baked.path,
            bytes: baked.bytes,
            reference_bytes,
            file_bytes: baked.file_bytes,
            millis: baked.millis,
        }
    }
}

/// One terrain: its planned mesh, per region what it holds, and its uniform reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectBake {
    pub name: String,
    pub obj: String,
    pub ply: String,
    pub vertices: usize,
    pub triangles: usize,
    pub bytes: u64,
    pub topology: TopologyReport,
    /// The leaf grid the regions' rectangles count in.
    pub leaves: [u32; 2],
    pub regions: Vec<RegionBake>,
    pub uniform: UniformBake,
    /// The terrain's normal map, for both meshes (`null` with `"normal_map": false`).
    pub normal_map: Option<NormalMapBake>,
}

/// How a renderer wires a terrain normal map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalMapBake {
    /// The texture's file, relative to the bake directory (also listed under `textures`).
    pub path: String,
    pub width: u32,
    pub height: u32,
    /// Always `"object"`: normals in the OBJ/PLY's own coordinates (lodplan's world, y up), not
    /// tangent space, so the map does not depend on the mesh it is applied to.
    pub space: String,
    /// How a texel encodes a unit normal `n`.
    pub encoding: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionBake {
    pub index: u32,
    pub level: u32,
    /// The region's (u, v) rectangle `[u0, v0, u1, v1]`.
    pub uv_rect: [f32; 4],
    /// Vertices of this region's triangles; border vertices count in every region they touch.
    pub vertices: usize,
    pub triangles: usize,
    pub bytes: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UniformBake {
    pub level: u32,
    pub obj: String,
    pub ply: String,
    pub vertices: usize,
    pub triangles: usize,
    pub bytes: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    pub texture_bytes: u64,
    pub reference_texture_bytes: u64,
    pub geometry_bytes: u64,
    pub reference_geometry_bytes: u64,
    pub triangles: usize,
    pub reference_triangles: usize,
}
