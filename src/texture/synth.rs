//! Synthesis of a procedural texture at a planned size, band-limited by supersampling.
//!
//! Each texel is the box-filtered generator over its footprint: the mean of `SUPERSAMPLES^2`
//! samples on a regular grid inside it (plus the generators' own fading of fBm octaves above
//! the samples' Nyquist limit). So a texture baked small is the filtered function, not point
//! samples of it, and a 512 bake is close to a 2048 bake box-filtered down to 512.
//!
//! Row 0 of the image is the top, v = 1 (the OBJ/OpenGL convention: v grows upwards).

use super::generators::Generator;
use anyhow::{bail, Result};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Samples per texel along each axis.
pub const SUPERSAMPLES: u32 = 4;

/// Linear RGB texels, row-major from the top row. `on_row` is called once per finished row
/// (progress reporting).
pub fn synthesize(
    generator: &Generator,
    width: u32,
    height: u32,
    on_row: &(dyn Fn() + Sync),
) -> Result<Vec<Vec3>> {
    if width == 0 || height == 0 {
        bail!("cannot synthesize a {width}x{height} texture");
    }
    let s = SUPERSAMPLES;
    let spacing = (1.0 / (width * s) as f32).max(1.0 / (height * s) as f32);
    let mut texels = vec![Vec3::ZERO; width as usize * height as usize];
    texels
        .par_chunks_mut(width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, texel) in row.iter_mut().enumerate() {
                let mut sum = Vec3::ZERO;
                for j in 0..s {
                    for i in 0..s {
                        let u = (x as f32 + (i as f32 + 0.5) / s as f32) / width as f32;
                        let v = 1.0 - (y as f32 + (j as f32 + 0.5) / s as f32) / height as f32;
                        sum += generator.eval(Vec2::new(u, v), spacing);
                    }
                }
                *texel = sum / (s * s) as f32;
            }
            on_row();
        });
    Ok(texels)
}
