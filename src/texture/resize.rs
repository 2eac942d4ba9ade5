//! Image textures resized to their planned size: in linear light for colour (sRGB decoded
//! first, encoded after), as stored for data maps; never upscaled. A size that halves the source
//! a whole number of times on both axes is a level of the source's own mip chain and is made as
//! a mip filter makes it, by the box mean of its blocks, so a renderer that mips the reference
//! reads the same texels from the smaller image (measured on the dungeon under the mip-filtered
//! referee: Lanczos3 there cost 0.054 MSE where the model predicted nothing lost); other sizes
//! are Lanczos3 per axis, sharper than a box. An image
//! with alpha has its colour averaged over the texels its material shows ([`ColourWeight`]):
//! a blended material shows each texel by its alpha (resized premultiplied, divided back
//! after), a cut-out only the texels at or above its cut-off, an opaque one every texel. So
//! colour under hidden texels does not bleed into the visible ones, and colour under texels
//! the renderer shows is not replaced by its neighbours' (the dungeon's gate, `MASK` with a
//! cut-off of 0, shows the dark colour under its zero alpha: premultiplied, it came out pink).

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

/// What decoding a `source`-sized image of `texel_bytes` per decoded texel and resizing it to
/// `target` holds at once: the decoded image, its float working copy (RGBA and alpha, 20 bytes
/// a texel) and the target's float texels, alpha and resampling buffer (36 bytes a texel).
pub fn resize_bytes(source: [u32; 2], texel_bytes: u64, target: [u32; 2]) -> u64 {
    let texels = |[w, h]: [u32; 2]| u64::from(w) * u64::from(h);
    texels(source) * (texel_bytes + 20) + texels(target) * 36
}

/// `bytes` in MB below 0.1 GB, else in GB (10^6 and 10^9 bytes, as `--max-memory-gb`).
fn shown_bytes(bytes: u64) -> String {
    match bytes < 100_000_000 {
        true => format!("{:.1} MB", bytes as f64 / 1e6),
        false => format!("{:.1} GB", bytes as f64 / 1e9),
    }
}

/// Which texels a material shows, so which ones a resized colour averages over (images with
/// alpha; without, every texel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColourWeight {
    /// Every texel, alpha ignored (an opaque material, or a cut-off no alpha falls below).
    Every,
    /// Each texel by its alpha (a blended material).
    Alpha,
    /// The texels whose alpha is at or above the cut-off (a cut-out material).
    AtLeast(f32),
}

impl ColourWeight {
    fn of(self, alpha: f32) -> f32 {
        match self {
            Self::Every => 1.0,
            Self::Alpha => alpha,
            Self::AtLeast(cutoff) => f32::from(u8::from(alpha >= cutoff)),
        }
    }
}

/// Decodes the image at `origin` and resizes it to at most `width x height` (each axis clamped
/// to the source's: never upscaled), its colour averaged by `weight`. With `max_bytes`, an
/// image whose decode and resize would need more (estimated from its header, before anything
/// is allocated: [`resize_bytes`]) is refused, and the decoder is held to it too.
pub fn resize_image(
    origin: &ImageOrigin,
    usage: TextureUsage,
    weight: ColourWeight,
    [width, height]: [u32; 2],
    max_bytes: Option<u64>,
) -> Result<Resized> {
    if let Some(max) = max_bytes {
        let (sw, sh, texel) = origin.header()?;
        let need = resize_bytes([sw, sh], texel, [width.min(sw), height.min(sh)]);
        if need > max {
            bail!(
                "image {origin} is {sw}x{sh}: decoding it and resizing it to {}x{} needs about \
                 {}, over the limit of {} (--max-memory-gb)",
                width.min(sw),
                height.min(sh),
                shown_bytes(need),
                shown_bytes(max)
            );
        }
    }
    let img = origin.decode_within(max_bytes)?;
    if width == 0 || height == 0 {
        bail!("cannot resize {origin} to {width}x{height}");
    }
    let (sw, sh) = (img.width(), img.height());
    let (w, h) = (width.min(sw), height.min(sh));
    let srgb = is_colour(usage) && !stores_linear(&img);
    let decode = |c: f32| if srgb { srgb_to_linear(c) } else { c };
    let with_alpha = img.color().has_alpha() && !usage.is_scalar();
    let (channels, source, alpha): (usize, Vec<f32>, Vec<f32>) = if with_alpha {
        // Weighted colour and its weight resize together; alpha on its own (what a cut-out or
        // a blend reads), unless the weight is alpha itself.
        let rgba = img.to_rgba32f().into_raw();
        let texels = rgba.chunks_exact(4);
        let weighted = (texels.clone())
            .flat_map(|c| {
                let w = weight.of(c[3].clamp(0.0, 1.0));
                [decode(c[0]) * w, decode(c[1]) * w, decode(c[2]) * w, w]
            })
            .collect();
        let alpha = match weight {
            ColourWeight::Alpha => Vec::new(),
            _ => texels.map(|c| c[3].clamp(0.0, 1.0)).collect(),
        };
        (4, weighted, alpha)
    } else {
        let rgb = img.to_rgb32f().into_raw().into_iter().map(decode).collect();
        (3, rgb, Vec::new())
    };
    let resize = |source: Vec<f32>, channels: usize| -> Result<Vec<f32>> {
        if (w, h) == (sw, sh) {
            return Ok(source);
        }
        resample(source, channels, [sw, sh], [w, h])
            .with_context(|| format!("cannot resize {origin}"))
    };
    let target = resize(source, channels)?;
    let alpha = if alpha.is_empty() {
        alpha
    } else {
        resize(alpha, 1)?
    };
    // Lanczos lobes ring below 0 and above 1 at sharp edges: clamp to the valid range.
    let (texels, alpha) = if with_alpha {
        let (texels, weighted_alpha): (Vec<Vec3>, Vec<f32>) = target
            .chunks_exact(4)
            .map(|c| {
                let w = c[3].clamp(0.0, 1.0);
                let rgb = Vec3::from_slice(c) / w.max(f32::MIN_POSITIVE);
                let rgb = if w > 0.0 { rgb } else { Vec3::ZERO };
                (rgb.clamp(Vec3::ZERO, Vec3::ONE), w)
            })
            .unzip();
        let alpha = match weight {
            ColourWeight::Alpha => weighted_alpha,
            _ => alpha.into_iter().map(|a| a.clamp(0.0, 1.0)).collect(),
        };
        (texels, alpha)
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

/// Whether `to` is `from` halved the same whole number of times on both axes (once or more).
fn on_the_chain(from: [u32; 2], to: [u32; 2]) -> bool {
    let ratio = |a: usize| from[a].is_multiple_of(to[a]) && (from[a] / to[a]).is_power_of_two();
    ratio(0) && ratio(1) && from[0] / to[0] == from[1] / to[1] && from != to
}

/// Resampling of `channels`-channel f32 pixels from `from` to `to`: the box mean of each
/// block where `to` is `from` halved a whole number of times on both axes, Lanczos3 otherwise.
fn resample(
    mut source: Vec<f32>,
    channels: usize,
    from: [u32; 2],
    to: [u32; 2],
) -> Result<Vec<f32>> {
    let pixel = match channels {
        1 => PixelType::F32,
        3 => PixelType::F32x3,
        _ => PixelType::F32x4,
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
    let filter = if on_the_chain(from, to) {
        FilterType::Box
    } else {
        FilterType::Lanczos3
    };
    let options = ResizeOptions::new().resize_alg(ResizeAlg::Convolution(filter));
    Resizer::new().resize(&src, &mut dst, &options)?;
    Ok(target)
}
