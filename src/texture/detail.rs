//! How much a texture's content changes per octave: what halving it loses. A budget that counts
//! only levels of detail treats a level of high-contrast cobbles and a level of a smooth
//! plaster's finest fBm octave alike; their pixels do not change alike. The energy of a band is
//! the mean squared difference between a level of the texture's box-filtered chain and the next
//! coarser level brought back up, in the values as stored (colour sRGB-encoded, as the image
//! metrics see it; data textures as encoded), which is what a mip filter or a smaller bake
//! removes from every texel.

use super::bake::{texels, TextureRequest};
use super::encode::{is_colour, linear_to_srgb};
use anyhow::Result;
use glam::Vec3;

/// Per band, finest first: band `j` is what halving the texture from `size / 2^j` to
/// `size / 2^(j+1)` (both axes) removes, as a mean square per texel and channel. The texture is
/// made at the request's size; the chain stops where an axis reaches one texel.
pub fn band_energies(request: &TextureRequest) -> Result<Vec<f64>> {
    let made = texels(request, None, &|| {})?;
    let colour = is_colour(request.usage);
    let stored = |t: Vec3| {
        if colour {
            t.to_array().map(linear_to_srgb).into()
        } else {
            t
        }
    };
    let mut level = Level {
        width: made.width as usize,
        height: made.height as usize,
        texels: made.texels.into_iter().map(stored).collect(),
    };
    let mut bands = Vec::new();
    while level.width >= 2 && level.height >= 2 {
        let coarser = level.halved();
        bands.push(level.energy_above(&coarser));
        level = coarser;
    }
    Ok(bands)
}

struct Level {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
}

impl Level {
    /// Each 2 x 2 block averaged (an odd last row or column is left out).
    fn halved(&self) -> Level {
        let (width, height) = (self.width / 2, self.height / 2);
        let at = |x: usize, y: usize| self.texels[y * self.width + x];
        let texels = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (x, y) = (2 * x, 2 * y);
                (at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1)) * 0.25
            })
            .collect();
        Level {
            width,
            height,
            texels,
        }
    }

    /// Mean over the texels `coarser` covers of the squared difference to it, per channel.
    fn energy_above(&self, coarser: &Level) -> f64 {
        let mut sum = 0.0f64;
        for y in 0..2 * coarser.height {
            for x in 0..2 * coarser.width {
                let d = self.texels[y * self.width + x]
                    - coarser.texels[(y / 2) * coarser.width + x / 2];
                sum += d.length_squared() as f64;
            }
        }
        sum / (3 * 4 * coarser.texels.len()) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Generator, TexelSource, TextureUsage};

    fn energies(generator: &str, params: &str, size: u32) -> Vec<f64> {
        let g = Generator::parse(generator, &serde_json::from_str(params).unwrap()).unwrap();
        band_energies(&TextureRequest {
            name: "t",
            usage: TextureUsage::Roughness,
            source: TexelSource::Procedural(&g),
            width: size,
            height: size,
        })
        .unwrap()
    }

    /// A checker of 8 squares on 64 texels: its squares are 8 texels wide, so halving loses
    /// nothing until a 2 x 2 block straddles two squares, at 8 texels (band 3, 8 -> 4), where
    /// every block mixes black and white: all the energy of a square wave (1/4 of the squared
    /// contrast) sits in that band.
    #[test]
    fn a_checker_loses_everything_where_its_squares_become_subtexel() {
        let bands = energies("checker", r#"{"squares": 8}"#, 64);
        assert_eq!(bands.len(), 6);
        for (j, e) in bands.iter().enumerate() {
            let want = if j == 3 { 0.25 } else { 0.0 };
            assert!(
                (e - want).abs() < 1e-6,
                "band {j}: {e}, want {want}: {bands:?}"
            );
        }
    }

    /// fBm's octaves halve in amplitude: its finest bands carry less than its coarse ones.
    #[test]
    fn smooth_noise_carries_little_in_its_finest_band() {
        let bands = energies("fbm", r#"{"scale": 4, "octaves": 6}"#, 256);
        assert!(bands[0] * 4.0 < bands[3], "{bands:?}");
    }
}
