//! Texture files: colour as 8-bit sRGB, normal and packed maps as 8-bit linear RGB (PNG or
//! JPEG), scalar data as 16-bit linear grayscale PNG or 32-bit float EXR.

use super::TextureUsage;
use anyhow::{Context, Result};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// The file format of a baked texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TextureFormat {
    /// PNG: 8-bit RGB for colour, normal and packed maps, 16-bit grayscale for scalar data.
    Png,
    /// JPEG (quality 92) for colour, normal and packed maps; scalar data stays 16-bit PNG (JPEG
    /// holds 8 bits, which would band).
    Jpeg,
    /// 32-bit float EXR for scalar data maps (bump, roughness, displacement, ...); colour,
    /// normal and packed maps stay PNG (glTF and most renderers read those as 8-bit images).
    Exr,
}

impl TextureFormat {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Png => "png",
            Self::Jpeg => "jpg",
            Self::Exr => "exr",
        }
    }

    /// The format a texture of `usage` (with alpha or not) is written in when `self` is asked
    /// for: JPEG only holds the 8-bit maps without alpha, EXR only the scalar data maps; the
    /// rest falls back to PNG.
    pub fn for_texture(self, usage: TextureUsage, alpha: bool) -> Self {
        match self {
            Self::Jpeg if usage.is_scalar() || alpha => Self::Png,
            Self::Exr if !usage.is_scalar() => Self::Png,
            format => format,
        }
    }

    /// The family of an encoded image's format (JPEG, EXR, else PNG): what a resized image
    /// texture is written as unless the bake is told otherwise.
    pub fn family_of(format: Option<image::ImageFormat>) -> Self {
        match format {
            Some(image::ImageFormat::Jpeg) => Self::Jpeg,
            Some(image::ImageFormat::OpenExr) => Self::Exr,
            _ => Self::Png,
        }
    }
}

/// Whether a decoded image stores linear values: float images (EXR) do, 8- and 16-bit images
/// hold colour in sRGB.
pub fn stores_linear(image: &image::DynamicImage) -> bool {
    matches!(
        image,
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
    )
}

/// The file bytes of linear-RGB texels of `usage` (and their straight alpha, when they have it)
/// in `format` (see [`TextureFormat`]).
pub fn encode(
    usage: TextureUsage,
    format: TextureFormat,
    width: u32,
    height: u32,
    texels: &[Vec3],
    alpha: Option<&[f32]>,
) -> Result<Vec<u8>> {
    match format.for_texture(usage, alpha.is_some()) {
        TextureFormat::Png => png(usage, width, height, texels, alpha),
        TextureFormat::Jpeg => {
            let raw = rgb8(usage, texels);
            let mut bytes = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 92)
                .encode(&raw, width, height, image::ExtendedColorType::Rgb8)
                .context("cannot encode JPEG")?;
            Ok(bytes)
        }
        TextureFormat::Exr => {
            let raw: Vec<f32> = texels.iter().flat_map(|t| [t.x; 3]).collect();
            let image = image::Rgb32FImage::from_raw(width, height, raw)
                .context("texel count does not match the size")?;
            file_bytes(&image.into(), image::ImageFormat::OpenExr)
        }
    }
}

/// 8-bit RGB: colour sRGB-encoded, normal and packed maps as stored.
pub(super) fn rgb8(usage: TextureUsage, texels: &[Vec3]) -> Vec<u8> {
    let linear = matches!(usage, TextureUsage::Normal | TextureUsage::Packed);
    let encode = |c: f32| if linear { c } else { linear_to_srgb(c) };
    texels
        .iter()
        .flat_map(|t| {
            t.to_array()
                .map(|c| (encode(c).clamp(0.0, 1.0) * 255.0).round() as u8)
        })
        .collect()
}

/// 16-bit grayscale of scalar data (the red channel, clamped to [0, 1]).
pub(super) fn gray16(texels: &[Vec3]) -> Vec<u16> {
    (texels.iter())
        .map(|t| (t.x.clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect()
}

/// The sRGB transfer function (IEC 61966-2-1), linear to encoded.
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Encoded sRGB to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Whether a usage holds colour (sRGB-encoded on disk and resized in linear light).
pub fn is_colour(usage: TextureUsage) -> bool {
    matches!(
        usage,
        TextureUsage::Diffuse | TextureUsage::Specular | TextureUsage::Emission
    )
}

/// PNG bytes of linear-RGB texels in the format of `usage`.
pub fn encode_png(
    usage: TextureUsage,
    width: u32,
    height: u32,
    texels: &[Vec3],
) -> Result<Vec<u8>> {
    png(usage, width, height, texels, None)
}

/// [`encode_png`] with alpha: 8-bit RGBA for the RGB maps that have it.
fn png(
    usage: TextureUsage,
    width: u32,
    height: u32,
    texels: &[Vec3],
    alpha: Option<&[f32]>,
) -> Result<Vec<u8>> {
    let image: image::DynamicImage = if let (false, Some(alpha)) = (usage.is_scalar(), alpha) {
        let rgb = rgb8(usage, texels);
        let raw = rgb
            .chunks_exact(3)
            .zip(alpha)
            .flat_map(|(c, &a)| [c[0], c[1], c[2], (a.clamp(0.0, 1.0) * 255.0).round() as u8])
            .collect();
        image::RgbaImage::from_raw(width, height, raw)
            .context("texel count does not match the size")?
            .into()
    } else if !usage.is_scalar() {
        image::RgbImage::from_raw(width, height, rgb8(usage, texels))
            .context("texel count does not match the size")?
            .into()
    } else {
        let raw = gray16(texels);
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(width, height, raw)
            .context("texel count does not match the size")?
            .into()
    };
    file_bytes(&image, image::ImageFormat::Png)
}

/// `image` encoded in `format`, in memory.
fn file_bytes(image: &image::DynamicImage, format: image::ImageFormat) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut bytes), format)
        .with_context(|| format!("cannot encode {format:?}"))?;
    Ok(bytes)
}
