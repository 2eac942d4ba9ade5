//! Baking textures into files at given sizes: synthesis for procedural textures, resizing for
//! images, a terrain's normal map from its height map. What size each gets is the caller's
//! business (a plan, or the reference sizes a comparison bakes without one).

use super::banded::write_png_in_bands;
use super::{
    encode, resize_image, synthesize, ColourWeight, Generator, ImageOrigin, Resized, TextureFormat,
    TextureUsage,
};
use crate::terrain::{MeshFrame, Terrain};
use anyhow::{bail, Context, Result};
use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::Path;
use std::time::Instant;

/// Where a texture's texels come from.
#[derive(Debug, Clone, Copy)]
pub enum TexelSource<'a> {
    /// A generator, synthesized at the size.
    Procedural(&'a Generator),
    /// An image, resized to the requested size, its colour averaged over the texels its
    /// materials show.
    Image(&'a ImageOrigin, ColourWeight),
    /// The normal map of this terrain: world normals, or in a tangent frame for glTF's
    /// `normalTexture`.
    TerrainNormal(&'a Terrain, NormalSpace<'a>),
}

/// The coordinates a terrain normal map's texels are in.
#[derive(Debug, Clone, Copy)]
pub enum NormalSpace<'a> {
    /// lodplan's world (the OBJ/PLY's coordinates).
    World,
    /// The terrain's flat tangent frame ([`Terrain::tangent_frame`]).
    Tangent,
    /// One mesh's own interpolated frame (`terrain::NormalFrame::Mesh`).
    Mesh(&'a MeshFrame<'a>),
}

/// One texture to bake: what it is called, what it feeds, where its texels come from and the
/// size to bake it at.
#[derive(Debug, Clone, Copy)]
pub struct TextureRequest<'a> {
    /// The texture's name (its file is `textures/<name>.png`).
    pub name: &'a str,
    /// What it feeds: decides the encoding.
    pub usage: TextureUsage,
    /// Where its texels come from.
    pub source: TexelSource<'a>,
    /// Width to bake at.
    pub width: u32,
    /// Height to bake at.
    pub height: u32,
}

/// A texture written by [`bake_textures`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BakedTexture {
    /// The request's name.
    pub name: String,
    /// Width as written (a resized image keeps its aspect).
    pub width: u32,
    /// Height as written.
    pub height: u32,
    /// Relative to the bake directory.
    pub path: String,
    /// In-memory size (uncompressed, no mip chain, at [`TextureUsage::bytes_per_texel`]).
    pub bytes: u64,
    /// Size of the file.
    pub file_bytes: u64,
    /// Time to make and encode it.
    pub millis: f64,
}

/// A texture's file stem ([`crate::file_name::stem`], dots kept: `terrain.normal`).
fn file_stem(name: &str) -> String {
    crate::file_name::stem(name, true)
}

/// Writes `textures/<name>.<ext>` under `dir` for every request, in order: in `format` where
/// given (as [`TextureFormat::for_texture`] allows), else a resized image in its own format's
/// family and everything else as PNG. `on_texel_row` is called per finished row of synthesis
/// (progress).
pub fn bake_textures(
    requests: &[TextureRequest],
    dir: &Path,
    format: Option<TextureFormat>,
    max_bytes: Option<u64>,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Vec<BakedTexture>> {
    let folder = dir.join("textures");
    std::fs::create_dir_all(&folder)
        .with_context(|| format!("cannot create {}", folder.display()))?;
    let stems: Vec<String> = requests.iter().map(|r| file_stem(r.name)).collect();
    let mut taken = BTreeSet::new();
    for (request, stem) in requests.iter().zip(&stems) {
        if !taken.insert(stem) {
            bail!(
                "textures {:?} and another map to the same file name {stem}",
                request.name
            );
        }
    }
    // Textures in parallel too (each one's encoding is serial); every result is kept, so the
    // error reported is the first failing request's, whatever the threads' order.
    let results: Vec<Result<BakedTexture>> = requests
        .par_iter()
        .zip(&stems)
        .map(|(request, stem)| {
            let start = Instant::now();
            let done = |width, height, relative: String, file_bytes| BakedTexture {
                name: request.name.to_string(),
                width,
                height,
                path: relative,
                bytes: request.usage.bytes_at([width, height]),
                file_bytes,
                millis: start.elapsed().as_secs_f64() * 1e3,
            };
            // Procedural and terrain-normal PNGs are made and written band by band: bounded
            // memory.
            let png = TextureFormat::Png;
            let banded = !matches!(request.source, TexelSource::Image(..))
                && format.unwrap_or(png).for_texture(request.usage, false) == png;
            if banded {
                let relative = format!("textures/{stem}.png");
                let size = [request.width, request.height];
                let fill =
                    |first: u32, band: &mut [Vec3]| band_texels(request, first, band, on_texel_row);
                let file_bytes =
                    write_png_in_bands(&dir.join(&relative), request.usage, size, &fill)
                        .with_context(|| format!("texture {:?}", request.name))?;
                return Ok(done(size[0], size[1], relative, file_bytes));
            }
            let made = texels(request, max_bytes, on_texel_row)
                .with_context(|| format!("texture {:?}", request.name))?;
            let (width, height) = (made.width, made.height);
            let native = match request.source {
                TexelSource::Image(origin, _) => TextureFormat::family_of(origin.format()),
                _ => TextureFormat::Png,
            };
            let file_format = format
                .unwrap_or(native)
                .for_texture(request.usage, made.alpha.is_some());
            let bytes = encode(
                request.usage,
                file_format,
                width,
                height,
                &made.texels,
                made.alpha.as_deref(),
            )?;
            let relative = format!("textures/{stem}.{}", file_format.extension());
            let path = dir.join(&relative);
            std::fs::write(&path, &bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(done(width, height, relative, bytes.len() as u64))
        })
        .collect();
    results.into_iter().collect()
}

/// The texels of one request and the size they came out at (a resized image keeps its aspect);
/// an image whose decode and resize would need more than `max_bytes` is refused.
pub(super) fn texels(
    request: &TextureRequest,
    max_bytes: Option<u64>,
    on_texel_row: &(dyn Fn() + Sync),
) -> Result<Resized> {
    let (width, height) = (request.width, request.height);
    let opaque = |texels| Resized {
        width,
        height,
        texels,
        alpha: None,
    };
    Ok(match request.source {
        TexelSource::Procedural(function) => {
            opaque(synthesize(function, width, height, on_texel_row)?)
        }
        TexelSource::Image(origin, weight) => {
            resize_image(origin, request.usage, weight, [width, height], max_bytes)?
        }
        TexelSource::TerrainNormal(..) => {
            let mut texels = vec![Vec3::ZERO; width as usize * height as usize];
            band_texels(request, 0, &mut texels, on_texel_row);
            opaque(texels)
        }
    })
}

/// Rows `first..` of a procedural texture or terrain normal map (as many as `band` holds),
/// as encoded: a normal `n` as `(n + 1) / 2`, in the request's space.
fn band_texels(
    request: &TextureRequest,
    first: u32,
    band: &mut [Vec3],
    on_texel_row: &(dyn Fn() + Sync),
) {
    let (width, height) = (request.width, request.height);
    match request.source {
        TexelSource::Procedural(generator) => {
            super::synth::synthesize_rows(generator, width, height, first, band, on_texel_row)
        }
        TexelSource::TerrainNormal(terrain, space) => {
            match space {
                NormalSpace::World => terrain.normal_rows(width, height, first, band),
                NormalSpace::Tangent => {
                    terrain.normal_rows(width, height, first, band);
                    let frame = terrain.tangent_frame();
                    band.iter_mut()
                        .for_each(|n| *n = frame.to_tangent_space(*n));
                }
                NormalSpace::Mesh(frame) => terrain.mesh_frame_rows(frame, first, band),
            }
            band.iter_mut().for_each(|n| *n = *n * 0.5 + 0.5);
        }
        TexelSource::Image(..) => unreachable!("images are resized whole"),
    }
}
