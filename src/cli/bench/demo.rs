//! `lodplan demo` as a user runs it, beside a baseline binary (an earlier build, `--baseline`)
//! in the same run: every run its own process, the two binaries alternating, so both meet the
//! same machine. Wall time and peak resident memory, read from `/proc/PID/status` while the
//! process runs, so that any build can be measured whatever it reports of itself. Medians, and
//! this build's over the baseline's.

use super::median;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug, Serialize)]
pub(super) struct DemoRow {
    binary: PathBuf,
    median_s: f64,
    /// Median peak resident memory, MB.
    peak_mb: f64,
    /// The baseline's median time over this row's: how many times faster this row runs (this
    /// build's row, with a baseline).
    #[serde(skip_serializing_if = "Option::is_none")]
    speed_vs_baseline: Option<f64>,
    /// This row's peak over the baseline's (this build's row, with a baseline).
    #[serde(skip_serializing_if = "Option::is_none")]
    peak_vs_baseline: Option<f64>,
}

pub(super) fn run(runs: usize, baseline: Option<&Path>) -> Result<Vec<DemoRow>> {
    let this = std::env::current_exe().context("cannot find the lodplan binary")?;
    let mut binaries = vec![this];
    if let Some(baseline) = baseline {
        if !baseline.is_file() {
            bail!("the baseline binary {} does not exist", baseline.display());
        }
        binaries.push(baseline.to_path_buf());
    }
    let work = std::env::temp_dir().join(format!("lodplan-bench-demo-{}", std::process::id()));
    let progress = super::progress(runs * binaries.len())?;
    let mut samples = vec![(Vec::new(), Vec::new()); binaries.len()];
    for _ in 0..runs {
        for (binary, (times, peaks)) in binaries.iter().zip(&mut samples) {
            progress.set_message(binary.display().to_string());
            let (seconds, peak) = measured(binary, &work)?;
            times.push(seconds);
            peaks.push(peak as f64 / 1e6);
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    let _ = std::fs::remove_dir_all(&work);
    let mut rows: Vec<DemoRow> = (binaries.into_iter().zip(samples))
        .map(|(binary, (times, peaks))| DemoRow {
            binary,
            median_s: median(times),
            peak_mb: median(peaks),
            speed_vs_baseline: None,
            peak_vs_baseline: None,
        })
        .collect();
    if let [this, baseline] = &mut rows[..] {
        this.speed_vs_baseline = Some(baseline.median_s / this.median_s);
        this.peak_vs_baseline = Some(this.peak_mb / baseline.peak_mb);
    }
    println!(
        "{:>9} {:>8} {:>14} {:>14}  binary",
        "median s", "peak MB", "speed vs base", "peak vs base"
    );
    let ratio = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}x"));
    for row in &rows {
        println!(
            "{:>9.1} {:>8.0} {:>14} {:>14}  {}",
            row.median_s,
            row.peak_mb,
            ratio(row.speed_vs_baseline),
            ratio(row.peak_vs_baseline),
            row.binary.display()
        );
    }
    Ok(rows)
}

/// One `BINARY demo --out WORK` run: its wall time (s) and its peak resident memory (bytes).
/// Its messages go to a file beside `WORK` (a pipe nobody reads could fill and stall it).
fn measured(binary: &Path, work: &Path) -> Result<(f64, u64)> {
    let log_path = work.with_extension("log");
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("cannot create {}", log_path.display()))?;
    let start = Instant::now();
    let mut child = Command::new(binary)
        .arg("demo")
        .arg("--out")
        .arg(work)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .with_context(|| format!("cannot run {}", binary.display()))?;
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    let done = loop {
        // The high-water mark only grows; once the process has exited it is gone, so the last
        // reading stands (the peak comes mid-run, the reference's mesh and tracer).
        let reading = std::fs::read_to_string(&status).unwrap_or_default();
        if let Some(bytes) = crate::bake::vm_hwm_bytes(&reading) {
            peak = peak.max(bytes);
        }
        if let Some(done) = child.try_wait()? {
            break done;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let seconds = start.elapsed().as_secs_f64();
    let messages = std::fs::read_to_string(&log_path).unwrap_or_default();
    let _ = std::fs::remove_file(&log_path);
    if !done.success() {
        bail!("{} demo failed ({done}): {messages}", binary.display());
    }
    Ok((seconds, peak))
}
