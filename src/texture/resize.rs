//! Image textures resized to their planned size: in linear light for colour (sRGB decoded
//! first, encoded after), as stored for data maps; Lanczos3 per axis; never upscaled.

use super::encode::{is_colour, srgb_to_linear, stores_linear};
use super::{ImageOrigin, TextureUsage};
use anyhow::{bail, Context, Result};
use fast_image_resize::{images::Image, FilterType, PixelType, ResizeAlg, ResizeOptions, Resizer};
use glam::Vec3;

/// Decodes the image at `origin` and resizes it to at most `width x height` (each axis clamped
/// to the source's: never upscaled). Returns the size and linear-RGB texels (alpha dropped).
pub fn resize_image(
    origin: &ImageOrigin,
    usage: TextureUsage,
    width: u32,
    height: u32,
) -> Result<(u32, u32, Vec<Vec3>)> {
    let img = origin.decode()?;
    if width == 0 || height == 0 {
        bail!("cannot resize {origin} to {width}x{height}");
    }
    let (sw, sh) = (img.width(), img.height());
    let (w, h) = (width.min(sw), height.min(sh));
    let srgb = is_colour(usage) && !stores_linear(&img);
    let decode = |c: f32| {
        if srgb {
            srgb_to_linear(c)
        } else {
            c
        }
    };
    let mut source: Vec<f32> = img.to_rgb32f().into_raw().into_iter().map(decode).collect();
    if (w, h) == (sw, sh) {
        return Ok((w, h, source.chunks_exact(3).map(Vec3::from_slice).collect()));
    }
    let mut target = vec![0f32; w as usize * h as usize * 3];
    let src = Image::from_slice_u8(
        sw,
        sh,
        bytemuck::cast_slice_mut(&mut source),
        PixelType::F32x3,
    )
    .context("source image buffer")?;
    let mut dst = Image::from_slice_u8(
        w,
        h,
        bytemuck::cast_slice_mut(&mut target),
        PixelType::F32x3,
    )
    .context("target image buffer")?;
    let options = ResizeOptions::new().resize_alg(ResizeAlg::Convolution(FilterType::Lanczos3));
    Resizer::new()
        .resize(&src, &mut dst, &options)
        .with_context(|| format!("cannot resize {origin}"))?;
    // Lanczos lobes ring below 0 and above 1 at sharp edges: clamp to the valid range.
    Ok((
        w,
        h,
        target
            .chunks_exact(3)
            .map(|c| Vec3::from_slice(c).clamp(Vec3::ZERO, Vec3::ONE))
            .collect(),
    ))
}
