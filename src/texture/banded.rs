//! Textures made in bands of rows and encoded as they go (procedural textures and terrain
//! normal maps), so that a bake's memory is bounded by the band, not by the texture: a
//! 16k x 16k texture is 3.2 GB of f32 texels whole, 12 MB a band.

use super::encode::{gray16, rgb8};
use super::TextureUsage;
use anyhow::{Context, Result};
use glam::Vec3;
use std::io::Write;
use std::path::Path;

/// Texels per band: 12 MB of f32 RGB.
const BAND_TEXELS: usize = 1 << 20;

/// Writes the `width x height` texels that `fill(first_row, band)` makes, band by band, to
/// `path` as the PNG [`super::encode`] would write for `usage` (8-bit RGB, or 16-bit gray for
/// scalar data): the same texels, so the same image.
pub(super) fn write_png_in_bands(
    path: &Path,
    usage: TextureUsage,
    [width, height]: [u32; 2],
    fill: &(dyn Fn(u32, &mut [Vec3]) + Sync),
) -> Result<u64> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut counted = Counted {
        inner: std::io::BufWriter::new(file),
        bytes: 0,
    };
    let mut encoder = png::Encoder::new(&mut counted, width, height);
    let scalar = usage.is_scalar();
    if scalar {
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Sixteen);
    } else {
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
    }
    let fail = || format!("cannot write PNG {}", path.display());
    let mut writer = encoder.write_header().with_context(fail)?;
    let mut stream = writer.stream_writer().with_context(fail)?;
    let rows = (BAND_TEXELS / width as usize).clamp(1, height as usize) as u32;
    let mut band = vec![Vec3::ZERO; rows as usize * width as usize];
    for first in (0..height).step_by(rows as usize) {
        let count = rows.min(height - first) as usize;
        let texels = &mut band[..count * width as usize];
        fill(first, texels);
        let bytes: Vec<u8> = if scalar {
            gray16(texels)
                .iter()
                .flat_map(|v| v.to_be_bytes())
                .collect()
        } else {
            rgb8(usage, texels)
        };
        stream.write_all(&bytes).with_context(fail)?;
    }
    stream.finish().with_context(fail)?;
    writer.finish().with_context(fail)?;
    counted.inner.flush().with_context(fail)?;
    Ok(counted.bytes)
}

/// A writer that counts what passes through it (the file's size).
struct Counted<W> {
    inner: W,
    bytes: u64,
}

impl<W: Write> Write for Counted<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}
