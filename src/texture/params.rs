//! Generator parameters, read one way for every generator: each parameter is named with its
//! default and its range, and a parameter the generator does not take is an error that lists
//! the ones it does. (serde's `deny_unknown_fields` does not combine with flattened shared
//! groups such as the noise parameters, which several generators take.)

use anyhow::{bail, Context, Result};
use glam::Vec3;
use serde_json::{Map, Value};

/// Shared by the noise-based generators: frequency, octaves, and the seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseParams {
    /// Lattice periods across the unit square (an integer, so the texture tiles).
    pub scale: u32,
    /// Octaves of fBm.
    pub octaves: u32,
    /// Amplitude ratio between successive octaves.
    pub gain: f32,
    /// Frequency ratio between successive octaves (an integer, so every octave tiles).
    pub lacunarity: u32,
    /// Permutes the noise lattice.
    pub seed: u32,
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self {
            scale: 4,
            octaves: 6,
            gain: 0.5,
            lacunarity: 2,
            seed: 0,
        }
    }
}

/// The parameters of one generator, and which of them it has read.
pub(super) struct Params<'a> {
    generator: &'a str,
    map: &'a Map<String, Value>,
    taken: Vec<&'static str>,
}

impl<'a> Params<'a> {
    /// The parameters `map` of `generator`.
    pub fn new(generator: &'a str, map: &'a Map<String, Value>) -> Self {
        Self {
            generator,
            map,
            taken: Vec::new(),
        }
    }

    fn get(&mut self, key: &'static str) -> Option<&'a Value> {
        self.taken.push(key);
        self.map.get(key)
    }

    /// Whether the scene gave `key` (without taking it).
    pub fn has(&self, key: &str) -> bool {
        self.map.contains_key(key)
    }

    /// A whole number in `[lo, hi]`.
    pub fn whole(&mut self, key: &'static str, default: u32, lo: u32, hi: u32) -> Result<u32> {
        let Some(value) = self.get(key) else {
            return Ok(default);
        };
        let n = value
            .as_u64()
            .with_context(|| format!("{key} must be a whole number, not {value}"))?;
        if n < lo as u64 || n > hi as u64 {
            bail!("parameter {key} = {n} is outside [{lo}, {hi}]");
        }
        Ok(n as u32)
    }

    /// A number in `[lo, hi]`.
    pub fn number(&mut self, key: &'static str, default: f32, lo: f32, hi: f32) -> Result<f32> {
        let value = match self.get(key) {
            None => default,
            Some(v) => v
                .as_f64()
                .with_context(|| format!("{key} must be a number, not {v}"))?
                as f32,
        };
        check_range(key, value, lo, hi)?;
        Ok(value)
    }

    /// One of `options` (the first is the default).
    pub fn choice(&mut self, key: &'static str, options: &[&'static str]) -> Result<&'static str> {
        let Some(value) = self.get(key) else {
            return Ok(options[0]);
        };
        (options.iter().find(|o| value.as_str() == Some(o)))
            .copied()
            .with_context(|| format!("{key} must be one of {options:?}, not {value}"))
    }

    /// `colors`: two linear-RGB colours, each channel in [0, 1]; black and white by default.
    pub fn colors(&mut self) -> Result<[Vec3; 2]> {
        let Some(value) = self.get("colors") else {
            return Ok([Vec3::ZERO, Vec3::ONE]);
        };
        let colors: [[f32; 3]; 2] = serde_json::from_value(value.clone())
            .context("colors must be two [r, g, b] triples")?;
        for c in colors.iter().flatten() {
            check_range("colors", *c, 0.0, 1.0)?;
        }
        Ok(colors.map(Vec3::from))
    }

    /// The noise group: `scale`, `octaves`, `gain`, `lacunarity`, `seed`.
    pub fn noise(&mut self) -> Result<NoiseParams> {
        let d = NoiseParams::default();
        let noise = NoiseParams {
            scale: self.whole("scale", d.scale, 1, 4096)?,
            octaves: self.whole("octaves", d.octaves, 1, 16)?,
            gain: self.number("gain", d.gain, 0.0, 1.0)?,
            lacunarity: self.whole("lacunarity", d.lacunarity, 2, 4)?,
            seed: self.whole("seed", d.seed, 0, u32::MAX)?,
        };
        let top = noise.scale as f64 * (noise.lacunarity as f64).powi(noise.octaves as i32 - 1);
        if top > (1u64 << 24) as f64 {
            bail!("scale * lacunarity^(octaves - 1) = {top} is beyond float precision");
        }
        Ok(noise)
    }

    /// A nested object (`normal_from`'s `source`).
    pub fn object(&mut self, key: &'static str, what: &str) -> Result<&'a Map<String, Value>> {
        self.get(key)
            .and_then(Value::as_object)
            .with_context(|| format!("{} needs \"{key}\": {what}", self.generator))
    }

    /// Fails on a parameter the generator did not read, naming those it takes.
    pub fn finish(self) -> Result<()> {
        if let Some(key) = self.map.keys().find(|k| !self.taken.contains(&k.as_str())) {
            bail!(
                "unknown field `{key}`: {} takes {}",
                self.generator,
                self.taken.join(", ")
            );
        }
        Ok(())
    }
}

pub(super) fn check_range(name: &str, value: f32, lo: f32, hi: f32) -> Result<()> {
    if !(value >= lo && value <= hi) {
        bail!("parameter {name} = {value} is outside [{lo}, {hi}]");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::Params;
    use serde_json::{json, Map, Value};

    fn map(v: Value) -> Map<String, Value> {
        v.as_object().unwrap().clone()
    }

    #[test]
    fn defaults_ranges_and_unknown_parameters() {
        let given = map(json!({ "cells": 12, "gain": 0.25, "extra": 1 }));
        let mut p = Params::new("demo", &given);
        assert_eq!(p.whole("cells", 16, 1, 64).unwrap(), 12);
        assert_eq!(
            p.whole("seed", 7, 0, 100).unwrap(),
            7,
            "the default when absent"
        );
        assert_eq!(p.number("gain", 0.5, 0.0, 1.0).unwrap(), 0.25);
        let err = p.finish().unwrap_err().to_string();
        assert!(
            err.contains("unknown field `extra`: demo takes cells, seed, gain"),
            "{err}"
        );

        let bad = map(json!({ "cells": 2.5, "gain": 3, "axis": "w" }));
        let mut p = Params::new("demo", &bad);
        assert!(p
            .whole("cells", 1, 1, 9)
            .unwrap_err()
            .to_string()
            .contains("whole number"));
        let err = p.number("gain", 0.5, 0.0, 1.0).unwrap_err().to_string();
        assert!(err.contains("gain = 3 is outside [0, 1]"), "{err}");
        assert!(p.choice("axis", &["u", "v"]).is_err());
    }
}
