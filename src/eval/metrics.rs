//! Image error: MSE and PSNR on the 8-bit tone-mapped image (the paper's Table 2 uses MSE on
//! 0..255), and NVIDIA's FLIP (through `nv-flip`), whose per-pixel map is the difference image.

use anyhow::{bail, Result};
use image::RgbImage;
use serde::Serialize;

/// How far an image is from a reference.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ImageError {
    /// Mean squared error over R, G and B, on the 0..255 scale.
    pub mse: f64,
    /// `10 log10(255^2 / mse)` in dB; `None` for identical images.
    pub psnr: Option<f64>,
    /// Mean FLIP error in [0, 1] at the default 67 pixels per degree.
    pub flip: f64,
}

/// Compares `test` against `reference`; returns the errors and FLIP's error map in magma colours.
pub fn image_error(reference: &RgbImage, test: &RgbImage) -> Result<(ImageError, RgbImage)> {
    if reference.dimensions() != test.dimensions() {
        bail!(
            "cannot compare a {:?} image against a {:?} reference",
            test.dimensions(),
            reference.dimensions()
        );
    }
    let (width, height) = reference.dimensions();
    let mse = mse(reference, test);
    let psnr = (mse > 0.0).then(|| 10.0 * (255.0f64 * 255.0 / mse).log10());
    let flip_map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(width, height, reference.as_raw()),
        nv_flip::FlipImageRgb8::with_data(width, height, test.as_raw()),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let flip = nv_flip::FlipPool::from_image(&flip_map).mean() as f64;
    let difference = RgbImage::from_raw(
        width,
        height,
        flip_map.apply_color_lut(&nv_flip::magma_lut()).to_vec(),
    )
    .expect("FLIP's colour map has the image's size");
    Ok((ImageError { mse, psnr, flip }, difference))
}

/// Mean squared error over every channel of every pixel (8-bit units).
pub fn mse(a: &RgbImage, b: &RgbImage) -> f64 {
    let sum: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (x as i64 - y as i64).pow(2) as u64)
        .sum();
    sum as f64 / a.as_raw().len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mse_and_psnr_of_a_known_offset() {
        let a = RgbImage::from_pixel(8, 8, image::Rgb([100, 100, 100]));
        let b = RgbImage::from_pixel(8, 8, image::Rgb([110, 100, 90]));
        let (e, _) = image_error(&a, &b).unwrap();
        assert!((e.mse - 200.0 / 3.0).abs() < 1e-9);
        let psnr = 10.0 * (65025.0f64 / (200.0 / 3.0)).log10();
        assert!((e.psnr.unwrap() - psnr).abs() < 1e-9);
        assert!(e.flip > 0.0);
        let (same, map) = image_error(&a, &a).unwrap();
        assert_eq!((same.mse, same.psnr, same.flip), (0.0, None, 0.0));
        assert_eq!(map.dimensions(), (8, 8));
    }
}
