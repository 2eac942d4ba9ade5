//! glTF 2.0 scenes in (`.gltf` with its files, or `.glb`), through the pure-Rust `gltf` crate:
//! every mesh primitive instanced by a node of the default scene becomes an object in world
//! space, every material a material, every (image, usage) a texture, every perspective camera
//! a view (when asked). Images are not decoded here, only their headers read: the bake decodes
//! the ones it resizes.
//!
//! Conventions met: glTF's UV origin is the top-left corner (v down), lodplan's the bottom-left
//! (v up, like OBJ), so every UV becomes `(u, 1 - v)` and `KHR_texture_transform` is conjugated
//! by that flip ([`materials::uv_transform`]); a node whose matrix mirrors (negative
//! determinant) has its triangles' winding reversed, as the specification says.

mod cameras;
mod materials;

pub use materials::{
    json_uv_transform as gltf_json_uv_transform, uv_transform as gltf_uv_transform,
};
mod meshes;

use super::{Camera, Material, Texture, TriMesh};
use anyhow::{bail, Context, Result};
use glam::Mat4;
use std::path::Path;

/// The extensions lodplan reads (the first two) or may ignore without changing what a plan
/// needs (lights: the scene's own sun and sky light the shadow pass; the other material
/// extensions change shading, not where textures are sampled). A file requiring any other is
/// refused by name.
const UNDERSTOOD_EXTENSIONS: [&str; 5] = [
    "KHR_texture_transform",
    "KHR_materials_transmission",
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
];

/// What a glTF file adds to a scene; materials index `textures`, objects index `materials`.
pub(super) struct Imported {
    pub textures: Vec<Texture>,
    pub materials: Vec<Material>,
    /// Name, material, world-space mesh.
    pub objects: Vec<(String, usize, TriMesh)>,
    /// Views and their names (only when asked for).
    pub cameras: Vec<(Camera, String)>,
}

/// Reads the glTF at `path` as object `name`, moved by `transform`; its cameras too when
/// `with_cameras`. Errors name the file and the element (mesh, primitive, accessor, material,
/// texture, image).
pub(super) fn import(
    path: &Path,
    name: &str,
    transform: Mat4,
    with_cameras: bool,
) -> Result<Imported> {
    import_document(path, name, transform, with_cameras)
        .with_context(|| format!("glTF {}", path.display()))
}

fn import_document(
    path: &Path,
    name: &str,
    transform: Mat4,
    with_cameras: bool,
) -> Result<Imported> {
    let bytes = std::fs::read(path).context("cannot read the file")?;
    check_glb_length(&bytes)?;
    // Parsed without the crate's validation first, so that a required extension lodplan lacks
    // is refused by name (the crate would say only "Unsupported").
    let unchecked =
        gltf::Gltf::from_slice_without_validation(&bytes).context("not a glTF 2.0 file")?;
    if let Some(missing) = unchecked
        .extensions_required()
        .find(|e| !UNDERSTOOD_EXTENSIONS.contains(e))
    {
        bail!("requires extension {missing}, which lodplan does not read (compressed meshes: decompress them first, e.g. with `gltf-transform copy`)");
    }
    refuse_what_the_crate_trusts(unchecked.document.as_json())?;
    let gltf = gltf::Gltf::from_slice(&bytes).context("it breaks the glTF 2.0 rules")?;
    let folder = path.parent().unwrap_or(Path::new("."));
    for buffer in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            let path = folder.join(materials::percent_decode(uri));
            if !uri.starts_with("data:") && !path.is_file() {
                bail!(
                    "buffer {}: file {} does not exist",
                    buffer.index(),
                    path.display()
                );
            }
        }
    }
    let buffers = gltf::import_buffers(&gltf.document, Some(folder), gltf.blob.clone())
        .context("cannot load its buffers")?;
    let file_label = path
        .file_name()
        .map_or("glTF".into(), |f| f.to_string_lossy().into_owned());
    let (textures, materials) =
        materials::import(&gltf.document, &buffers, folder, name, &file_label)?;
    let objects = meshes::import(&gltf.document, &buffers, name, transform, &materials)?;
    let cameras = if with_cameras {
        cameras::import(&gltf.document, transform)?
    } else {
        Vec::new()
    };
    Ok(Imported {
        textures,
        materials: materials.into_iter().map(|m| m.material).collect(),
        objects,
        cameras,
    })
}

/// Refuses a .glb whose header's total length is shorter than the header itself or longer than
/// the file: the `gltf` crate (1.4) subtracts the header's 12 bytes from it unchecked (an
/// overflow panic in a debug build; found by fuzzing).
fn check_glb_length(bytes: &[u8]) -> Result<()> {
    let Some(header) = bytes.strip_prefix(b"glTF") else {
        return Ok(());
    };
    let length = (header.get(4..8)).map(|l| u32::from_le_bytes([l[0], l[1], l[2], l[3]]));
    match length {
        Some(length) if (12..=bytes.len() as u64).contains(&u64::from(length)) => Ok(()),
        Some(length) => bail!(
            "its .glb header says {length} bytes, the file has {} (and the header 12)",
            bytes.len()
        ),
        None => bail!("its .glb header is cut short ({} bytes)", bytes.len()),
    }
}

/// Refuses what the `gltf` crate (1.4) indexes or unwraps unchecked, and would panic on, found by
/// fuzzing: its validation reads each primitive's POSITION accessor before checking the index,
/// and an image's source assumes a `mimeType` beside a `bufferView` and a `uri` without one.
fn refuse_what_the_crate_trusts(root: &gltf::json::Root) -> Result<()> {
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let indices = (primitive.attributes.values()).chain(primitive.indices.as_ref());
            if let Some(bad) = indices.map(|i| i.value()).find(|&i| i >= accessors) {
                bail!(
                    "mesh {m} primitive {p}: accessor {bad} does not exist ({accessors} accessors)"
                );
            }
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        match (&image.buffer_view, &image.uri, &image.mime_type) {
            (Some(_), _, None) => bail!("image {i}: in a buffer view without a mimeType"),
            (None, None, _) => bail!("image {i}: neither a uri nor a bufferView"),
            _ => {}
        }
    }
    Ok(())
}

/// The scene of the default scene index, else the first; its nodes' world matrices visited
/// depth first, roots in order.
fn for_each_node(
    document: &gltf::Document,
    transform: Mat4,
    mut visit: impl FnMut(&gltf::Node, Mat4) -> Result<()>,
) -> Result<()> {
    let Some(scene) = document
        .default_scene()
        .or_else(|| document.scenes().next())
    else {
        return Ok(());
    };
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, transform)).collect();
    stack.reverse();
    let mut visits = 0;
    while let Some((node, parent)) = stack.pop() {
        // Nodes form a forest, so each is visited once; more visits than nodes is a cycle.
        visits += 1;
        if visits > document.nodes().len() {
            bail!(
                "{}: the node hierarchy has a cycle or a shared child",
                node_label(&node)
            );
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            bail!("node {}: its transform is not finite", node_label(&node));
        }
        visit(&node, world)?;
        let first_child = stack.len();
        stack.extend(node.children().map(|c| (c, world)));
        stack[first_child..].reverse();
    }
    Ok(())
}

/// `node 3 "Body"`, for errors.
fn node_label(node: &gltf::Node) -> String {
    match node.name() {
        Some(n) => format!("node {} {n:?}", node.index()),
        None => format!("node {}", node.index()),
    }
}
