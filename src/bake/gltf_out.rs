//! The bake as a glTF 2.0 scene a renderer loads with no wiring (`scene.gltf` + `scene.bin`):
//! every mesh in world space and every terrain's planned mesh (positions, normals, UVs), the
//! materials with their baked textures, the cameras. UVs go back to glTF's v-down convention and
//! `uv_transform` back to `KHR_texture_transform` (the inverse of `scene::from_gltf`'s reading).
//!
//! Written as JSON by hand (serde_json values): the file is small and flat, and the typed
//! `gltf-json` structs would add more ceremony than checking (the Khronos validator is the
//! referee, in the tests).

use super::{NormalMapBake, TextureBake};
use crate::scene::{AlphaMode, Material, Scene, TextureUsage, UvTransform, DEFAULT_IOR};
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

/// A glTF scene being assembled: one binary buffer, and the JSON arrays that point into it.
#[derive(Default)]
pub(super) struct GltfScene {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    /// (mesh, its material, its tangent-space normal map's path): the map is wired into the
    /// material, or into a copy of it when other meshes share it.
    normal_mapped: Vec<(usize, usize, String)>,
}

/// One object's mesh for [`GltfScene::add_mesh`]: world-space vertices and lodplan's UVs.
pub(super) struct MeshData<'a> {
    pub name: &'a str,
    pub material: usize,
    pub positions: &'a [Vec3],
    /// Unit length.
    pub normals: &'a [Vec3],
    /// glTF's `TANGENT` (xyz unit, w the handedness), where a normal map needs them.
    pub tangents: Option<&'a [Vec4]>,
    pub uvs: Option<&'a [Vec2]>,
    pub triangles: &'a [[u32; 3]],
    /// A terrain's normal map: its tangent-space file is wired as the `normalTexture` (the
    /// normals and tangents are its frame), its object-space file named in the node's
    /// `extras.lodplan` for renderers that take object-space maps.
    pub normal_map: Option<&'a NormalMapBake>,
}

impl GltfScene {
    /// Appends `mesh` as a node of its own.
    pub fn add_mesh(&mut self, mesh: MeshData) {
        let (lo, hi) = mesh.positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let count = mesh.positions.len();
        let mut attributes = Map::new();
        let position = self.push(bytemuck::cast_slice(mesh.positions), ARRAY_BUFFER);
        attributes.insert(
            "POSITION".into(),
            self.accessor(position, count, "VEC3", FLOAT, Some((lo, hi))),
        );
        let normal = self.push(bytemuck::cast_slice(mesh.normals), ARRAY_BUFFER);
        attributes.insert(
            "NORMAL".into(),
            self.accessor(normal, count, "VEC3", FLOAT, None),
        );
        if let Some(tangents) = mesh.tangents {
            let tangent = self.push(bytemuck::cast_slice(tangents), ARRAY_BUFFER);
            attributes.insert(
                "TANGENT".into(),
                self.accessor(tangent, count, "VEC4", FLOAT, None),
            );
        }
        if let Some(uvs) = mesh.uvs {
            let flipped: Vec<Vec2> = uvs.iter().map(|t| Vec2::new(t.x, 1.0 - t.y)).collect();
            let uv = self.push(bytemuck::cast_slice(&flipped), ARRAY_BUFFER);
            attributes.insert(
                "TEXCOORD_0".into(),
                self.accessor(uv, count, "VEC2", FLOAT, None),
            );
        }
        let indices = self.push(bytemuck::cast_slice(mesh.triangles), ELEMENT_ARRAY_BUFFER);
        let indices = self.accessor(
            indices,
            3 * mesh.triangles.len(),
            "SCALAR",
            UNSIGNED_INT,
            None,
        );
        self.meshes.push(json!({
            "name": mesh.name,
            "primitives": [{ "attributes": attributes, "indices": indices, "material": mesh.material }],
        }));
        let index = self.meshes.len() - 1;
        let mut node = json!({ "name": mesh.name, "mesh": index });
        if let Some(map) = mesh.normal_map {
            node["extras"] = json!({ "lodplan": { "object_space_normal_map": map.path } });
            self.normal_mapped
                .push((index, mesh.material, map.tangent_path.clone()));
        }
        self.nodes.push(node);
    }

    /// Appends `bytes` as a buffer view (4-byte aligned) and returns its index.
    fn push(&mut self, bytes: &[u8], target: u32) -> usize {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        self.views.push(json!({
            "buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target
        }));
        self.views.len() - 1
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
        // user, else a copy of its own.
        let users = |material: usize| {
            let uses = |m: &&Value| m["primitives"][0]["material"] == json!(material);
            self.meshes.iter().filter(uses).count()
        };
        let sole: Vec<bool> = (self.normal_mapped.iter())
            .map(|&(_, base, _)| users(base) == 1)
            .collect();
        for ((mesh, base, path), sole) in self.normal_mapped.iter().zip(sole) {
            let wired = json!({ "index": images.len() });
            images.push(json!({ "uri": path }));
            if sole {
                materials[*base]["normalTexture"] = wired;
                continue;
            }
            let mut own = materials[*base].clone();
            let object = self.meshes[*mesh]["name"].as_str().unwrap_or_default();
            own["name"] = json!(format!("{} ({object})", scene.materials[*base].name));
            own["normalTexture"] = wired;
            self.meshes[*mesh]["primitives"][0]["material"] = json!(materials.len());
            materials.push(own);
        }
        let texture_refs: Vec<Value> = (0..images.len())
            .map(|i| json!({ "source": i, "sampler": 0 }))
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
        let mut gltf = json!({
            "asset": { "version": "2.0", "generator": concat!("lodplan ", env!("CARGO_PKG_VERSION")) },
            "scene": 0,
            "scenes": [{ "nodes": (0..self.nodes.len()).collect::<Vec<_>>() }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{ "uri": BIN_FILE, "byteLength": self.bin.len() }],
            "samplers": [{ "wrapS": 10497, "wrapT": 10497 }],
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
        for (name, bytes) in [
            (BIN_FILE, self.bin),
            (GLTF_FILE, serde_json::to_vec_pretty(&gltf)?),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }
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
