//! The bake as a glTF 2.0 scene a renderer loads with no wiring (`scene.gltf` + `scene.bin`):
//! every mesh in world space and every terrain's planned mesh (positions, normals, UVs), the
//! materials with their baked textures, the cameras. UVs go back to glTF's v-down convention and
//! `uv_transform` back to `KHR_texture_transform` (the inverse of `scene::from_gltf`'s reading).
//!
//! Written as JSON by hand (serde_json values): the file is small and flat, and the typed
//! `gltf-json` structs would add more ceremony than checking (the Khronos validator is the
//! referee, in the tests).

use super::{NormalMapBake, TextureBake, TileBake};
use crate::scene::{AlphaMode, Material, Scene, TextureUsage, UvTransform, DEFAULT_IOR};
use crate::terrain::TexelWindow;
use anyhow::{Context, Result};
use glam::{Vec2, Vec3, Vec4};
use serde_json::{json, Map, Value};
use std::collections::BTreeSet;
use std::path::Path;

/// The glTF file's name in the bake directory (and `.bin` beside it).
pub const GLTF_FILE: &str = "scene.gltf";
const BIN_FILE: &str = "scene.bin";

/// glTF's component types and buffer-view targets.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// glTF's sampler wrap modes.
const REPEAT: u32 = 10497;
const CLAMP_TO_EDGE: u32 = 33071;

/// A glTF scene being assembled: the meshes' binary buffer (`scene.bin`), the terrain tiles'
/// buffers (one file each, written when the tile was baked), and the JSON arrays that point
/// into them.
#[derive(Default)]
pub(super) struct GltfScene {
    bin: Vec<u8>,
    /// `(uri, byteLength)` of every tile's buffer, in order.
    tile_buffers: Vec<(String, usize)>,
    /// Buffer views, each with its tile buffer (`None`: `scene.bin`, which is listed last).
    views: Vec<(Option<usize>, Value)>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    /// Meshes with a tangent-space normal map, wired into their material, or into a copy of it
    /// when other meshes share it or their primitives read different maps.
    normal_mapped: Vec<NormalMapped>,
}

/// A normal-mapped mesh: its index, its material and, per primitive, the map it reads.
struct NormalMapped {
    mesh: usize,
    material: usize,
    maps: Vec<PrimitiveMap>,
}

/// The tangent-space map one primitive reads: a terrain's one map (`window: None`), or its
/// tile's own window of it.
#[derive(Clone, PartialEq)]
struct PrimitiveMap {
    path: String,
    window: Option<(TexelWindow, [u32; 2])>,
}

/// One mesh object for [`GltfScene::add_mesh`]: world-space vertices and lodplan's UVs.
pub(super) struct MeshData<'a> {
    pub name: &'a str,
    pub material: usize,
    pub mesh: &'a crate::mesh::TriMesh,
    /// Unit length.
    pub normals: &'a [Vec3],
}

/// One terrain for [`GltfScene::add_terrain`]: its planned tiles, whose buffers are written.
pub(super) struct TerrainData<'a> {
    pub name: &'a str,
    pub material: usize,
    pub tiles: &'a [TileBake],
    /// The terrain's normal map: its tangent-space file is wired as the `normalTexture` (the
    /// tiles' normals and tangents are its frame), its object-space file named in the node's
    /// `extras.lodplan` for renderers that take object-space maps.
    pub normal_map: Option<&'a NormalMapBake>,
}

/// What a mesh's part of a glTF buffer holds, in order: positions, normals, tangents (a
/// normal-mapped terrain), UVs (v down), indices; every section's length is a multiple of 4
/// bytes, so no padding. `scene.bin`'s meshes and every tile's own buffer are laid out so.
struct MeshLayout {
    vertices: usize,
    triangles: usize,
    tangents: bool,
    uvs: bool,
}

/// One section of a [`MeshLayout`].
struct Section {
    name: &'static str,
    offset: usize,
    length: usize,
    count: usize,
    kind: &'static str,
    component: u32,
    target: u32,
}

impl MeshLayout {
    fn sections(&self) -> Vec<Section> {
        let v = self.vertices;
        let mut list = vec![("POSITION", v, "VEC3", 12), ("NORMAL", v, "VEC3", 12)];
        if self.tangents {
            list.push(("TANGENT", v, "VEC4", 16));
        }
        if self.uvs {
            list.push(("TEXCOORD_0", v, "VEC2", 8));
        }
        list.push(("indices", 3 * self.triangles, "SCALAR", 4));
        let mut offset = 0;
        (list.into_iter())
            .map(|(name, count, kind, size)| {
                let section = Section {
                    name,
                    offset,
                    length: count * size,
                    count,
                    kind,
                    component: if name == "indices" {
                        UNSIGNED_INT
                    } else {
                        FLOAT
                    },
                    target: if name == "indices" {
                        ELEMENT_ARRAY_BUFFER
                    } else {
                        ARRAY_BUFFER
                    },
                };
                offset += section.length;
                section
            })
            .collect()
    }

    fn byte_length(&self) -> usize {
        self.sections().last().map_or(0, |s| s.offset + s.length)
    }
}

/// Writes a mesh's vertices and triangles to `out` as [`MeshLayout`] lays them out;
/// `tangents`: a normal-mapped terrain's, with handedness, in the frame its map is baked in (as
/// its `normals` are). Streamed: nothing is copied whole.
fn write_mesh_buffer(
    out: &mut impl std::io::Write,
    mesh: &crate::mesh::TriMesh,
    normals: &[Vec3],
    tangents: Option<&[Vec4]>,
) -> std::io::Result<()> {
    out.write_all(bytemuck::cast_slice(&mesh.positions))?;
    out.write_all(bytemuck::cast_slice(normals))?;
    if let Some(tangents) = tangents {
        out.write_all(bytemuck::cast_slice(tangents))?;
    }
    for t in mesh.uvs.as_deref().unwrap_or_default() {
        out.write_all(bytemuck::bytes_of(&Vec2::new(t.x, 1.0 - t.y)))?;
    }
    out.write_all(bytemuck::cast_slice(&mesh.triangles))
}

/// Writes one tile's glTF buffer to `path` ([`write_mesh_buffer`]).
pub(super) fn write_tile_buffer(
    path: &Path,
    mesh: &crate::mesh::TriMesh,
    normals: &[Vec3],
    tangents: Option<&[Vec4]>,
) -> Result<()> {
    let write = || -> std::io::Result<()> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        write_mesh_buffer(&mut out, mesh, normals, tangents)?;
        std::io::Write::flush(&mut out)
    };
    write().with_context(|| format!("cannot write {}", path.display()))
}

impl GltfScene {
    /// Appends `mesh` as a node of its own, its data in `scene.bin`.
    pub fn add_mesh(&mut self, mesh: MeshData) {
        let bounds = (mesh.mesh.positions.iter()).fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let layout = MeshLayout {
            vertices: mesh.mesh.positions.len(),
            triangles: mesh.mesh.triangles.len(),
            tangents: false,
            uvs: mesh.mesh.uvs.is_some(),
        };
        let start = self.bin.len();
        write_mesh_buffer(&mut self.bin, mesh.mesh, mesh.normals, None)
            .expect("writing to memory does not fail");
        let primitive = self.add_primitive(None, start, &layout, bounds, mesh.material);
        self.add_node(mesh.name, mesh.material, vec![primitive], None);
    }

    /// Appends a terrain whose tiles' buffers were written by [`write_tile_buffer`]: one mesh
    /// with one primitive per tile that has triangles (an empty one has no buffer), as a node
    /// of its own.
    pub fn add_terrain(&mut self, terrain: TerrainData) {
        let mut primitives = Vec::new();
        let mut maps = Vec::new();
        for tile in terrain.tiles {
            let layout = MeshLayout {
                vertices: tile.vertices,
                triangles: tile.triangles,
                tangents: terrain.normal_map.is_some(),
                uvs: true,
            };
            let Some(bin) = tile.bin.clone() else {
                continue;
            };
            self.tile_buffers.push((bin, layout.byte_length()));
            let buffer = Some(self.tile_buffers.len() - 1);
            let bounds = (Vec3::from(tile.bounds[0]), Vec3::from(tile.bounds[1]));
            primitives.push(self.add_primitive(buffer, 0, &layout, bounds, terrain.material));
            let map = match (&tile.normal_map, terrain.normal_map) {
                (Some(own), _) => Some(PrimitiveMap {
                    path: own.path.clone(),
                    window: Some((own.window, tile.cell)),
                }),
                (
                    None,
                    Some(NormalMapBake {
                        tangent_path: Some(path),
                        ..
                    }),
                ) => Some(PrimitiveMap {
                    path: path.clone(),
                    window: None,
                }),
                (None, _) => None,
            };
            maps.extend(map);
        }
        let normal_map = terrain.normal_map.map(|map| (map, maps));
        self.add_node(terrain.name, terrain.material, primitives, normal_map);
    }

    /// The buffer views and accessors of a mesh laid out as `layout` from byte `start` of
    /// `buffer` (a tile's; `None`: `scene.bin`), as a primitive of `material`.
    fn add_primitive(
        &mut self,
        buffer: Option<usize>,
        start: usize,
        layout: &MeshLayout,
        (lo, hi): (Vec3, Vec3),
        material: usize,
    ) -> Value {
        let mut attributes = Map::new();
        let mut indices = Value::Null;
        for section in layout.sections() {
            self.views.push((
                buffer,
                json!({ "byteOffset": start + section.offset, "byteLength": section.length,
                        "target": section.target }),
            ));
            let view = self.views.len() - 1;
            let bounds = (section.name == "POSITION").then_some((lo, hi));
            let accessor =
                self.accessor(view, section.count, section.kind, section.component, bounds);
            match section.name {
                "indices" => indices = accessor,
                name => {
                    attributes.insert(name.into(), accessor);
                }
            }
        }
        json!({ "attributes": attributes, "indices": indices, "material": material })
    }

    /// Appends a mesh of `primitives` and its node; a terrain's with its normal map and what
    /// each primitive reads of it.
    fn add_node(
        &mut self,
        name: &str,
        material: usize,
        primitives: Vec<Value>,
        normal_map: Option<(&NormalMapBake, Vec<PrimitiveMap>)>,
    ) {
        self.meshes
            .push(json!({ "name": name, "primitives": primitives }));
        let mesh = self.meshes.len() - 1;
        let mut node = json!({ "name": name, "mesh": mesh });
        if let Some((map, maps)) = normal_map {
            node["extras"] = json!({ "lodplan": { "object_space_normal_map": map.path } });
            self.normal_mapped.push(NormalMapped {
                mesh,
                material,
                maps,
            });
        }
        self.nodes.push(node);
    }

    fn accessor(
        &mut self,
        view: usize,
        count: usize,
        kind: &str,
        component: u32,
        bounds: Option<(Vec3, Vec3)>,
    ) -> Value {
        let mut a =
            json!({ "bufferView": view, "componentType": component, "count": count, "type": kind });
        if let Some((lo, hi)) = bounds {
            a["min"] = json!(lo.to_array());
            a["max"] = json!(hi.to_array());
        }
        self.accessors.push(a);
        json!(self.accessors.len() - 1)
    }

    /// Writes `scene.gltf` and `scene.bin` into `dir`: the meshes added, the scene's materials
    /// with `textures` (the bake's, in scene order) and its cameras.
    pub fn write(mut self, scene: &Scene, textures: &[TextureBake], dir: &Path) -> Result<()> {
        let mut extensions = BTreeSet::new();
        let mut images: Vec<Value> = textures
            .iter()
            .map(|t| json!({ "uri": t.path, "name": t.name }))
            .collect();
        let mut materials: Vec<Value> = scene
            .materials
            .iter()
            .map(|m| material(m, scene, &mut extensions))
            .collect();
        // A normal-mapped mesh's material: the scene's, wired in place when the mesh is its only
        // user and reads one map, else a copy per map it reads (a tile's own, in its window).
        let users = |material: usize| {
            let primitives = self.meshes.iter().flat_map(|m| m["primitives"].as_array());
            let uses = |p: &&Value| p["material"] == json!(material);
            primitives.flatten().filter(uses).count()
        };
        let sole: Vec<bool> = (self.normal_mapped.iter())
            .map(|m| users(m.material) == 1)
            .collect();
        // The scene's textures repeat; a terrain's map clamps at its edge (a window's edge is
        // the map's there, or past the last texel the tile's triangles read).
        let repeating = images.len();
        for (mapped, sole) in self.normal_mapped.iter().zip(sole) {
            let mut distinct: Vec<&PrimitiveMap> = Vec::new();
            for map in &mapped.maps {
                if !distinct.contains(&map) {
                    distinct.push(map);
                }
            }
            let base = mapped.material;
            let object = self.meshes[mapped.mesh]["name"]
                .as_str()
                .unwrap_or_default()
                .to_string();
            for map in &distinct {
                let wired = normal_texture(images.len(), map, &mut extensions);
                images.push(json!({ "uri": map.path }));
                if sole && distinct.len() == 1 {
                    materials[base]["normalTexture"] = wired;
                    continue;
                }
                let mut own = materials[base].clone();
                own["name"] = json!(match map.window {
                    Some((_, [x, y])) if distinct.len() > 1 => {
                        format!("{} ({object}, tile {x}-{y})", scene.materials[base].name)
                    }
                    _ => format!("{} ({object})", scene.materials[base].name),
                });
                own["normalTexture"] = wired;
                let primitives = self.meshes[mapped.mesh]["primitives"].as_array_mut();
                for (p, _) in (primitives.into_iter().flatten())
                    .zip(&mapped.maps)
                    .filter(|(_, m)| m == map)
                {
                    p["material"] = json!(materials.len());
                }
                materials.push(own);
            }
        }
        let texture_refs: Vec<Value> = (0..images.len())
            .map(|i| json!({ "source": i, "sampler": usize::from(i >= repeating) }))
            .collect();
        let aspect = scene.render.width as f32 / scene.render.height as f32;
        let mut cameras = Vec::new();
        for (camera, name) in scene.cameras.iter().zip(&scene.camera_names) {
            cameras.push(
                json!({ "name": name, "type": "perspective", "perspective": {
                "yfov": camera.fov_y_deg.to_radians(), "aspectRatio": aspect,
                "znear": camera.near, "zfar": camera.far } }),
            );
            // The camera looks down its node's -Z with +Y up: the inverse of the view matrix.
            // (As translation and rotation: a matrix from a look-at inverse is not exactly
            // decomposable, which the validator flags.)
            let world = glam::camera::rh::view::look_at_mat4(camera.eye, camera.target, camera.up)
                .inverse();
            let rotation = glam::Quat::from_mat4(&world).normalize();
            self.nodes
                .push(json!({ "name": name, "camera": cameras.len() - 1,
                                    "translation": camera.eye.to_array(),
                                    "rotation": rotation.to_array() }));
        }
        // The tiles' buffers, then `scene.bin` when any mesh is in it (glTF refuses an empty
        // buffer).
        let mut buffers: Vec<Value> = (self.tile_buffers.iter())
            .map(|(uri, length)| json!({ "uri": uri, "byteLength": length }))
            .collect();
        if !self.bin.is_empty() {
            buffers.push(json!({ "uri": BIN_FILE, "byteLength": self.bin.len() }));
        }
        let scene_bin = self.tile_buffers.len();
        let views: Vec<Value> = (self.views.into_iter())
            .map(|(buffer, mut view)| {
                view["buffer"] = json!(buffer.unwrap_or(scene_bin));
                view
            })
            .collect();
        let mut gltf = json!({
            "asset": { "version": "2.0", "generator": concat!("lodplan ", env!("CARGO_PKG_VERSION")) },
            "scene": 0,
            "scenes": [{ "nodes": (0..self.nodes.len()).collect::<Vec<_>>() }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": materials,
            "accessors": self.accessors,
            "bufferViews": views,
            "buffers": buffers,
            "samplers": [
                { "wrapS": REPEAT, "wrapT": REPEAT },
                { "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE }
            ],
        });
        if !images.is_empty() {
            gltf["images"] = json!(images);
            gltf["textures"] = json!(texture_refs);
        }
        if !cameras.is_empty() {
            gltf["cameras"] = json!(cameras);
        }
        if !extensions.is_empty() {
            gltf["extensionsUsed"] = json!(extensions);
        }
        let mut files = vec![(GLTF_FILE, serde_json::to_vec_pretty(&gltf)?)];
        if !self.bin.is_empty() {
            files.push((BIN_FILE, self.bin));
        }
        for (name, bytes) in files {
            let path = dir.join(name);
            std::fs::write(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }
}

/// The `normalTexture` of a terrain's map, texture `index`: a tile's window of it reached
/// through `KHR_texture_transform` from the terrain's UVs.
fn normal_texture(index: usize, map: &PrimitiveMap, extensions: &mut BTreeSet<&str>) -> Value {
    let mut info = json!({ "index": index });
    if let Some((window, _)) = map.window.filter(|(w, _)| !w.is_whole()) {
        let (offset, scale) = window.texture_transform();
        info["extensions"] =
            json!({ "KHR_texture_transform": { "offset": offset, "scale": scale } });
        extensions.insert("KHR_texture_transform");
    }
    info
}

/// A scene material as a glTF one: its shading factors as it came (`scene::Shading`), slots by
/// usage (base colour, normal, metallic-roughness, occlusion, emission), `uv_transform` as
/// `KHR_texture_transform` on each, transmission and IOR as their extensions. A mirror is also
/// marked in `extras.lodplan.mirror`, so planning the baked scene finds it whatever its
/// factors. Slots glTF has no place for (bump, roughness, opacity and the other single-channel
/// data maps) are listed in `extras.lodplan.maps` by slot name.
fn material(m: &Material, scene: &Scene, extensions: &mut BTreeSet<&'static str>) -> Value {
    let transform = khr_texture_transform(m.uv_transform);
    let info = |texture: usize, extensions: &mut BTreeSet<&'static str>| {
        let mut i = json!({ "index": texture });
        if let Some(t) = &transform {
            i["extensions"] = json!({ "KHR_texture_transform": t });
            extensions.insert("KHR_texture_transform");
        }
        i
    };
    let s = &m.shading;
    let mut pbr = json!({
        "baseColorFactor": s.base_color,
        "metallicFactor": s.metallic,
        "roughnessFactor": s.roughness,
    });
    let mut out = json!({ "name": m.name });
    let mut other = Map::new();
    for (slot, &texture) in &m.slots {
        match scene.textures[texture].usage {
            TextureUsage::Diffuse => pbr["baseColorTexture"] = info(texture, extensions),
            TextureUsage::Normal => {
                out["normalTexture"] = info(texture, extensions);
                out["normalTexture"]["scale"] = json!(s.normal_scale);
            }
            TextureUsage::Emission => out["emissiveTexture"] = info(texture, extensions),
            TextureUsage::Packed if slot == "occlusion" => {
                out["occlusionTexture"] = info(texture, extensions);
                out["occlusionTexture"]["strength"] = json!(s.occlusion_strength);
            }
            TextureUsage::Packed => {
                pbr["metallicRoughnessTexture"] = info(texture, extensions);
            }
            _ => {
                other.insert(slot.clone(), json!(texture));
            }
        }
    }
    out["pbrMetallicRoughness"] = pbr;
    out["emissiveFactor"] = json!(s.emissive);
    match s.alpha {
        AlphaMode::Opaque => {}
        AlphaMode::Mask { cutoff } => {
            out["alphaMode"] = json!("MASK");
            out["alphaCutoff"] = json!(cutoff);
        }
        AlphaMode::Blend => out["alphaMode"] = json!("BLEND"),
    }
    if s.double_sided {
        out["doubleSided"] = json!(true);
    }
    let mut material_extensions = Map::new();
    let mut extend = |name: &'static str, value: Value| {
        extensions.insert(name);
        material_extensions.insert(name.into(), value);
    };
    if s.transmission > 0.0 {
        extend(
            "KHR_materials_transmission",
            json!({ "transmissionFactor": s.transmission }),
        );
    }
    if s.ior != DEFAULT_IOR {
        extend("KHR_materials_ior", json!({ "ior": s.ior }));
    }
    if s.emissive_strength != 1.0 {
        extend(
            "KHR_materials_emissive_strength",
            json!({ "emissiveStrength": s.emissive_strength }),
        );
    }
    if !material_extensions.is_empty() {
        out["extensions"] = Value::Object(material_extensions);
    }
    let mut lodplan = Map::new();
    if m.reflective {
        lodplan.insert("mirror".into(), json!(true));
    }
    if !other.is_empty() {
        lodplan.insert("maps".into(), Value::Object(other));
    }
    if !lodplan.is_empty() {
        out["extras"] = json!({ "lodplan": lodplan });
    }
    out
}

/// `uv_transform` as `KHR_texture_transform` on glTF's v-down UVs (`None` for the identity):
/// the inverse of [`crate::scene`]'s reading, `offset = (ou - sy sin r, 1 - ov - sy cos r)`.
fn khr_texture_transform(t: UvTransform) -> Option<Value> {
    if t == UvTransform::default() {
        return None;
    }
    let r = t.rotation_deg.to_radians();
    let [sx, sy] = t.scale;
    let [ou, ov] = t.offset;
    Some(json!({
        "offset": [ou - sy * r.sin(), 1.0 - ov - sy * r.cos()],
        "rotation": r,
        "scale": [sx, sy],
    }))
}
