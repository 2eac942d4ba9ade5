//! Procedural texture generators: registered by name, typed and validated parameters (read by
//! [`super::params`]), evaluated in the texture's (u, v) unit square so that one texture at 512 and at 2048 is one function.
//! Values are linear RGB in [0, 1]; scalar generators return equal channels.

use super::noise::{perlin, perlin_with_gradient, worley, Lanes};
use super::params::{NoiseParams, Params};
use anyhow::{bail, Context, Result};
use glam::{Vec2, Vec3};
use serde_json::{Map, Value};
use std::f32::consts::{PI, TAU};
use wide::f32x8;

/// Every generator name, as the scene's `procedural.generator` spells it.
pub const GENERATORS: &[&str] = &[
    "perlin",
    "fbm",
    "ridged",
    "worley",
    "checker",
    "stripes",
    "marble",
    "wood",
    "normal_from",
];

/// A validated generator: a pure function of (u, v).
#[derive(Debug, Clone)]
pub enum Generator {
    /// fBm of gradient noise (`perlin` is one octave); `ridged` folds each octave to `(1 - |n|)^2`.
    Noise {
        /// Lattice scale, octaves, gain, lacunarity, seed.
        noise: NoiseParams,
        /// Fold each octave to `(1 - abs(n))^2`.
        ridged: bool,
    },
    /// Distance to the nearest of one jittered feature point per cell.
    Worley {
        /// Cells across the unit square.
        cells: u32,
        /// Permutes the feature points.
        seed: u32,
    },
    /// Squares of two colours.
    Checker {
        /// Squares across the unit square.
        squares: u32,
        /// The two colours, linear RGB.
        colors: [Vec3; 2],
    },
    /// Bands across `u` (or `v` with `axis: "v"`).
    Stripes {
        /// Stripes across the unit square.
        stripes: u32,
        /// Bands across v instead of u.
        along_v: bool,
        /// The two colours, linear RGB.
        colors: [Vec3; 2],
    },
    /// Sine bands along u, perturbed by fBm.
    Marble {
        /// The fBm that perturbs the bands.
        noise: NoiseParams,
        /// Bands across the unit square.
        stripes: u32,
        /// How far the fBm moves the bands.
        turbulence: f32,
        /// The two colours, linear RGB.
        colors: [Vec3; 2],
    },
    /// Rings around the square's centre, perturbed by fBm.
    Wood {
        /// The fBm that perturbs the rings.
        noise: NoiseParams,
        /// Rings from the centre to the edge.
        rings: f32,
        /// How far the fBm moves the rings.
        turbulence: f32,
        /// The two colours, linear RGB.
        colors: [Vec3; 2],
    },
    /// A tangent-space normal map from the slope of any scalar generator.
    NormalFrom {
        /// The scalar generator whose slope makes the normals.
        source: Box<Generator>,
        /// Slope scale.
        strength: f32,
    },
}

impl Generator {
    /// Builds a generator from its name and parameters, with a clear error naming what exists
    /// (unknown name) or what is wrong (unknown or out-of-range parameter).
    pub fn parse(name: &str, params: &Map<String, Value>) -> Result<Self> {
        let mut p = Params::new(name, params);
        let generator = match name {
            "perlin" | "fbm" | "ridged" => {
                if name == "perlin" && p.has("octaves") {
                    bail!("perlin is one octave; use fbm for more");
                }
                let mut noise = p.noise()?;
                if name == "perlin" {
                    noise.octaves = 1;
                }
                Generator::Noise {
                    noise,
                    ridged: name == "ridged",
                }
            }
            "worley" => Generator::Worley {
                cells: p.whole("cells", 16, 1, 65536)?,
                seed: p.whole("seed", 0, 0, u32::MAX)?,
            },
            "checker" => Generator::Checker {
                squares: p.whole("squares", 8, 1, 65536)?,
                colors: p.colors()?,
            },
            "stripes" => Generator::Stripes {
                stripes: p.whole("stripes", 8, 1, 65536)?,
                along_v: p.choice("axis", &["u", "v"])? == "v",
                colors: p.colors()?,
            },
            "marble" => Generator::Marble {
                noise: p.noise()?,
                stripes: p.whole("stripes", 4, 1, 4096)?,
                turbulence: p.number("turbulence", 4.0, 0.0, 100.0)?,
                colors: p.colors()?,
            },
            "wood" => Generator::Wood {
                noise: p.noise()?,
                rings: p.number("rings", 12.0, 0.1, 4096.0)?,
                turbulence: p.number("turbulence", 0.15, 0.0, 100.0)?,
                colors: p.colors()?,
            },
            "normal_from" => {
                let shape = r#"{"generator": ..., "params": {...}}"#;
                let source = p.object("source", shape)?;
                if let Some(k) = source
                    .keys()
                    .find(|k| !["generator", "params"].contains(&k.as_str()))
                {
                    bail!(
                        "unknown field `{k}` in normal_from's source (it takes generator, params)"
                    );
                }
                let source_name = (source.get("generator").and_then(Value::as_str))
                    .context("normal_from's source needs a \"generator\"")?;
                let empty = Map::new();
                let source_params =
                    (source.get("params").and_then(Value::as_object)).unwrap_or(&empty);
                let inner = Generator::parse(source_name, source_params)
                    .with_context(|| format!("normal_from's source {source_name:?}"))?;
                Generator::NormalFrom {
                    source: Box::new(inner),
                    strength: p.number("strength", 1.0, 0.0, 1e4)?,
                }
            }
            other => bail!(
                "unknown generator {other:?}; the generators are: {}",
                GENERATORS.join(", ")
            ),
        };
        p.finish()?;
        Ok(generator)
    }

    /// Linear RGB at the point `uv`, for samples `spacing` apart in (u, v): what supersampled
    /// synthesis averages. The spacing drives what only a sampled bake needs: fading out fBm
    /// octaves above the samples' Nyquist limit (they would only alias; their filtered value is
    /// their mean, 0) and the finite-difference step of `normal_from`.
    pub fn eval(&self, uv: Vec2, spacing: f32) -> Vec3 {
        let band = Band::Samples(spacing);
        match self {
            Generator::Noise { noise, ridged } => {
                Vec3::splat(fbm(uv.x, uv.y, noise, *ridged, band))
            }
            Generator::Worley { cells, seed } => {
                Vec3::splat(worley(uv * *cells as f32, *cells as i32, *seed).min(1.0))
            }
            Generator::Checker { squares, colors } => {
                let c = (uv * *squares as f32).floor();
                colors[((c.x + c.y) as i64).rem_euclid(2) as usize]
            }
            Generator::Stripes {
                stripes,
                along_v,
                colors,
            } => {
                let t = if *along_v { uv.y } else { uv.x };
                colors[((t * *stripes as f32).floor() as i64).rem_euclid(2) as usize]
            }
            Generator::Marble {
                noise,
                stripes,
                turbulence,
                colors,
            } => {
                let t = uv.x * *stripes as f32
                    + turbulence * (fbm(uv.x, uv.y, noise, false, band) - 0.5);
                colors[0].lerp(colors[1], 0.5 + 0.5 * (TAU * t).sin())
            }
            Generator::Wood {
                noise,
                rings,
                turbulence,
                colors,
            } => {
                let n = fbm(uv.x, uv.y, noise, false, band) - 0.5;
                let r = (uv.distance(Vec2::splat(0.5)) + turbulence * n) * rings;
                colors[0].lerp(colors[1], ring_profile(r as f64) as f32)
            }
            Generator::NormalFrom { source, strength } => {
                let h = |d: Vec2| source.eval(uv + d, spacing).x;
                let e = spacing.max(1e-6);
                let du = (h(Vec2::new(e, 0.0)) - h(Vec2::new(-e, 0.0))) / (2.0 * e);
                let dv = (h(Vec2::new(0.0, e)) - h(Vec2::new(0.0, -e))) / (2.0 * e);
                let n = Vec3::new(-strength * du, -strength * dv, 1.0).normalize();
                n * 0.5 + 0.5
            }
        }
    }

    /// Linear RGB of one texel: the generator's mean over the `size` (u, v) box centred at
    /// `uv`, evaluated once, band-limited by what the generator knows of its own spectrum
    /// instead of by supersampling. fBm octaves are weighted by a box filter's response at
    /// their frequency and faded out above the texel's Nyquist limit; checker and stripes are
    /// integrated exactly (their square waves have closed-form integrals); marble's sine and
    /// wood's ring profile are integrated over the range their phase sweeps across the texel
    /// (from the phase's gradient: the band-limited fBm's, analytic); Worley's distance is
    /// point-sampled where a texel is at most 1/16 of a cell and supersampled on a grid of that
    /// spacing (up to 8 x 8) where texels are wider. `normal_from` is the one generator still
    /// supersampled (the mean of unit normals over a texel has no closed form; measured: point
    /// sampling its slopes misses by 10 % RMS at 256), at [`super::SUPERSAMPLES`] per axis.
    /// Measured against a 64-sample box filter, every generator is within 1 % RMS of what
    /// 16-sample supersampling gives at 256 to 4096 texels (`tests/suite/textures.rs`).
    pub fn texel(&self, uv: Vec2, size: Vec2) -> Vec3 {
        let band = Band::Texel(size.max_element());
        match self {
            Generator::Noise { noise, ridged } => {
                Vec3::splat(fbm(uv.x, uv.y, noise, *ridged, band))
            }
            Generator::Worley { cells, .. } => {
                // The distance is a cone about each feature point, creased where cells meet:
                // its centre value is the texel's mean only while a texel spans a small part of
                // a cell, so wider texels take a grid of samples, one per 1/16 of a cell.
                let span = size.max_element() * *cells as f32;
                let per_axis = (span * WORLEY_SAMPLES_PER_CELL).ceil().clamp(1.0, 8.0) as u32;
                if per_axis == 1 {
                    self.eval(uv, size.max_element())
                } else {
                    self.supersampled(uv, size, per_axis)
                }
            }
            Generator::Checker { squares, colors } => {
                let n = *squares as f64;
                let [qu, qv] =
                    [0, 1].map(|a| square_wave_mean(uv[a] as f64 * n, size[a] as f64 * n));
                // Colour 0 where the two axes' square waves agree.
                let agree = (0.5 + 0.5 * qu * qv) as f32;
                colors[1].lerp(colors[0], agree)
            }
            Generator::Stripes {
                stripes,
                along_v,
                colors,
            } => {
                let a = *along_v as usize;
                let n = *stripes as f64;
                let q = square_wave_mean(uv[a] as f64 * n, size[a] as f64 * n);
                colors[1].lerp(colors[0], (0.5 + 0.5 * q) as f32)
            }
            Generator::Marble {
                noise,
                stripes,
                turbulence,
                colors,
            } => {
                let (n, gradient) = fbm_and_gradient(uv, noise, size);
                let t = uv.x * *stripes as f32 + turbulence * (n - 0.5);
                // The phase sweeps a and b periods across the texel: the box mean of the sine
                // is the sine times both sincs.
                let a = (*stripes as f32 + turbulence * gradient.x) * size.x;
                let b = turbulence * gradient.y * size.y;
                let s = 0.5 + 0.5 * (TAU * t).sin() * sinc(a) * sinc(b);
                colors[0].lerp(colors[1], s)
            }
            Generator::Wood {
                noise,
                rings,
                turbulence,
                colors,
            } => {
                let (n, gradient) = fbm_and_gradient(uv, noise, size);
                let r = (uv.distance(Vec2::splat(0.5)) + turbulence * (n - 0.5)) * rings;
                let radial = (uv - Vec2::splat(0.5)).normalize_or_zero();
                let sweep = (radial + *turbulence * gradient) * *rings * size;
                // A box of the phase's spread (the same variance as the texel's trapezoid).
                let f = ring_profile_mean(r as f64, sweep.length() as f64);
                colors[0].lerp(colors[1], f as f32)
            }
            Generator::NormalFrom { .. } => self.supersampled(uv, size, super::SUPERSAMPLES),
        }
    }

    /// [`Generator::texel`] for eight texels of one row (u per lane, one v), computed eight
    /// lanes at a time, the same values bit for bit; `None` for generators without an
    /// eight-lane path (all but the plain noise ones).
    pub fn texels_x8(&self, u: [f32; 8], v: f32, size: Vec2) -> Option<[Vec3; 8]> {
        let Generator::Noise { noise, ridged } = self else {
            return None;
        };
        let band = Band::Texel(size.max_element());
        let value = fbm(f32x8::from(u), f32x8::splat(v), noise, *ridged, band);
        Some(value.to_array().map(Vec3::splat))
    }

    /// The mean of `per_axis^2` point samples ([`Generator::eval`]) on a regular grid inside
    /// the `size` (u, v) box centred at `uv`: a texel by supersampling.
    pub fn supersampled(&self, uv: Vec2, size: Vec2, per_axis: u32) -> Vec3 {
        let s = per_axis.max(1);
        let corner = uv - size * 0.5;
        let mut sum = Vec3::ZERO;
        for j in 0..s {
            for i in 0..s {
                let at = Vec2::new(i as f32 + 0.5, j as f32 + 0.5) / s as f32;
                sum += self.eval(corner + at * size, size.max_element() / s as f32);
            }
        }
        sum / (s * s) as f32
    }
}

/// How an fBm is band-limited: for point samples `spacing` apart, or as one texel's box mean.
#[derive(Debug, Clone, Copy)]
enum Band {
    /// Octaves fade out between 1/4 and 1/2 cycle per sample (the samples' Nyquist limit).
    Samples(f32),
    /// Each octave scaled by a box filter's response at its frequency (sinc^2 at 0.7 times it:
    /// gradient noise's energy sits below its lattice frequency) and faded out between 1/2 and
    /// 1 cycle per texel. Both constants measured against 64-sample box filtering: at 64 to
    /// 4096 texels they halve the error of plain point sampling.
    Texel(f32),
}

impl Band {
    /// The weight of an octave of `period` lattice cells across the unit square.
    fn weight(self, period: u32) -> f32 {
        match self {
            Band::Samples(spacing) => ((0.5 - period as f32 * spacing) / 0.25).clamp(0.0, 1.0),
            Band::Texel(size) => {
                let cycles = period as f32 * size;
                ((1.0 - cycles) / 0.5).clamp(0.0, 1.0) * sinc(0.7 * cycles).powi(2)
            }
        }
    }
}

/// `sin(pi x) / (pi x)`: a box filter's response, in cycles per box width.
fn sinc(x: f32) -> f32 {
    if x.abs() < 1e-6 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

/// The mean over `[t - w/2, t + w/2]` of the square wave that is +1 on even unit intervals
/// and -1 on odd ones, from its integral (a triangle wave); the point value when `w` is 0.
fn square_wave_mean(t: f64, w: f64) -> f64 {
    let even = |t: f64| (t.floor() as i64).rem_euclid(2) == 0;
    let integral = |t: f64| {
        let f = t - t.floor();
        if even(t) {
            f
        } else {
            1.0 - f
        }
    };
    match (w < 1e-9, even(t)) {
        (false, _) => (integral(t + 0.5 * w) - integral(t - 0.5 * w)) / w,
        (true, true) => 1.0,
        (true, false) => -1.0,
    }
}

/// Wood's ring profile at phase `r`: a smoothstep over each ring.
fn ring_profile(r: f64) -> f64 {
    let f = r - r.floor();
    f * f * (3.0 - 2.0 * f)
}

/// The mean of [`ring_profile`] over `[r - w/2, r + w/2]`, from its integral (each ring
/// contributes 1/2, a partial ring `f^3 - f^4 / 2`).
fn ring_profile_mean(r: f64, w: f64) -> f64 {
    if w < 1e-6 {
        return ring_profile(r);
    }
    let integral = |r: f64| {
        let f = r - r.floor();
        0.5 * r.floor() + f * f * f - 0.5 * f * f * f * f
    };
    (integral(r + 0.5 * w) - integral(r - 0.5 * w)) / w
}

/// A texel's band-limited fBm (not ridged) and its gradient in (u, v), in one pass of
/// [`perlin_with_gradient`]: the slope of what the texel sees, not of octaves it filters out.
fn fbm_and_gradient(uv: Vec2, p: &NoiseParams, size: Vec2) -> (f32, Vec2) {
    let (mut sum, mut slope, mut norm) = (0.0, Vec2::ZERO, 0.0);
    for o in octaves(p, Band::Texel(size.max_element())) {
        if o.weight > 0.0 {
            let (n, g) = perlin_with_gradient(uv * o.period as f32, o.period as i32, o.seed);
            sum += o.amplitude * o.weight * n;
            slope += o.amplitude * o.weight * o.period as f32 * g;
        }
        norm += o.amplitude;
    }
    let value = 0.5 + 0.5 * sum / norm;
    // Where the clamp holds the value, it does not move.
    let slope = match (0.0..=1.0).contains(&value) {
        true => 0.5 * slope / norm,
        false => Vec2::ZERO,
    };
    (value.clamp(0.0, 1.0), slope)
}

/// One fBm octave.
struct Octave {
    /// Its band-limiting weight.
    weight: f32,
    amplitude: f32,
    /// Lattice periods across the unit square.
    period: u32,
    seed: u32,
}

/// The octaves of `p`, weighted as `band` says: octave k has `scale * lacunarity^k` periods
/// across the square and amplitude `gain^k`.
fn octaves(p: &NoiseParams, band: Band) -> impl Iterator<Item = Octave> + '_ {
    (0..p.octaves).scan((1.0f32, p.scale), move |(amplitude, period), octave| {
        let o = Octave {
            weight: band.weight(*period),
            amplitude: *amplitude,
            period: *period,
            seed: p.seed.wrapping_add(octave.wrapping_mul(0x632b_e5ab)),
        };
        *amplitude *= p.gain;
        *period = period.saturating_mul(p.lacunarity);
        Some(o)
    })
}

/// fBm in [0, 1] (about), over the [`octaves`] of `p` weighted as `band` says; at one point, or
/// at eight ([`Lanes`]) with the same result per lane.
fn fbm<L: Lanes>(u: L, v: L, p: &NoiseParams, ridged: bool, band: Band) -> L {
    let (mut sum, mut norm) = (L::splat(0.0), 0.0);
    for o in octaves(p, band) {
        let period = L::splat(o.period as f32);
        let noise = || perlin(u * period, v * period, o.period as i32, o.seed);
        if ridged {
            // A ridged octave's filtered value is its mean (`RIDGED_MEAN`).
            let r = if o.weight > 0.0 {
                let fold = L::splat(1.0) - noise().abs();
                fold * fold
            } else {
                L::splat(0.0)
            };
            let faded = L::splat((1.0 - o.weight) * RIDGED_MEAN);
            sum = sum + L::splat(o.amplitude) * (L::splat(o.weight) * r + faded);
        } else if o.weight > 0.0 {
            sum = sum + L::splat(o.amplitude * o.weight) * noise();
        }
        norm += o.amplitude;
    }
    if ridged {
        sum / L::splat(norm)
    } else {
        (L::splat(0.5) + L::splat(0.5) * sum / L::splat(norm)).clamp01()
    }
}

/// Mean of `(1 - |n|)^2` over this module's gradient noise `n` (measured by the unit test
/// below): what a faded ridged octave contributes.
const RIDGED_MEAN: f32 = 0.59;

/// Samples per cell width of a Worley texel's grid (see [`Generator::texel`]). Measured on 64
/// cells against the 1024 bake box-filtered: at 256 and 128 texels (4 and 2 per cell) one sample
/// missed by 2.1 % and 5.5 % RMS of the sRGB range.
const WORLEY_SAMPLES_PER_CELL: f32 = 16.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn gen(name: &str, params: &str) -> Result<Generator> {
        Generator::parse(name, &serde_json::from_str(params).unwrap())
    }

    #[test]
    fn ridged_mean_is_what_faded_octaves_contribute() {
        let mut sum = 0.0f64;
        let n = 400;
        for y in 0..n {
            for x in 0..n {
                let p = Vec2::new(x as f32 * 0.173, y as f32 * 0.219);
                sum += (1.0 - perlin(p.x, p.y, 1 << 20, 9).abs()).powi(2) as f64;
            }
        }
        let mean = sum / (n * n) as f64;
        assert!((mean - RIDGED_MEAN as f64).abs() < 0.02, "measured {mean}");
    }

    #[test]
    fn noise_textures_tile_across_the_unit_square() {
        for (name, params) in [
            ("fbm", "{}"),
            ("ridged", "{\"scale\": 3}"),
            ("worley", "{}"),
            ("perlin", "{}"),
        ] {
            let g = gen(name, params).unwrap();
            for k in 0..20 {
                let t = k as f32 / 20.0;
                let (a, b) = (
                    g.eval(Vec2::new(0.0, t), 1e-4),
                    g.eval(Vec2::new(1.0, t), 1e-4),
                );
                assert!(
                    (a - b).abs().max_element() < 1e-4,
                    "{name} seams at u = 0/1"
                );
                let (a, b) = (
                    g.eval(Vec2::new(t, 0.0), 1e-4),
                    g.eval(Vec2::new(t, 1.0), 1e-4),
                );
                assert!(
                    (a - b).abs().max_element() < 1e-4,
                    "{name} seams at v = 0/1"
                );
            }
        }
    }

    #[test]
    fn unknown_generators_and_bad_parameters_are_named() {
        let err = format!("{:#}", gen("plasma", "{}").unwrap_err());
        assert!(
            err.contains("plasma") && err.contains("fbm, ridged, worley"),
            "{err}"
        );
        let err = format!("{:#}", gen("fbm", "{\"octaves\": 40}").unwrap_err());
        assert!(
            err.contains("octaves = 40") && err.contains("[1, 16]"),
            "{err}"
        );
        let err = format!("{:#}", gen("fbm", "{\"octave\": 4}").unwrap_err());
        assert!(err.contains("unknown field `octave`"), "{err}");
        let err = format!(
            "{:#}",
            gen("checker", "{\"colors\": [[0, 0, 0], [2, 0, 0]]}").unwrap_err()
        );
        assert!(err.contains("colors = 2"), "{err}");
        let err = format!(
            "{:#}",
            gen("normal_from", "{\"source\": {\"generator\": \"nope\"}}").unwrap_err()
        );
        assert!(err.contains("nope"), "{err}");
        assert!(gen(
            "normal_from",
            "{\"source\": {\"generator\": \"fbm\", \"params\": {\"octaves\": 3}}, \"strength\": 2}"
        )
        .is_ok());
        assert!(gen("stripes", "{\"stripes\": 5, \"axis\": \"v\"}").is_ok());
        // A parameter another generator takes: named, with the ones this one takes.
        let err = format!("{:#}", gen("checker", "{\"axis\": \"v\"}").unwrap_err());
        assert!(
            err.contains("`axis`: checker takes squares, colors"),
            "{err}"
        );
        let err = format!("{:#}", gen("worley", "{\"cells\": 2.5}").unwrap_err());
        assert!(err.contains("cells must be a whole number"), "{err}");
    }

    #[test]
    fn checker_alternates_and_normal_maps_point_up_on_flat_input() {
        let g = gen("checker", "{\"squares\": 2}").unwrap();
        assert_eq!(g.eval(Vec2::new(0.25, 0.25), 0.01), Vec3::ZERO);
        assert_eq!(g.eval(Vec2::new(0.75, 0.25), 0.01), Vec3::ONE);
        let flat = gen("normal_from", "{\"source\": {\"generator\": \"checker\", \"params\": {\"colors\": [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]]}}}").unwrap();
        assert_eq!(
            flat.eval(Vec2::new(0.3, 0.6), 0.01),
            Vec3::new(0.5, 0.5, 1.0)
        );
    }
}
