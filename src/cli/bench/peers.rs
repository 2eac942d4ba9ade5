//! Native sqrt(3) against its peers on one core, in the same run: OpenMesh's `Sqrt3T` (1..4
//! steps) and OpenSubdiv's Loop (1..3 levels), on the 200 x 200 grid (80,000 triangles) and the
//! bunny, all smoothing. Median time, output triangles per second, peak resident memory of the
//! run (Linux `VmHWM` after resetting it through `/proc/self/clear_refs`), and the throughput
//! ratio of native over each peer. Configurations are timed in rounds (each once per round), so
//! that drift in the machine's speed does not land on one side of a ratio. Peers missing from
//! the build are skipped with a note.

use super::{median, progress};
use crate::mesh::TriMesh;
use crate::subdiv::{regular_grid, subdivide, Base, Scheme, Smoothing};
use anyhow::{Context, Result};
use glam::DVec3;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub(super) struct PeerRow {
    mesh: String,
    scheme: &'static str,
    steps: u32,
    input_triangles: usize,
    output_triangles: usize,
    median_ms: f64,
    triangles_per_second: f64,
    /// Peak resident memory during the run over the resident memory before it, MB; `null`
    /// where the kernel does not let the peak be reset.
    peak_mb: Option<f64>,
    /// Native sqrt(3)'s output triangles per second over this row's (for sqrt(3), the same
    /// steps; for Loop, native sqrt(3) at the steps with the nearest output size).
    native_ratio: f64,
}

/// Heights from a fixed hash, so smoothing has something to do.
fn grid_height(i: u32, j: u32) -> f64 {
    ((i * 7919 + j * 104_729) % 1000) as f64 / 1000.0
}

/// Kilobytes of one `/proc/self/status` field.
fn status_kb(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs `f` and returns its value and the peak resident memory above the starting point.
fn with_peak<T>(f: impl FnOnce() -> T) -> (T, Option<f64>) {
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let before = status_kb("VmRSS:");
    let value = f();
    let peak = status_kb("VmHWM:");
    let mb = match (reset, before, peak) {
        (true, Some(b), Some(p)) => Some(p.saturating_sub(b) as f64 / 1e3),
        _ => None,
    };
    (value, mb)
}

pub(super) fn run(runs: usize) -> Result<Vec<PeerRow>> {
    let demo = crate::cli::demo::DemoScene::write()?;
    let (bunny_positions, bunny_triangles, _) = TriMesh::load_obj(&demo.bunny_path())?.welded();
    let cases = [
        ("grid 200x200", regular_grid(200, grid_height)),
        ("bunny", (bunny_positions, bunny_triangles)),
    ];
    let plan: Vec<(Scheme, u32)> = [
        (Scheme::Sqrt3, 4),
        (Scheme::Sqrt3Openmesh, 4),
        (Scheme::Loop, 3),
    ]
    .into_iter()
    .filter(|&(s, _)| {
        let ok = s.is_built();
        if !ok {
            eprintln!(
                "bench subdiv: {} skipped (not built in; see docs/src/benchmarks.md)",
                s.name()
            );
        }
        ok
    })
    .flat_map(|(s, max)| (1..=max).map(move |n| (s, n)))
    .collect();
    let bar = progress(cases.len() * plan.len() * (runs + 1))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .context("cannot build a thread pool")?;
    let mut rows: Vec<PeerRow> = Vec::new();
    for (name, (positions, triangles)) in &cases {
        let base = Base {
            positions,
            triangles,
            sharp_corners: &[],
        };
        // Every configuration once per round, round after round: the machine's slow spells
        // fall on native and peers alike, so their ratio holds where their times drift.
        let mut times = vec![Vec::new(); plan.len()];
        let mut outputs = vec![0; plan.len()];
        let mut peaks: Vec<Option<f64>> = vec![None; plan.len()];
        for round in 0..=runs {
            for (i, &(scheme, steps)) in plan.iter().enumerate() {
                bar.set_message(format!("{name}, {} x{steps}", scheme.name()));
                let start = Instant::now();
                let (result, mb) = with_peak(|| {
                    pool.install(|| subdivide(scheme, &base, steps, Smoothing::Smooth))
                });
                let ms = start.elapsed().as_secs_f64() * 1e3;
                let (_, t): (Vec<DVec3>, Vec<[u32; 3]>) = result?;
                outputs[i] = t.len();
                if round > 0 {
                    times[i].push(ms);
                    peaks[i] = match (peaks[i], mb) {
                        (Some(p), Some(m)) => Some(f64::max(p, m)),
                        (p, m) => p.or(m),
                    };
                }
                bar.inc(1);
            }
        }
        let first = rows.len();
        for (i, &(scheme, steps)) in plan.iter().enumerate() {
            let median_ms = median(std::mem::take(&mut times[i]));
            rows.push(PeerRow {
                mesh: name.to_string(),
                scheme: scheme.name(),
                steps,
                input_triangles: triangles.len(),
                output_triangles: outputs[i],
                median_ms,
                triangles_per_second: outputs[i] as f64 / (median_ms / 1e3),
                peak_mb: peaks[i],
                native_ratio: f64::NAN,
            });
        }
        let native: Vec<(usize, f64)> = rows[first..]
            .iter()
            .filter(|r| r.scheme == "sqrt3")
            .map(|r| (r.output_triangles, r.triangles_per_second))
            .collect();
        for r in &mut rows[first..] {
            let nearest = native.iter().min_by(|a, b| {
                let d = |n: usize| (n as f64 / r.output_triangles as f64).ln().abs();
                d(a.0).total_cmp(&d(b.0))
            });
            r.native_ratio = nearest.map_or(f64::NAN, |n| n.1 / r.triangles_per_second);
        }
    }
    bar.finish_and_clear();
    println!(
        "{:<13} {:<15} {:>5} {:>9} {:>10} {:>10} {:>12} {:>8} {:>8}",
        "mesh",
        "scheme",
        "steps",
        "in tris",
        "out tris",
        "median ms",
        "out tris/s",
        "peak MB",
        "native/x"
    );
    for r in &rows {
        println!(
            "{:<13} {:<15} {:>5} {:>9} {:>10} {:>10.1} {:>12.3e} {:>8} {:>7.2}x",
            r.mesh,
            r.scheme,
            r.steps,
            r.input_triangles,
            r.output_triangles,
            r.median_ms,
            r.triangles_per_second,
            r.peak_mb.map_or("-".to_string(), |m| format!("{m:.1}")),
            r.native_ratio
        );
    }
    Ok(rows)
}
