//! Image textures resized to their planned size: in linear light for colour (sRGB decoded
//! first, encoded after), as stored for data maps; Lanczos3 per axis; never upscaled. An image
//! with alpha is resized premultiplied (colour times alpha, in linear light), so that colour
//! under transparent texels does not bleed into the visible ones, and divided back after.

use super::encode::{is_colour, srgb_to_linear, stores_linear};
use super::{ImageOrigin, TextureUsage};
use anyhow::{bail, Context, Result};
use fast_image_resize::{images::Image, FilterType, PixelType, ResizeAlg, ResizeOptions, Resizer};
use glam::Vec3;

/// A resized image: linear-RGB texels (row-major from the top row) and, for a colour, normal or
/// packed image that has an alpha channel, its alpha (straight, not premultiplied).
#[derive(Debug, Clone, PartialEq)]
pub struct Resized {
    /// Width as resized (the source's aspect kept where an axis was clamped).
    pub width: u32,
    /// Height as resized.
    pub height: u32,
    /// Linear RGB.
    pub texels: Vec<Vec3>,
    /// Alpha in [0, 1], when the source has it.
    pub alpha: Option<Vec<f32>>,
}

/// Decodes the image at `origin` and resizes it to at most `width x height` (each axis clamped
/// to the source's: never upscaled).
pub fn resize_image(
    origin: &ImageOrigin,
    usage: TextureUsage,
    width: u32,
    height: u32,
) -> Result<Resized> {
    let img = origin.decode()?;
    if width == 0 || height == 0 {
        bail!("cannot resize {origin} to {width}x{height}");
    }
    let (sw, sh) = (img.width(), img.height());
    let (w, h) = (width.min(sw), height.min(sh));
    let srgb = is_colour(usage) && !stores_linear(&img);
    let decode = |c: f32| if srgb { srgb_to_linear(c) } else { c };
    let with_alpha = img.color().has_alpha() && !usage.is_scalar();
    let (channels, source): (usize, Vec<f32>) = if with_alpha {
        let premultiplied = img
            .to_rgba32f()
            .into_raw()
            .chunks_exact(4)
            .flat_map(|c| {
                let a = c[3].clamp(0.0, 1.0);
                [decode(c[0]) * a, decode(c[1]) * a, decode(c[2]) * a, a]
            })
            .collect();
        (4, premultiplied)
    } else {
        (
            3,
            img.to_rgb32f().into_raw().into_iter().map(decode).collect(),
        )
    };
    let target = if (w, h) == (sw, sh) {
        source
    } else {
        resample(source, channels, [sw, sh], [w, h])
            .with_context(|| format!("cannot resize {origin}"))?
    };
    // Lanczos lobes ring below 0 and above 1 at sharp edges: clamp to the valid range.
    let (texels, alpha) = if with_alpha {
        target
            .chunks_exact(4)
            .map(|c| {
                let a = c[3].clamp(0.0, 1.0);
                let rgb = Vec3::from_slice(c) / a.max(f32::MIN_POSITIVE);
                let rgb = if a > 0.0 { rgb } else { Vec3::ZERO };
                (rgb.clamp(Vec3::ZERO, Vec3::ONE), a)
            })
            .unzip()
    } else {
        let rgb = target
            .chunks_exact(3)
            .map(|c| Vec3::from_slice(c).clamp(Vec3::ZERO, Vec3::ONE));
        (rgb.collect(), Vec::new())
    };
    Ok(Resized {
        width: w,
        height: h,
        texels,
        alpha: with_alpha.then_some(alpha),
    })
}

/// Lanczos3 resampling of `channels`-channel f32 pixels from `from` to `to`.
fn resample(
    mut source: Vec<f32>,
    channels: usize,
    from: [u32; 2],
    to: [u32; 2],
) -> Result<Vec<f32>> {
    let pixel = if channels == 4 {
        PixelType::F32x4
    } else {
        PixelType::F32x3
    };
    let mut target = vec![0f32; to[0] as usize * to[1] as usize * channels];
    let src = Image::from_slice_u8(
        from[0],
        from[1],
        bytemuck::cast_slice_mut(&mut source),
        pixel,
    )
    .context("source image buffer")?;
    let mut dst = Image::from_slice_u8(to[0], to[1], bytemuck::cast_slice_mut(&mut target), pixel)
        .context("target image buffer")?;
    let options = ResizeOptions::new().resize_alg(ResizeAlg::Convolution(FilterType::Lanczos3));
    Resizer::new().resize(&src, &mut dst, &options)?;
    Ok(target)
}
