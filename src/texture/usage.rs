//! What a texture feeds: decides how it is stored, encoded and filtered.

use serde::{Deserialize, Serialize};

/// What a texture feeds; decides its storage format and its default level bias.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureUsage {
    /// Base colour (sRGB).
    Diffuse,
    /// Specular colour (sRGB).
    Specular,
    /// Emitted colour (sRGB).
    Emission,
    /// Opacity (linear, one channel).
    Opacity,
    /// Normal map (linear RGB).
    Normal,
    /// Bump height (linear, one channel).
    Bump,
    /// Roughness (linear, one channel).
    Roughness,
    /// Metallic (linear, one channel).
    Metallic,
    /// Displacement height (linear, one channel).
    Displacement,
    /// Data packed in the RGB channels, kept as stored (linear, 8 bits each): glTF's
    /// metallic-roughness (G roughness, B metallic) and occlusion (R) maps, often one image.
    Packed,
}

impl TextureUsage {
    /// Bytes per texel of the baked texture, uncompressed and without a mip chain: colour and
    /// normal maps as RGBA8, scalar data as 16-bit single channel.
    pub fn bytes_per_texel(self) -> u64 {
        match self {
            _ if self.is_scalar() => 2,
            _ => 4,
        }
    }

    /// Bytes of a `[width, height]` texture of this usage, at [`Self::bytes_per_texel`]: what
    /// the plan, the bake and the budget count.
    pub fn bytes_at(self, [width, height]: [u32; 2]) -> u64 {
        u64::from(width) * u64::from(height) * self.bytes_per_texel()
    }

    /// Whether it holds one scalar per texel (stored as one 16-bit or float channel) rather
    /// than an RGB triple.
    pub fn is_scalar(self) -> bool {
        matches!(
            self,
            Self::Opacity | Self::Bump | Self::Roughness | Self::Metallic | Self::Displacement
        )
    }

    /// Default bias in mip levels (positive: finer). Bump and normal maps feed derivatives of
    /// shading, which alias earlier than colour, so they get one level more by default.
    pub fn default_bias(self) -> i32 {
        match self {
            Self::Normal | Self::Bump => 1,
            _ => 0,
        }
    }
}
