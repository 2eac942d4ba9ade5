//! What a level of each texture is worth to the budget: the energy of its content in that
//! band ([`crate::texture::band_energies`]), relative to the scene's typical texture band. A
//! pixel short by a level of high-contrast cobbles then costs more than one short by a level
//! of a smooth plaster whose finest fBm octave is faint: measured on the alley (480 x 270,
//! mip-filtered referee), a budget that counted both alike starved the street's cobbles for
//! the plaster's top level and lost to one uniform scale at a quarter of the need.

use crate::lod::Plan;
use crate::scene::Scene;
use crate::texture::{band_energies, TextureRequest};
use anyhow::{Context, Result};
use rayon::prelude::*;

/// Energies are measured on the texture made at the plan's size halved until both axes are at
/// most this (a 256 x 256 bake per texture: the alley's supersampled normal map took 8 s at
/// 1024); finer bands continue the finest two measured bands' ratio (see [`extrapolated`]).
const MEASURED_SIZE: u32 = 256;
/// The most a band's energy may grow or shrink per level when extrapolated finer.
const MOST_RATIO: f64 = 4.0;
/// The bands the normalization averages: the first two below the plan's size, where a budget
/// takes most of its steps.
const NORMALIZED_BANDS: usize = 2;

/// Per band below the plan's size (band `j` lies between `j` and `j + 1` levels below it), the
/// weight of a level there: 1 for a band as energetic as the scene's pixel-weighted typical
/// texture band, 0 for a band with nothing in it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Detail {
    bands: Vec<f64>,
}

impl Detail {
    /// Every band counted as one level (what the budget did before content was measured).
    pub fn uniform() -> Self {
        Self { bands: vec![1.0] }
    }

    /// The weighted levels between `from` and `to` levels below the plan's size (`from <= to`;
    /// beyond the last band, its weight).
    pub fn between(&self, from: f64, to: f64) -> f64 {
        let (from, to) = (from.max(0.0), to.max(0.0));
        if to <= from {
            return 0.0;
        }
        let last = self.bands.len() - 1;
        let mut total = 0.0;
        let mut at = from;
        while at < to {
            let band = (at.floor() as usize).min(last);
            let end = if band == last {
                to
            } else {
                to.min(band as f64 + 1.0)
            };
            total += self.bands[band] * (end - at);
            at = end;
        }
        total
    }
}

/// `measured` (finest first) preceded by `finer` bands that continue its first two bands'
/// ratio, held within [`MOST_RATIO`] per level: fBm's octaves lose a constant factor of energy
/// per level, so the ratio carries on, and a texture whose detail stops (Worley's cells, a
/// checker's squares) has a ratio that says so.
fn extrapolated(measured: Vec<f64>, finer: usize) -> Vec<f64> {
    let ratio = match measured[..] {
        [a, b, ..] if a > 0.0 && b > 0.0 => (a / b).clamp(1.0 / MOST_RATIO, MOST_RATIO),
        [a, ..] if a > 0.0 => 1.0,
        _ => 0.0,
    };
    let first = measured[0];
    let mut bands: Vec<f64> = (1..=finer)
        .rev()
        .map(|k| first * ratio.powi(k as i32))
        .collect();
    bands.extend(measured);
    bands
}

/// Per texture of `plan` (scene order), its [`Detail`]. Textures no pixel sees count uniformly
/// (nothing of theirs is short).
pub(super) fn details(scene: &Scene, plan: &Plan) -> Result<Vec<Detail>> {
    let energies: Vec<Option<Vec<f64>>> = (plan.textures.par_iter().enumerate())
        .map(|(t, texture)| {
            if texture.pixels == 0 {
                return Ok(None);
            }
            let mut size = [texture.width, texture.height];
            let mut offset = 0;
            while size[0].max(size[1]) > MEASURED_SIZE {
                size = size.map(|s| s.div_ceil(2));
                offset += 1;
            }
            let request = TextureRequest {
                name: &texture.name,
                usage: texture.usage,
                source: scene.texel_source(t),
                width: size[0],
                height: size[1],
            };
            let measured = band_energies(&request)
                .with_context(|| format!("measuring texture {}'s detail", texture.name))?;
            if measured.is_empty() {
                return Ok(None);
            }
            Ok(Some(extrapolated(measured, offset)))
        })
        .collect::<Result<_>>()?;
    // The pixel-weighted mean energy of the first bands, so that a typical texture level still
    // weighs one level of a terrain region.
    let (mut sum, mut pixels) = (0.0, 0.0);
    for (texture, bands) in plan.textures.iter().zip(&energies) {
        if let Some(bands) = bands {
            let first = &bands[..bands.len().min(NORMALIZED_BANDS)];
            sum += texture.pixels as f64 * first.iter().sum::<f64>() / first.len() as f64;
            pixels += texture.pixels as f64;
        }
    }
    let typical = sum / pixels;
    Ok(energies
        .into_iter()
        .map(|bands| match bands {
            Some(bands) if typical > 0.0 => Detail {
                bands: bands.iter().map(|e| e / typical).collect(),
            },
            _ => Detail::uniform(),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn between_integrates_the_band_weights() {
        let d = Detail {
            bands: vec![2.0, 0.5, 0.0],
        };
        assert_eq!(d.between(0.0, 1.0), 2.0);
        assert_eq!(d.between(0.5, 1.5), 1.0 + 0.25);
        assert_eq!(d.between(1.0, 4.0), 0.5);
        assert_eq!(d.between(2.0, 1.0), 0.0);
        assert_eq!(d.between(-1.0, 0.25), 0.5);
        assert_eq!(Detail::uniform().between(0.3, 2.8), 2.5);
    }

    #[test]
    fn finer_bands_continue_the_measured_ratio_within_bounds() {
        assert_eq!(
            extrapolated(vec![1.0, 4.0, 9.0], 2),
            [1.0 / 16.0, 0.25, 1.0, 4.0, 9.0]
        );
        assert_eq!(extrapolated(vec![1.0, 100.0], 1), [0.25, 1.0, 100.0]);
        assert_eq!(extrapolated(vec![8.0, 1.0], 1), [32.0, 8.0, 1.0]);
        assert_eq!(extrapolated(vec![2.0, 0.0], 1), [2.0, 2.0, 0.0]);
        assert_eq!(extrapolated(vec![0.0, 1.0], 1), [0.0, 0.0, 1.0]);
        assert_eq!(extrapolated(vec![1.0], 0), [1.0]);
    }
}
