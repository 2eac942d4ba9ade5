//! What a renderer needs of a material beyond its textures. lodplan plans textures, not
//! shading, so these factors are carried from the input to the baked glTF unchanged: a glTF
//! material keeps its own, a scene file's material gets lodplan's defaults for its flags.

use crate::texture::TextureUsage;

/// glTF's index of refraction where `KHR_materials_ior` is absent.
pub const DEFAULT_IOR: f32 = 1.5;

/// How a material's alpha is used (glTF's `alphaMode`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored.
    Opaque,
    /// Cut out where alpha is below `cutoff`: planned as opaque (what is left is a surface).
    Mask {
        /// glTF's `alphaCutoff`.
        cutoff: f32,
    },
    /// Blended over what lies behind: planned as glass (the transparent pass).
    Blend,
}

/// A material's shading factors (glTF's metallic-roughness model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shading {
    /// Multiplies the base colour texture (linear RGBA).
    pub base_color: [f32; 4],
    /// Multiplies the metallic channel (B) of a metallic-roughness texture.
    pub metallic: f32,
    /// Multiplies its roughness channel (G).
    pub roughness: f32,
    /// Multiplies the emissive texture (linear RGB).
    pub emissive: [f32; 3],
    /// `KHR_materials_emissive_strength` (1 when absent).
    pub emissive_strength: f32,
    /// `KHR_materials_transmission`'s factor (0 when absent).
    pub transmission: f32,
    /// `KHR_materials_ior` (1.5 when absent).
    pub ior: f32,
    /// How alpha is used.
    pub alpha: AlphaMode,
    /// Whether back faces are shaded.
    pub double_sided: bool,
    /// The normal texture's `scale`.
    pub normal_scale: f32,
    /// The occlusion texture's `strength`.
    pub occlusion_strength: f32,
}

impl Shading {
    /// glTF's default material (the specification's, for a primitive without one): white,
    /// metal 1, roughness 1, opaque, no emission.
    pub const GLTF_DEFAULT: Self = Shading {
        base_color: [1.0; 4],
        metallic: 1.0,
        roughness: 1.0,
        emissive: [0.0; 3],
        emissive_strength: 1.0,
        transmission: 0.0,
        ior: DEFAULT_IOR,
        alpha: AlphaMode::Opaque,
        double_sided: false,
        normal_scale: 1.0,
        occlusion_strength: 1.0,
    };

    /// A scene file's material: white, dielectric, roughness 0.5 (glTF's defaults where they
    /// make sense, and a neutral surface where they would not: glTF's default roughness 1 on a
    /// metal of 1); glass transmits fully; a mirror is polished metal; a metallic-roughness
    /// texture is taken as it is (factors 1); an emissive texture shines (factor 1).
    pub fn of_scene_material<'a>(
        transparent: bool,
        reflective: bool,
        slots: impl IntoIterator<Item = (&'a str, TextureUsage)>,
    ) -> Self {
        let mut shading = Shading {
            metallic: 0.0,
            roughness: 0.5,
            transmission: if transparent { 1.0 } else { 0.0 },
            ..Self::GLTF_DEFAULT
        };
        for (slot, usage) in slots {
            match usage {
                TextureUsage::Emission => shading.emissive = [1.0; 3],
                TextureUsage::Packed if slot != "occlusion" => {
                    shading.metallic = 1.0;
                    shading.roughness = 1.0;
                }
                _ => {}
            }
        }
        if reflective {
            shading.metallic = 1.0;
            shading.roughness = 0.0;
        }
        shading
    }
}
