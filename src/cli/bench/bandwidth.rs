//! The machine's memory copy speed on one thread, measured in the same run as the figures held
//! against it: the ceiling for work that writes its output once (a subdivision step, a texture).

use super::median;
use serde::Serialize;
use std::time::Instant;

/// Bytes copied per run: far past the caches.
const COPY_BYTES: usize = 256 << 20;

/// One-thread memory copy speed.
#[derive(Debug, Clone, Copy, Serialize)]
pub(super) struct Bandwidth {
    bytes: usize,
    median_ms: f64,
    /// Bytes copied (each read once and written once) per second, in GB/s.
    pub gigabytes_per_second: f64,
}

impl Bandwidth {
    /// What fraction of the copy speed `bytes_per_second` of output is.
    pub fn fraction(&self, bytes_per_second: f64) -> f64 {
        bytes_per_second / (self.gigabytes_per_second * 1e9)
    }
}

/// Copies [`COPY_BYTES`] `runs` times after a warm-up; the median.
pub(super) fn measure(runs: usize) -> Bandwidth {
    let source = vec![1u8; COPY_BYTES];
    let mut target = vec![0u8; COPY_BYTES];
    let mut times = Vec::new();
    for run in 0..=runs {
        let start = Instant::now();
        target.copy_from_slice(std::hint::black_box(&source));
        std::hint::black_box(&mut target);
        if run > 0 {
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    let median_ms = median(times);
    let bandwidth = Bandwidth {
        bytes: COPY_BYTES,
        median_ms,
        gigabytes_per_second: COPY_BYTES as f64 / 1e9 / (median_ms / 1e3),
    };
    println!(
        "memory copy, one thread: {:.1} GB/s ({} MiB in {:.1} ms, median)",
        bandwidth.gigabytes_per_second,
        COPY_BYTES >> 20,
        median_ms
    );
    bandwidth
}

/// A fraction of the copy speed as a percentage, `-` when it was not measured.
pub(super) fn percent(fraction: Option<f64>) -> String {
    fraction.map_or("-".into(), |f| format!("{:.1}%", 100.0 * f))
}
