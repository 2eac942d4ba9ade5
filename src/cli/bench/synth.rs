//! Texture synthesis throughput in megatexels per second, one thread and all threads.

use super::{median, progress};
use crate::texture::{synthesize, Generator};
use anyhow::{Context, Result};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub(super) struct SynthRow {
    generator: String,
    size: u32,
    threads: usize,
    median_ms: f64,
    megatexels_per_second: f64,
}

pub(super) fn run(runs: usize) -> Result<Vec<SynthRow>> {
    let cases = [
        ("fbm", r#"{"octaves": 6}"#),
        ("ridged", r#"{"octaves": 5}"#),
        ("worley", r#"{"cells": 24}"#),
        ("marble", r#"{}"#),
        ("checker", r#"{"squares": 8}"#),
    ];
    let size = 512u32;
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads: Vec<usize> = if all > 1 { vec![1, all] } else { vec![1] };
    let bar = progress(cases.len() * threads.len() * (runs + 1))?;
    let mut rows = Vec::new();
    for (name, params) in cases {
        let params: serde_json::Map<String, serde_json::Value> = serde_json::from_str(params)?;
        let generator = Generator::parse(name, &params)?;
        for &n in &threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .context("cannot build a thread pool")?;
            let mut times = Vec::new();
            for run in 0..=runs {
                let start = Instant::now();
                pool.install(|| synthesize(&generator, size, size, &|| {}))?;
                if run > 0 {
                    times.push(start.elapsed().as_secs_f64() * 1e3);
                }
                bar.inc(1);
            }
            let median_ms = median(times);
            rows.push(SynthRow {
                generator: name.to_string(),
                size,
                threads: n,
                median_ms,
                megatexels_per_second: (size * size) as f64 / 1e6 / (median_ms / 1e3),
            });
        }
    }
    bar.finish_and_clear();
    println!(
        "{:<10} {:>9} {:>7} {:>10} {:>10}   (each texel: {} samples)",
        "synthesis",
        "size",
        "threads",
        "median ms",
        "Mtexel/s",
        crate::texture::SUPERSAMPLES * crate::texture::SUPERSAMPLES
    );
    for r in &rows {
        println!(
            "{:<10} {:>9} {:>7} {:>10.1} {:>10.2}",
            r.generator,
            format!("{0}x{0}", r.size),
            r.threads,
            r.median_ms,
            r.megatexels_per_second
        );
    }
    Ok(rows)
}
