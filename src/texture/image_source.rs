//! Where an image texture's encoded bytes are: a file (a scene's `image`, a glTF's external
//! URI) or bytes held in memory (an image inside a `.glb` buffer or a `data:` URI), decoded only
//! when the bake resizes it.

use anyhow::{Context, Result};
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
        match self {
            Self::File(path) => image::image_dimensions(path)
                .with_context(|| format!("cannot read image {}", path.display())),
            Self::Embedded { bytes, label } => {
                image::ImageReader::new(std::io::Cursor::new(&bytes[..]))
                    .with_guessed_format()
                    .context("cannot guess the format")
                    .and_then(|r| r.into_dimensions().context("cannot read its header"))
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

    /// The decoded image.
    pub fn decode(&self) -> Result<image::DynamicImage> {
        match self {
            Self::File(path) => {
                image::open(path).with_context(|| format!("cannot decode image {}", path.display()))
            }
            Self::Embedded { bytes, label } => {
                image::load_from_memory(bytes).with_context(|| format!("cannot decode {label}"))
            }
        }
    }
}

impl std::fmt::Display for ImageOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::File(path) => write!(f, "{}", path.display()),
            Self::Embedded { label, .. } => f.write_str(label),
        }
    }
}
