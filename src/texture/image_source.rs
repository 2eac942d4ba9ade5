//! Where an image texture's encoded bytes are: a file (a scene's `image`, a glTF's external
//! URI) or bytes held in memory (an image inside a `.glb` buffer or a `data:` URI), decoded only
//! when the bake resizes it.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::sync::Arc;

/// An encoded image (PNG, JPEG, or anything `image` decodes).
#[derive(Debug, Clone, PartialEq)]
pub enum ImageOrigin {
    /// A file on disk.
    File(PathBuf),
    /// Encoded bytes from inside another file.
    Embedded {
        /// The encoded image.
        bytes: Arc<[u8]>,
        /// Names them in errors (`scene.glb image 2 "albedo"`).
        label: String,
    },
}

impl ImageOrigin {
    /// Its width and height, from the header only.
    pub fn dimensions(&self) -> Result<(u32, u32)> {
        self.header().map(|(width, height, _)| (width, height))
    }

    /// Its width, height and decoded bytes per texel, from the header only.
    pub fn header(&self) -> Result<(u32, u32, u64)> {
        match self {
            Self::File(path) => (image::ImageReader::open(path).map_err(anyhow::Error::from))
                .and_then(read_header)
                .with_context(|| format!("cannot read image {}", path.display())),
            Self::Embedded { bytes, label } => {
                read_header(image::ImageReader::new(std::io::Cursor::new(&bytes[..])))
                    .with_context(|| format!("cannot read {label}"))
            }
        }
    }

    /// Its encoding, from the file's extension or the bytes' signature.
    pub fn format(&self) -> Option<image::ImageFormat> {
        match self {
            Self::File(path) => image::ImageFormat::from_path(path).ok(),
            Self::Embedded { bytes, .. } => image::guess_format(bytes).ok(),
        }
    }

    /// The decoded image, within the decoder's default allocation limit (512 MiB).
    pub fn decode(&self) -> Result<image::DynamicImage> {
        self.decode_within(None)
    }

    /// The decoded image, the decoder allowed to allocate `max_bytes` (its default, 512 MiB,
    /// when `None`); a float image (EXR) with a NaN or infinite texel is refused, naming the
    /// texel, so that no resize, render or bake carries it on.
    pub fn decode_within(&self, max_bytes: Option<u64>) -> Result<image::DynamicImage> {
        let img = match self {
            Self::File(path) => (image::ImageReader::open(path).map_err(anyhow::Error::from))
                .and_then(|r| decode_limited(r, max_bytes))
                .with_context(|| format!("cannot decode image {}", path.display())),
            Self::Embedded { bytes, label } => decode_limited(
                image::ImageReader::new(std::io::Cursor::new(&bytes[..])),
                max_bytes,
            )
            .with_context(|| format!("cannot decode {label}")),
        }?;
        let (samples, channels): (&[f32], usize) = match &img {
            image::DynamicImage::ImageRgb32F(buf) => (buf.as_raw(), 3),
            image::DynamicImage::ImageRgba32F(buf) => (buf.as_raw(), 4),
            _ => return Ok(img),
        };
        if let Some(i) = samples.iter().position(|v| !v.is_finite()) {
            let texel = (i / channels) as u32;
            bail!(
                "image {self} has a non-finite texel at column {}, row {}",
                texel % img.width(),
                texel / img.width()
            );
        }
        Ok(img)
    }
}

/// `reader` with its format: from the file's extension, else from its first bytes.
fn with_format<R: std::io::BufRead + std::io::Seek>(
    reader: image::ImageReader<R>,
) -> Result<image::ImageReader<R>> {
    match reader.format() {
        Some(_) => Ok(reader),
        None => reader
            .with_guessed_format()
            .context("cannot guess the format"),
    }
}

/// Decodes `reader`'s image, the decoder allowed `max_bytes` (else its default limits).
fn decode_limited<R: std::io::BufRead + std::io::Seek>(
    reader: image::ImageReader<R>,
    max_bytes: Option<u64>,
) -> Result<image::DynamicImage> {
    let mut reader = with_format(reader)?;
    if let Some(max) = max_bytes {
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(max);
        reader.limits(limits);
    }
    Ok(reader.decode()?)
}

/// Width, height and decoded bytes per texel from an image's header: its format from the
/// file's extension, else from its first bytes.
fn read_header<R: std::io::BufRead + std::io::Seek>(
    reader: image::ImageReader<R>,
) -> Result<(u32, u32, u64)> {
    use image::ImageDecoder;
    let decoder = with_format(reader)?
        .into_decoder()
        .context("cannot read its header")?;
    let (width, height) = decoder.dimensions();
    Ok((
        width,
        height,
        u64::from(decoder.color_type().bytes_per_pixel()),
    ))
}

impl std::fmt::Display for ImageOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::File(path) => write!(f, "{}", path.display()),
            Self::Embedded { label, .. } => f.write_str(label),
        }
    }
}
