//! Textures: procedural synthesis and image resizing at the planned size, and their files.

mod bake;
mod banded;
mod detail;
mod encode;
mod generators;
mod image_source;
mod noise;
mod params;
mod resize;
mod synth;
mod usage;

pub use bake::{bake_textures, BakedTexture, NormalSpace, TexelSource, TextureRequest};
pub use detail::band_energies;
pub use encode::{
    encode, encode_png, is_colour, linear_to_srgb, srgb_to_linear, stores_linear, TextureFormat,
};
pub use generators::{Generator, GENERATORS};
pub use image_source::ImageOrigin;
pub use resize::{resize_image, ColourWeight, Resized};
pub use synth::{synthesize, synthesize_filtered, Filter, SUPERSAMPLES};
pub use usage::TextureUsage;
