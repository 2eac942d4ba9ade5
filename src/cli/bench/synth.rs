//! Texture synthesis throughput in megatexels per second, one thread and all threads: the
//! band-limited bake beside the 16-sample supersampling it replaced, measured in the same run.

use super::bandwidth::{percent, Bandwidth};
use super::{median, progress};
use crate::texture::{synthesize_filtered, Filter, Generator, SUPERSAMPLES};
use anyhow::{Context, Result};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub(super) struct SynthRow {
    generator: String,
    size: u32,
    threads: usize,
    /// Band-limited, one evaluation per texel.
    median_ms: f64,
    megatexels_per_second: f64,
    /// The supersampled peer (SUPERSAMPLES^2 samples per texel).
    supersampled_median_ms: f64,
    /// How many times faster the band-limited bake is.
    speedup: f64,
    /// Band-limited output bytes (linear RGB, 3 f32 per texel) per second over the one-thread
    /// copy speed.
    of_copy_bandwidth: Option<f64>,
}

pub(super) fn run(runs: usize, copy: Option<Bandwidth>) -> Result<Vec<SynthRow>> {
    let cases = [
        ("fbm", r#"{"octaves": 6}"#),
        ("ridged", r#"{"octaves": 5}"#),
        ("worley", r#"{"cells": 24}"#),
        ("marble", r#"{}"#),
        ("wood", r#"{}"#),
        ("checker", r#"{"squares": 8}"#),
        ("normal_from", r#"{"source": {"generator": "fbm"}}"#),
    ];
    let size = 512u32;
    let texel_bytes = (size * size) as usize * std::mem::size_of::<glam::Vec3>();
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads: Vec<usize> = if all > 1 { vec![1, all] } else { vec![1] };
    let bar = progress(2 * cases.len() * threads.len() * (runs + 1))?;
    let mut rows = Vec::new();
    for (name, params) in cases {
        let params: serde_json::Map<String, serde_json::Value> = serde_json::from_str(params)?;
        let generator = Generator::parse(name, &params)?;
        for &n in &threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .context("cannot build a thread pool")?;
            let time = |filter: Filter| -> Result<f64> {
                let mut times = Vec::new();
                for run in 0..=runs {
                    let start = Instant::now();
                    pool.install(|| synthesize_filtered(&generator, size, size, filter, &|| {}))?;
                    if run > 0 {
                        times.push(start.elapsed().as_secs_f64() * 1e3);
                    }
                    bar.inc(1);
                }
                Ok(median(times))
            };
            let median_ms = time(Filter::BandLimited)?;
            let supersampled_median_ms = time(Filter::Supersampled(SUPERSAMPLES))?;
            rows.push(SynthRow {
                generator: name.to_string(),
                size,
                threads: n,
                median_ms,
                megatexels_per_second: (size * size) as f64 / 1e6 / (median_ms / 1e3),
                supersampled_median_ms,
                speedup: supersampled_median_ms / median_ms,
                of_copy_bandwidth: copy.map(|c| c.fraction(texel_bytes as f64 / (median_ms / 1e3))),
            });
        }
    }
    bar.finish_and_clear();
    println!(
        "{:<12} {:>9} {:>7} {:>10} {:>10} {:>14} {:>8} {:>9}",
        "synthesis",
        "size",
        "threads",
        "median ms",
        "Mtexel/s",
        format!("{} samples ms", SUPERSAMPLES * SUPERSAMPLES),
        "ratio",
        "of copy"
    );
    for r in &rows {
        println!(
            "{:<12} {:>9} {:>7} {:>10.1} {:>10.2} {:>14.1} {:>7.1}x {:>8}",
            r.generator,
            format!("{0}x{0}", r.size),
            r.threads,
            r.median_ms,
            r.megatexels_per_second,
            r.supersampled_median_ms,
            r.speedup,
            percent(r.of_copy_bandwidth)
        );
    }
    Ok(rows)
}
