//! `manifest.json`: what a bake wrote and how a renderer wires it. Written by [`super::bake`],
//! read back by `lodplan render`, the tests and anyone scripting a renderer.

use crate::mesh::TopologyReport;
use crate::scene::TerrainMesher;
use crate::texture::BakedTexture;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What one `lodplan bake` wrote into its directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The scene file the bake planned.
    pub scene: String,
    /// The plan the bake followed, relative to the bake directory.
    pub plan: String,
    /// The bake as a glTF 2.0 scene (beside its `.bin`), relative to the bake directory.
    #[serde(default)]
    pub gltf: String,
    /// Every texture of the scene, in scene order.
    pub textures: Vec<TextureBake>,
    /// Every terrain object (meshes are not baked).
    pub objects: Vec<ObjectBake>,
    /// Tile side in leaves (`lodplan bake --tile-leaves`): each terrain mesh is written one
    /// file set per tile, so a bake holds one tile at a time; `null`: one per terrain.
    pub tile_leaves: Option<u32>,
    /// Sums over textures and terrains.
    pub totals: Totals,
    /// Wall time of the bake, summed over its shards when merged (0 with `--reproducible`).
    pub bake_ms: f64,
    /// The process's peak resident memory when the bake was done (Linux's `VmHWM`; 0 with
    /// `--reproducible` or where the system does not say): what a bake of this size needs; the
    /// largest shard's when merged.
    #[serde(default)]
    pub peak_rss_bytes: u64,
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

    /// Texture bytes a renderer of the glTF holds (uncompressed, no mip chain): every
    /// texture's, except that a terrain in its mesh's frame holds its tiles' maps instead of
    /// its object-space map: windows of a map planned up to 4x finer than the object-space
    /// file (`scene::Texture::baked_size`), which overlap where the tiles' triangles reach
    /// past their borders.
    pub fn gltf_texture_bytes(&self) -> u64 {
        let normal = crate::scene::TextureUsage::Normal;
        let mut bytes: u64 = self.textures.iter().map(|t| t.bytes).sum();
        for object in &self.objects {
            let windows: Vec<_> = (object.tiles.iter())
                .filter_map(|t| t.normal_map.as_ref())
                .map(|m| m.window.size)
                .collect();
            let Some(map) = object.normal_map.as_ref().filter(|_| !windows.is_empty()) else {
                continue;
            };
            let object_space = self.textures.iter().find(|t| t.path == map.path);
            bytes -= object_space.map_or(0, |t| t.bytes);
            bytes += windows.iter().map(|&s| normal.bytes_at(s)).sum::<u64>();
        }
        bytes
    }
}

/// One texture's file, at its planned size (a terrain's object-space normal map at most at its
/// height map's: `scene::Texture::baked_size`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextureBake {
    /// The scene's texture name.
    pub name: String,
    /// Width in texels as baked.
    pub width: u32,
    /// Height in texels as baked.
    pub height: u32,
    /// Relative to the bake directory.
    pub path: String,
    /// In-memory size as the plan counts it (uncompressed, no mip chain), at the size baked.
    pub bytes: u64,
    /// The same at the texture's reference size (as baked).
    pub reference_bytes: u64,
    /// Size of the PNG file.
    pub file_bytes: u64,
    /// Time to synthesize or resize and encode it (0 with `--reproducible`).
    pub millis: f64,
}

impl TextureBake {
    /// The manifest entry of `baked`, whose size at the reference is `reference_bytes`.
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

/// One terrain: its planned mesh (as tiles), per region what it holds, and its uniform
/// reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectBake {
    /// The scene's object name.
    pub name: String,
    /// The planned mesh, one file set per tile (one tile unless the bake was tiled); tiles
    /// share their border vertices bit for bit, so loading all of them gives the crack-free
    /// mesh.
    pub tiles: Vec<TileBake>,
    /// Vertices of the planned mesh as written: a vertex on a tile border counts in each tile.
    pub vertices: usize,
    /// Triangles of the planned mesh.
    pub triangles: usize,
    /// Geometry bytes as lodplan counts them (`mesh::geometry_bytes`), over the tiles.
    pub bytes: u64,
    /// How the planned mesh was made (the plan's `subdivision.mesher`): `rtin`, triangles where
    /// the surface strays from them by more than their region's `tolerance`; `regions`, every
    /// region refined to its `level`; `tin`, a greedy TIN held to one vertical `tolerance`.
    pub mesher: TerrainMesher,
    /// The leaf grid the regions' rectangles count in.
    pub leaves: [u32; 2],
    /// Per region of the plan's partition: its level and what it holds.
    pub regions: Vec<RegionBake>,
    /// The uniform reference bake of the same terrain (`null` with `--no-uniform`).
    pub uniform: Option<UniformBake>,
    /// The terrain's normal map, for both meshes (`null` with `"normal_map": false`).
    pub normal_map: Option<NormalMapBake>,
}

/// One tile of a terrain mesh: its files and what it holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TileBake {
    /// Its column and row in the tile grid.
    pub cell: [u32; 2],
    /// The regions it holds (indices into the plan's regions; for the uniform reference, leaf
    /// indices).
    pub regions: Vec<u32>,
    /// The mesh as OBJ, relative to the bake directory.
    pub obj: String,
    /// The same mesh as binary little-endian PLY.
    pub ply: String,
    /// The same mesh as the glTF scene's buffer (planned meshes with triangles only).
    pub bin: Option<String>,
    /// Vertices of the tile.
    pub vertices: usize,
    /// Triangles of the tile.
    pub triangles: usize,
    /// Geometry bytes of the tile.
    pub bytes: u64,
    /// Topological counts of the tile (watertight but for its outer border).
    pub topology: TopologyReport,
    /// Lower and upper corner of its positions.
    pub bounds: [[f32; 3]; 2],
    /// Its own glTF normal map (`normal_frame: mesh`: baked against this tile's normals and
    /// tangents), the window of the terrain's map its triangles read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_map: Option<TileNormalMap>,
}

/// A tile's tangent-space normal map: the terrain's map at its planned size, cut to the texels
/// the tile reads, in the tile's own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TileNormalMap {
    /// Its file, relative to the bake directory.
    pub path: String,
    /// Which texels of the terrain's map it holds (the glTF maps the tile's UVs onto them with
    /// `KHR_texture_transform`; the whole map needs none).
    pub window: crate::terrain::TexelWindow,
}

/// How a renderer wires a terrain normal map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormalMapBake {
    /// The texture's file, relative to the bake directory (also listed under `textures`).
    pub path: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Always `"object"`: normals in the OBJ/PLY's own coordinates (lodplan's world, y up), not
    /// tangent space, so the map does not depend on the mesh it is applied to.
    pub space: String,
    /// How a texel encodes a unit normal `n`.
    pub encoding: String,
    /// The same normals in tangent space (encoded alike), the baked glTF's `normalTexture`, in
    /// the terrain's flat frame (`Terrain::tangent_frame`) on a mesh whose every `NORMAL` and
    /// `TANGENT` is that frame's. `null` with `normal_frame: mesh`, where each tile has its own
    /// (`tiles[].normal_map`), in the frame its normals and MikkTSpace tangents give. Not
    /// counted in the totals: a renderer holds one of the two.
    pub tangent_path: Option<String>,
}

/// One region of a baked terrain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionBake {
    /// Its index in the plan's `regions`.
    pub index: u32,
    /// Its subdivision level (the mesh's with `mesher: regions`).
    pub level: u32,
    /// With `mesher: rtin`, the deviation from the surface its triangles are held to; with
    /// `mesher: tin`, the TIN's one vertical tolerance (world units; `null` where unseen: no
    /// bound).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub tolerance: Option<f64>,
    /// The region's (u, v) rectangle `[u0, v0, u1, v1]`.
    pub uv_rect: [f32; 4],
    /// Vertices of this region's triangles; border vertices count in every region they touch.
    pub vertices: usize,
    /// Triangles of this region (stitching fans included).
    pub triangles: usize,
    /// Geometry bytes of this region's vertices and triangles.
    pub bytes: u64,
}

/// The uniform reference: every leaf at one level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UniformBake {
    /// The level, on the leaf grid (default: the plan's finest).
    pub level: u32,
    /// The mesh, one file set per tile (no glTF buffer).
    pub tiles: Vec<TileBake>,
    /// Vertices of the uniform mesh as written.
    pub vertices: usize,
    /// Triangles of the uniform mesh.
    pub triangles: usize,
    /// Geometry bytes of the uniform mesh.
    pub bytes: u64,
}

/// Sums over a bake's textures and terrains, planned against reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Planned texture bytes of the texture files (each terrain's object-space map, not its
    /// tiles' mesh-frame maps: [`Manifest::gltf_texture_bytes`]).
    pub texture_bytes: u64,
    /// Texture bytes at the reference sizes.
    pub reference_texture_bytes: u64,
    /// Planned terrain geometry bytes.
    pub geometry_bytes: u64,
    /// Uniform reference geometry bytes (0 with `--no-uniform`).
    pub reference_geometry_bytes: u64,
    /// Planned terrain triangles.
    pub triangles: usize,
    /// Uniform reference triangles (0 with `--no-uniform`).
    pub reference_triangles: usize,
}
