//! Synthesis of a procedural texture at a planned size: each texel is the generator's mean over
//! its footprint, so a texture baked small is the filtered function, not point samples of it,
//! and a 512 bake is close to a 2048 bake box-filtered down to 512.
//!
//! The bake evaluates each texel once, band-limited by the generator itself
//! ([`Generator::texel`]: fBm octaves weighted by a box filter's response and clamped at the
//! texel's Nyquist frequency, closed-form integrals where they exist). Supersampling (the mean
//! of a grid of point samples per texel) is kept as the slower peer it replaced, for `lodplan
//! bench` and for the tests that hold the band-limited result to it.
//!
//! Row 0 of the image is the top, v = 1 (the OBJ/OpenGL convention: v grows upwards).

use super::generators::Generator;
use anyhow::{bail, Result};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// Samples per texel along each axis of the supersampled peer (16 per texel), and of the one
/// generator that is still supersampled in the bake (`normal_from`).
pub const SUPERSAMPLES: u32 = 4;

/// How a texel is made from its generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Filter {
    /// One band-limited evaluation ([`Generator::texel`]): what the bake uses.
    BandLimited,
    /// The mean of `n x n` point samples on a regular grid inside the texel: what lodplan baked
    /// before (`n` = [`SUPERSAMPLES`]), and with 8 the reference the tests hold both to.
    Supersampled(u32),
}

impl Filter {
    /// Texel (x, y) of a `width x height` texture (row 0 at the top, v = 1).
    pub fn texel(self, generator: &Generator, x: u32, y: u32, width: u32, height: u32) -> Vec3 {
        let size = texel_size(width, height);
        let uv = Vec2::new(texel_u(x, size), texel_v(y, size));
        match self {
            Filter::BandLimited => generator.texel(uv, size),
            Filter::Supersampled(n) => generator.supersampled(uv, size, n),
        }
    }

    /// Row `y` of a `width x height` texture: band-limited texels eight at a time where the
    /// generator has an eight-lane path ([`Generator::texels_x8`], the same values as
    /// [`Filter::texel`]), the rest one by one.
    fn row(self, generator: &Generator, y: u32, width: u32, height: u32, row: &mut [Vec3]) {
        let size = texel_size(width, height);
        let v = texel_v(y, size);
        let mut done = 0;
        if self == Filter::BandLimited {
            for (chunk, eight) in row.chunks_exact_mut(8).enumerate() {
                let u = std::array::from_fn(|i| texel_u((8 * chunk + i) as u32, size));
                let Some(texels) = generator.texels_x8(u, v, size) else {
                    break;
                };
                eight.copy_from_slice(&texels);
                done += 8;
            }
        }
        for (x, t) in row.iter_mut().enumerate().skip(done) {
            *t = self.texel(generator, x as u32, y, width, height);
        }
    }
}

fn texel_size(width: u32, height: u32) -> Vec2 {
    Vec2::new(1.0 / width as f32, 1.0 / height as f32)
}

/// The u of texel column `x`'s centre.
fn texel_u(x: u32, size: Vec2) -> f32 {
    (x as f32 + 0.5) * size.x
}

/// The v of texel row `y`'s centre (row 0 at the top, v = 1).
fn texel_v(y: u32, size: Vec2) -> f32 {
    1.0 - (y as f32 + 0.5) * size.y
}

/// Linear RGB texels, row-major from the top row, one band-limited evaluation per texel.
/// `on_row` is called once per finished row (progress reporting).
pub fn synthesize(
    generator: &Generator,
    width: u32,
    height: u32,
    on_row: &(dyn Fn() + Sync),
) -> Result<Vec<Vec3>> {
    synthesize_filtered(generator, width, height, Filter::BandLimited, on_row)
}

/// [`synthesize`] with any [`Filter`], rows in parallel.
pub fn synthesize_filtered(
    generator: &Generator,
    width: u32,
    height: u32,
    filter: Filter,
    on_row: &(dyn Fn() + Sync),
) -> Result<Vec<Vec3>> {
    if width == 0 || height == 0 {
        bail!("cannot synthesize a {width}x{height} texture");
    }
    let mut texels = vec![Vec3::ZERO; width as usize * height as usize];
    rows_filtered(generator, width, height, 0, filter, &mut texels, on_row);
    Ok(texels)
}

/// Rows `first..` of [`synthesize`]'s texels, as many as `out` holds (whole rows), in parallel.
pub(super) fn synthesize_rows(
    generator: &Generator,
    width: u32,
    height: u32,
    first: u32,
    out: &mut [Vec3],
    on_row: &(dyn Fn() + Sync),
) {
    rows_filtered(
        generator,
        width,
        height,
        first,
        Filter::BandLimited,
        out,
        on_row,
    );
}

fn rows_filtered(
    generator: &Generator,
    width: u32,
    height: u32,
    first: u32,
    filter: Filter,
    out: &mut [Vec3],
    on_row: &(dyn Fn() + Sync),
) {
    out.par_chunks_mut(width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            filter.row(generator, first + y as u32, width, height, row);
            on_row();
        });
}
