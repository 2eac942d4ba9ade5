//! glTF materials into lodplan's: each texture slot a usage, one UV set and one UV transform
//! per material, glass and mirrors from the material's own flags.

use super::super::format::UvTransform;
use super::super::{
    AlphaMode, Material, Shading, Texture, TextureSource, TextureUsage, DEFAULT_IOR,
};
use crate::texture::ImageOrigin;
use anyhow::{bail, Context, Result};
use base64::Engine;
use gltf::texture::Info;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// Roughness below which a fully metallic material (metallic factor 1) is planned as a mirror
/// (its reflections are sharp enough to show texture detail of what it reflects).
pub const MIRROR_ROUGHNESS: f32 = 0.05;

/// A material and the glTF UV set (`TEXCOORD_n`) its textures read.
pub(super) struct ImportedMaterial {
    pub material: Material,
    pub uv_set: u32,
}

/// One slot of a glTF material: lodplan's slot name, the usage, and the texture reference.
struct Slot<'a> {
    name: &'static str,
    usage: TextureUsage,
    texture: gltf::Texture<'a>,
    tex_coord: u32,
    transform: UvTransform,
}

/// Every material of the file in its order, then an untextured one for primitives without a
/// material; and the textures they use.
pub(super) fn import(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    folder: &Path,
    object: &str,
    file_label: &str,
) -> Result<(Vec<Texture>, Vec<ImportedMaterial>)> {
    let mut textures = Vec::new();
    let mut texture_index: BTreeMap<(usize, TextureUsage), usize> = BTreeMap::new();
    let mut materials = Vec::new();
    for material in document.materials() {
        let label = match material.name() {
            Some(n) => format!("material {} {n:?}", material.index().unwrap_or(0)),
            None => format!("material {}", material.index().unwrap_or(0)),
        };
        let imported = import_material(&material, object, &label, |slot| {
            let image = slot.texture.source();
            let key = (image.index(), slot.usage);
            if let Some(&i) = texture_index.get(&key) {
                return Ok(i);
            }
            let origin = image_origin(&image, buffers, folder, file_label)?;
            let (width, height) = origin.dimensions()?;
            let stem = image_stem(&image);
            // The same image in another usage, or another image of the same name: suffixed.
            let mut name = format!("{object}/{stem}");
            if textures.iter().any(|t: &Texture| t.name == name) {
                name = format!("{object}/{stem}.{}", usage_name(slot.usage));
            }
            if textures.iter().any(|t: &Texture| t.name == name) {
                name = format!("{name}~{}", image.index());
            }
            textures.push(Texture {
                name,
                usage: slot.usage,
                source: TextureSource::Image {
                    origin,
                    width,
                    height,
                },
            });
            texture_index.insert(key, textures.len() - 1);
            Ok(textures.len() - 1)
        })
        .with_context(|| label.clone())?;
        let mut imported = imported;
        // glTF does not ask names to be unique; lodplan's scenes do.
        if materials
            .iter()
            .any(|m: &ImportedMaterial| m.material.name == imported.material.name)
        {
            imported.material.name = format!("{}~{}", imported.material.name, materials.len());
        }
        materials.push(imported);
    }
    materials.push(ImportedMaterial {
        material: Material {
            name: format!("{object}/default"),
            slots: BTreeMap::new(),
            uv_transform: UvTransform::default(),
            transparent: false,
            reflective: false,
            shading: Shading::GLTF_DEFAULT,
        },
        uv_set: 0,
    });
    Ok((textures, materials))
}

fn import_material(
    material: &gltf::Material,
    object: &str,
    label: &str,
    mut texture_of: impl FnMut(&Slot) -> Result<usize>,
) -> Result<ImportedMaterial> {
    let pbr = material.pbr_metallic_roughness();
    fn info<'a>(
        name: &'static str,
        usage: TextureUsage,
        info: Option<Info<'a>>,
    ) -> Option<Slot<'a>> {
        info.map(|i| Slot {
            name,
            usage,
            tex_coord: i.tex_coord(),
            transform: uv_transform(i.texture_transform().as_ref()),
            texture: i.texture(),
        })
    }
    // The gltf crate hands out these two slots' transforms only as JSON.
    fn json_slot<'a>(
        (name, usage): (&'static str, TextureUsage),
        texture: gltf::Texture<'a>,
        tex_coord: u32,
        khr: Option<&serde_json::Value>,
    ) -> Result<Slot<'a>> {
        Ok(Slot {
            name,
            usage,
            tex_coord,
            transform: json_uv_transform(khr).with_context(|| format!("slot {name}"))?,
            texture,
        })
    }
    const KHR: &str = "KHR_texture_transform";
    let (normal, occlusion) = (
        ("normal", TextureUsage::Normal),
        ("occlusion", TextureUsage::Packed),
    );
    let normal = (material.normal_texture())
        .map(|t| json_slot(normal, t.texture(), t.tex_coord(), t.extension_value(KHR)))
        .transpose()?;
    let occlusion = (material.occlusion_texture())
        .map(|t| {
            json_slot(
                occlusion,
                t.texture(),
                t.tex_coord(),
                t.extension_value(KHR),
            )
        })
        .transpose()?;
    let slots: Vec<Slot> = [
        info(
            "base_color",
            TextureUsage::Diffuse,
            pbr.base_color_texture(),
        ),
        info(
            "metallic_roughness",
            TextureUsage::Packed,
            pbr.metallic_roughness_texture(),
        ),
        info(
            "emissive",
            TextureUsage::Emission,
            material.emissive_texture(),
        ),
        normal,
        occlusion,
    ]
    .into_iter()
    .flatten()
    .collect();
    // lodplan measures one UV set per object and applies one transform per material.
    let uv_set = slots.first().map_or(0, |s| s.tex_coord);
    let transform = slots
        .first()
        .map_or(UvTransform::default(), |s| s.transform);
    for s in &slots {
        if s.tex_coord != uv_set {
            bail!(
                "slot {} reads TEXCOORD_{} and slot {} TEXCOORD_{uv_set}: lodplan plans one UV set per material",
                s.name, s.tex_coord, slots[0].name
            );
        }
        if s.transform != transform {
            bail!(
                "slots {} and {} have different KHR_texture_transform: lodplan applies one UV transform per material",
                slots[0].name, s.name
            );
        }
    }
    let mut slot_textures = BTreeMap::new();
    for s in &slots {
        let texture = texture_of(s).with_context(|| format!("slot {}", s.name))?;
        slot_textures.insert(s.name.to_string(), texture);
    }
    let shading = shading(material);
    let transparent = shading.alpha == AlphaMode::Blend || shading.transmission > 0.0;
    let marked_mirror = material
        .extras()
        .as_ref()
        .and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
        .and_then(|v| v.pointer("/lodplan/mirror").and_then(|m| m.as_bool()));
    let polished = pbr.metallic_factor() >= 1.0 && pbr.roughness_factor() < MIRROR_ROUGHNESS;
    let name = match material.name() {
        Some(n) => format!("{object}/{n}"),
        None => format!("{object}/{label}"),
    };
    Ok(ImportedMaterial {
        material: Material {
            name,
            slots: slot_textures,
            uv_transform: transform,
            transparent,
            reflective: marked_mirror.unwrap_or(polished),
            shading,
        },
        uv_set,
    })
}

/// The material's factors as the file gives them (the specification's defaults where absent).
fn shading(material: &gltf::Material) -> Shading {
    let pbr = material.pbr_metallic_roughness();
    Shading {
        base_color: pbr.base_color_factor(),
        metallic: pbr.metallic_factor(),
        roughness: pbr.roughness_factor(),
        emissive: material.emissive_factor(),
        emissive_strength: material.emissive_strength().unwrap_or(1.0),
        transmission: material
            .transmission()
            .map_or(0.0, |t| t.transmission_factor()),
        ior: material.ior().unwrap_or(DEFAULT_IOR),
        alpha: match material.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                cutoff: material.alpha_cutoff().unwrap_or(0.5),
            },
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        },
        double_sided: material.double_sided(),
        normal_scale: material.normal_texture().map_or(1.0, |t| t.scale()),
        occlusion_strength: material.occlusion_texture().map_or(1.0, |t| t.strength()),
    }
}

/// `KHR_texture_transform` (`uv' = T R S uv` in glTF's v-down UVs, rotation counter-clockwise
/// by `rotation` radians as the specification's matrix `[[cos, sin], [-sin, cos]]` writes it)
/// in lodplan's v-up UVs: conjugating by the flip `F(u, v) = (u, 1 - v)` turns the rotation's
/// sign around and moves the offset, giving `R(rotation) S uv + (ox + sy sin r, 1 - oy - sy cos r)`
/// (tested against the flip applied to points).
pub fn uv_transform(t: Option<&gltf::texture::TextureTransform>) -> UvTransform {
    t.map_or(UvTransform::default(), |t| {
        from_khr(t.offset(), t.rotation(), t.scale())
    })
}

/// [`uv_transform`] of a `KHR_texture_transform` the gltf crate gives only as JSON (on a
/// normal or occlusion texture); refuses one that is not numbers, or not finite.
pub fn json_uv_transform(value: Option<&serde_json::Value>) -> Result<UvTransform> {
    #[derive(serde::Deserialize)]
    struct Khr {
        #[serde(default)]
        offset: [f32; 2],
        #[serde(default)]
        rotation: f32,
        #[serde(default = "unit_scale")]
        scale: [f32; 2],
    }
    fn unit_scale() -> [f32; 2] {
        [1.0, 1.0]
    }
    let Some(value) = value else {
        return Ok(UvTransform::default());
    };
    let t: Khr = serde_json::from_value(value.clone())
        .context("KHR_texture_transform: offset, rotation and scale must be numbers")?;
    let numbers = [t.offset[0], t.offset[1], t.rotation, t.scale[0], t.scale[1]];
    if numbers.iter().any(|x| !x.is_finite()) {
        bail!("KHR_texture_transform holds a number that is not finite");
    }
    Ok(from_khr(t.offset, t.rotation, t.scale))
}

fn from_khr([ox, oy]: [f32; 2], r: f32, [sx, sy]: [f32; 2]) -> UvTransform {
    UvTransform {
        scale: [sx, sy],
        rotation_deg: r.to_degrees(),
        offset: [ox + sy * r.sin(), 1.0 - oy - sy * r.cos()],
    }
}

/// Where image `image`'s bytes are: a file beside the glTF, a `data:` URI, or a buffer view.
fn image_origin(
    image: &gltf::Image,
    buffers: &[gltf::buffer::Data],
    folder: &Path,
    file_label: &str,
) -> Result<ImageOrigin> {
    let label = match image.name() {
        Some(n) => format!("{file_label} image {} {n:?}", image.index()),
        None => format!("{file_label} image {}", image.index()),
    };
    match image.source() {
        gltf::image::Source::Uri { uri, .. } => {
            if let Some(data) = uri.strip_prefix("data:") {
                let (_, encoded) = data
                    .split_once(";base64,")
                    .with_context(|| format!("{label}: a data URI that is not base64"))?;
                let bytes = base64::engine::general_purpose::STANDARD
                    .decode(encoded)
                    .with_context(|| format!("{label}: its base64 does not decode"))?;
                Ok(ImageOrigin::Embedded {
                    bytes: bytes.into(),
                    label,
                })
            } else {
                let decoded = percent_decode(uri);
                let path = folder.join(&decoded);
                if !path.is_file() {
                    bail!("{label}: file {} does not exist", path.display());
                }
                Ok(ImageOrigin::File(path))
            }
        }
        gltf::image::Source::View { view, .. } => {
            let data = &buffers[view.buffer().index()];
            let range = view.offset()..view.offset() + view.length();
            let bytes = data.get(range).with_context(|| {
                format!(
                    "{label}: buffer view {} lies outside its buffer",
                    view.index()
                )
            })?;
            Ok(ImageOrigin::Embedded {
                bytes: Arc::from(bytes),
                label,
            })
        }
    }
}

/// A URI's `%XX` escapes decoded (glTF URIs are URI-encoded: `my%20image.png`).
pub(super) fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (
            bytes[i],
            bytes.get(i + 1).and_then(|&b| hex(b)),
            bytes.get(i + 2).and_then(|&b| hex(b)),
        ) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A short name for an image: its name, else its file stem, else `image N`.
fn image_stem(image: &gltf::Image) -> String {
    let from_uri = match image.source() {
        gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => Path::new(uri)
            .file_stem()
            .map(|s| percent_decode(&s.to_string_lossy())),
        _ => None,
    };
    image
        .name()
        .map(|n| {
            Path::new(n)
                .file_stem()
                .map_or(n.to_string(), |s| s.to_string_lossy().into_owned())
        })
        .or(from_uri)
        .unwrap_or_else(|| format!("image {}", image.index()))
}

fn usage_name(usage: TextureUsage) -> String {
    serde_json::to_value(usage)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}
