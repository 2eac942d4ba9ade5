//! Texture files: colour as 8-bit sRGB, normal maps as 8-bit linear RGB, scalar data as 16-bit
//! linear grayscale, all PNG.

use super::TextureUsage;
use anyhow::{Context, Result};
use glam::Vec3;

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
    let quantize = |v: f32, max: f32| (v.clamp(0.0, 1.0) * max).round();
    let rgb_data = matches!(usage, TextureUsage::Normal | TextureUsage::Packed);
    let image: image::DynamicImage = if is_colour(usage) || rgb_data {
        let encode = |c: f32| if rgb_data { c } else { linear_to_srgb(c) };
        let raw = texels
            .iter()
            .flat_map(|t| t.to_array().map(|c| quantize(encode(c), 255.0) as u8))
            .collect();
        image::RgbImage::from_raw(width, height, raw)
            .context("texel count does not match the size")?
            .into()
    } else {
        let raw = texels
            .iter()
            .map(|t| quantize(t.x, 65535.0) as u16)
            .collect();
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(width, height, raw)
            .context("texel count does not match the size")?
            .into()
    };
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .context("cannot encode PNG")?;
    Ok(bytes)
}
