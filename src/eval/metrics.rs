//! Image error: MSE and PSNR on the 8-bit tone-mapped image (the paper's Table 2 uses MSE on
//! 0..255), and NVIDIA's FLIP (through `nv-flip`), whose per-pixel map is the difference image.

use anyhow::{bail, Result};
use image::RgbImage;
use rayon::prelude::*;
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
    let psnr = psnr(mse);
    let flip_map = flip_in_bands(reference, test);
    let flip = nv_flip::FlipPool::from_image(&flip_map).mean() as f64;
    let difference = RgbImage::from_raw(
        width,
        height,
        flip_map.apply_color_lut(&nv_flip::magma_lut()).to_vec(),
    )
    .expect("FLIP's colour map has the image's size");
    Ok((ImageError { mse, psnr, flip }, difference))
}

/// Rows of a band of [`flip_in_bands`], beside its margins.
const FLIP_BAND_ROWS: u32 = 128;

/// FLIP's widest filter, in pixels either side of a pixel, at `ppd` pixels per degree: its
/// spatial filter's (three standard deviations of its widest Gaussian, of scale 0.04) or its
/// feature filter's (three of 0.5 x 0.082 degrees), sized as FLIP's `calculateSpatialFilterRadius`
/// and `setFeatureFilter` size them; 10 and 9 at 67 pixels per degree.
fn flip_reach(ppd: f32) -> u32 {
    let spatial = 3.0 * (0.04f32 / (2.0 * std::f32::consts::PI.powi(2))).sqrt() * ppd;
    let feature = 3.0 * 0.5 * 0.082 * ppd;
    spatial.max(feature).ceil() as u32
}

/// FLIP's error map of `test` against `reference`, in bands of rows computed in parallel (FLIP's
/// own code is serial here). Every filter FLIP applies is separable and reaches [`flip_reach`]
/// pixels, clamped at the image's edges, and the rest is per pixel: a band computed with that
/// many rows more on each side (one more for rounding) gives its rows' values bit for bit, and
/// the bands' rows are the whole map's. A test holds it to FLIP on the whole image.
fn flip_in_bands(reference: &RgbImage, test: &RgbImage) -> nv_flip::FlipImageFloat {
    let (width, height) = reference.dimensions();
    let ppd = nv_flip::DEFAULT_PIXELS_PER_DEGREE;
    let margin = flip_reach(ppd) + 1;
    let row_bytes = width as usize * 3;
    let flip_rows = |rows: std::ops::Range<u32>| {
        let bytes = |image: &RgbImage| {
            let raw =
                &image.as_raw()[rows.start as usize * row_bytes..rows.end as usize * row_bytes];
            nv_flip::FlipImageRgb8::with_data(width, rows.len() as u32, raw)
        };
        nv_flip::flip(bytes(reference), bytes(test), ppd)
    };
    if height <= FLIP_BAND_ROWS + 2 * margin {
        return flip_rows(0..height);
    }
    let bands: Vec<Vec<f32>> = (0..height.div_ceil(FLIP_BAND_ROWS))
        .into_par_iter()
        .map(|band| {
            let rows = band * FLIP_BAND_ROWS..((band + 1) * FLIP_BAND_ROWS).min(height);
            let padded = rows.start.saturating_sub(margin)..(rows.end + margin).min(height);
            let map = flip_rows(padded.clone()).to_vec();
            let skip = (rows.start - padded.start) as usize * width as usize;
            map[skip..skip + rows.len() * width as usize].to_vec()
        })
        .collect();
    nv_flip::FlipImageFloat::with_data(width, height, &bands.concat())
}

/// `10 log10(255^2 / mse)` in dB; `None` for no error (identical images).
pub fn psnr(mse: f64) -> Option<f64> {
    (mse > 0.0).then(|| 10.0 * (255.0f64 * 255.0 / mse).log10())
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

/// The squared error between two converged images, estimated from renders at several seeds,
/// each `(reference, test)` pair rendered at the same seed: the mean over every pair of seeds
/// `s != t` of `(test_s - reference_s) (test_t - reference_t)`, over every channel of every
/// pixel (8-bit units), floored at 0.
///
/// Why: a path tracer's paired error (test and reference at one seed) is the converged error
/// plus the noise by which the two renders' samples part ways, and every mesh that is not the
/// reference's parts them: Cycles' grazing shadow rays towards the sky meet one mesh and miss
/// another. At the fine end that noise is the larger part (the ground fixture's plans at
/// 0.125 px: MSE 0.158 at 64 samples, 0.094 at 256, nearly all of it per-pixel speckle in the
/// foreground that uniform level 6, nearly the reference's grid, does not show). Seeds are
/// independent, so the product of two seeds' errors keeps only what they share, the converged
/// difference, in expectation: the noise cancels without the samples it would take to drown
/// it. With one pair it is [`mse`].
pub fn converged_mse(pairs: &[(&RgbImage, &RgbImage)]) -> f64 {
    let seeds = pairs.len();
    if seeds < 2 {
        return pairs.first().map_or(0.0, |(r, t)| mse(r, t));
    }
    let values = pairs[0].0.as_raw().len();
    // Per value, (sum of the seeds' errors)^2 - sum of their squares = twice the sum over pairs.
    let cross: f64 = (0..values)
        .map(|i| {
            let (sum, squares) = pairs.iter().fold((0i64, 0i64), |(sum, squares), (r, t)| {
                let e = i64::from(t.as_raw()[i]) - i64::from(r.as_raw()[i]);
                (sum + e, squares + e * e)
            });
            (sum * sum - squares) as f64
        })
        .sum();
    let pairs_of_seeds = (seeds * (seeds - 1)) as f64;
    (cross / pairs_of_seeds / values.max(1) as f64).max(0.0)
}

/// Pixels a side of the blocks [`SeedNoise`] averages over: a path tracer's noise is per
/// pixel, a block's mean is what has a pattern.
const NOISE_BLOCK: u32 = 8;

/// A renderer's own noise on a sweep's reference, per block of [`NOISE_BLOCK`] pixels: the
/// squared difference between the reference and the same scene at another seed. Made once per
/// sweep; [`Self::correlation`] holds every point's error against it.
pub struct SeedNoise<'a> {
    reference: &'a RgbImage,
    /// Per block, the noise's squared difference, less its mean over the blocks.
    centred: Vec<f64>,
    /// The sum of `centred`'s squares.
    spread: f64,
}

impl<'a> SeedNoise<'a> {
    /// The noise between `reference` and `other_seed`; `None` when their sizes differ.
    pub fn new(reference: &'a RgbImage, other_seed: &RgbImage) -> Option<Self> {
        (reference.dimensions() == other_seed.dimensions()).then(|| {
            let (centred, spread) = centred_blocks(reference, other_seed);
            Self {
                reference,
                centred,
                spread,
            }
        })
    }

    /// How much `test`'s error against the reference looks like this noise: the Pearson
    /// correlation over the blocks of its squared error with the noise's, that is, whether the
    /// error sits where the renderer's noise does. Measured in Cycles at 64 samples: 0.27-0.32
    /// for coarse meshes on the Andes and the ground fixture, and for uniform subdivision down
    /// to its finest levels (0.30 at MSE 0.097 on the ground); 0.55-0.70 for the plans and the
    /// greedy TIN at the fine end, at the same MSE. So the fine end's equal-error ratios compare
    /// errors of a noise-like kind: at 256 samples the ground's fine-end plans went 0.158 ->
    /// 0.094 and their lead over the TIN 3.33x -> 3.83x. `None` when `test`'s size differs or
    /// either map is flat.
    pub fn correlation(&self, test: &RgbImage) -> Option<f64> {
        if test.dimensions() != self.reference.dimensions() {
            return None;
        }
        let (error, spread) = centred_blocks(self.reference, test);
        let covariance: f64 = error.iter().zip(&self.centred).map(|(e, n)| e * n).sum();
        (spread > 0.0 && self.spread > 0.0).then(|| covariance / (spread * self.spread).sqrt())
    }
}

/// Per whole block of [`NOISE_BLOCK`] pixels, the squared difference of `image` from
/// `reference` less its mean over the blocks, and the sum of their squares.
fn centred_blocks(reference: &RgbImage, image: &RgbImage) -> (Vec<f64>, f64) {
    let (width, height) = reference.dimensions();
    let (columns, rows) = (width / NOISE_BLOCK, height / NOISE_BLOCK);
    let mut blocks = vec![0.0; (columns * rows) as usize];
    for (x, y, pixel) in image.enumerate_pixels() {
        let (bx, by) = (x / NOISE_BLOCK, y / NOISE_BLOCK);
        if bx < columns && by < rows {
            let at = reference.get_pixel(x, y);
            let squared = (0..3)
                .map(|c| (f64::from(pixel[c]) - f64::from(at[c])).powi(2))
                .sum::<f64>();
            blocks[(by * columns + bx) as usize] += squared;
        }
    }
    let mean = blocks.iter().sum::<f64>() / blocks.len().max(1) as f64;
    blocks.iter_mut().for_each(|b| *b -= mean);
    let spread = blocks.iter().map(|b| b * b).sum();
    (blocks, spread)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_correlation_tells_noise_like_error_from_a_pattern() {
        // A reference, its "other seed" with noise in blocks of a pseudo-random pattern, a test
        // whose error is that noise at half strength (correlation 1), and one whose error lies
        // in the left half only, away from where the noise is strongest (correlation near 0).
        let noise = |x: u32, y: u32| ((x / 8 * 7 + y / 8 * 13) % 5) as u8 * 6;
        let reference = RgbImage::from_pixel(64, 32, image::Rgb([100, 100, 100]));
        let shifted = |f: &dyn Fn(u32, u32) -> u8| {
            RgbImage::from_fn(64, 32, |x, y| image::Rgb([100 + f(x, y), 100, 100]))
        };
        let other_seed = shifted(&|x, y| noise(x, y));
        let seed_noise = SeedNoise::new(&reference, &other_seed).unwrap();
        let alike = shifted(&|x, y| noise(x, y) / 2);
        let correlation = seed_noise.correlation(&alike).unwrap();
        assert!((correlation - 1.0).abs() < 0.01, "{correlation}");
        let pattern = shifted(&|x, y| if x < 32 { 10 + (y % 2) as u8 } else { 0 });
        let correlation = seed_noise.correlation(&pattern).unwrap();
        assert!(correlation.abs() < 0.3, "{correlation}");
        assert_eq!(seed_noise.correlation(&reference), None, "no error");
    }

    #[test]
    fn converged_mse_keeps_the_shared_difference_and_drops_each_seeds_noise() {
        // Each seed: the reference and the test share that seed's noise where their samples
        // agree (the first half of the pixels) and part ways elsewhere; the test is 4 levels
        // brighter everywhere. The converged difference is 4^2 = 16.
        let mut state = 0x9e37_79b9_u32;
        let mut noise = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 27) as u8 // 0..32
        };
        let seed = |noise: &mut dyn FnMut() -> u8| {
            let mut reference = RgbImage::new(64, 64);
            let mut test = RgbImage::new(64, 64);
            for (i, (r, t)) in reference.pixels_mut().zip(test.pixels_mut()).enumerate() {
                let shared = 100 + noise();
                let own = if i < 2048 { shared } else { 100 + noise() };
                *r = image::Rgb([shared; 3]);
                *t = image::Rgb([own + 4; 3]);
            }
            (reference, test)
        };
        let seeds: Vec<(RgbImage, RgbImage)> = (0..4).map(|_| seed(&mut noise)).collect();
        let pairs: Vec<(&RgbImage, &RgbImage)> = seeds.iter().map(|(r, t)| (r, t)).collect();
        let paired = mse(pairs[0].0, pairs[0].1);
        // The paired error carries the noise: half the pixels differ by two draws of 0..32.
        assert!(paired > 16.0 + 60.0, "{paired}");
        for n in 2..=4 {
            let converged = converged_mse(&pairs[..n]);
            assert!((converged - 16.0).abs() < 3.0, "{n} seeds: {converged}");
        }
        assert_eq!(converged_mse(&pairs[..1]), paired);
        // Noise alike at every seed (a deterministic renderer): the paired error itself.
        let same = [pairs[0], pairs[0]];
        assert!((converged_mse(&same) - paired).abs() < 1e-9);
        // Images that differ by independent noise alone: nothing left (floored at 0), where
        // their paired error is two draws' spread.
        let noise_only = [(&seeds[1].0, &seeds[2].0), (&seeds[3].0, &seeds[0].0)];
        let converged = converged_mse(&noise_only);
        assert!((0.0..3.0).contains(&converged), "{converged}");
        assert!(mse(noise_only[0].0, noise_only[0].1) > 100.0);
    }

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

    #[test]
    fn flip_in_bands_is_flip_on_the_whole_image_bit_for_bit() {
        assert_eq!(flip_reach(nv_flip::DEFAULT_PIXELS_PER_DEGREE), 10);
        // Noise, so that any row a band missed would change its neighbours' values; heights
        // with a short last band and one band only.
        let mut state = 0x2545_f491_u32;
        let mut noise = |width: u32, height: u32| {
            RgbImage::from_fn(width, height, |_, _| {
                image::Rgb(std::array::from_fn(|_| {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    (state >> 24) as u8
                }))
            })
        };
        for (width, height) in [(61, 360), (40, 301), (30, 150)] {
            let (a, b) = (noise(width, height), noise(width, height));
            let whole = nv_flip::flip(
                nv_flip::FlipImageRgb8::with_data(width, height, a.as_raw()),
                nv_flip::FlipImageRgb8::with_data(width, height, b.as_raw()),
                nv_flip::DEFAULT_PIXELS_PER_DEGREE,
            );
            let banded = flip_in_bands(&a, &b).to_vec();
            assert!(banded.iter().all(|e| *e > 0.0), "{width}x{height}");
            assert!(banded == whole.to_vec(), "{width}x{height}");
        }
    }
}
