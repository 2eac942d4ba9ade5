//! `lodplan bench`: timings that belong in a benchmark, never in a test. Medians over repeated
//! runs, ratios against the peer measured in the same run.

mod bandwidth;
mod cycles;
mod demo;
mod peers;
mod prepass;
mod sqrt3;
mod synth;
mod terrain;
mod tiles;

use anyhow::Result;
use serde::Serialize;
use std::path::Path;

/// Which measurements to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    /// Prepass stages on both backends.
    Prepass,
    /// Native sqrt(3) throughput on one core and on all cores.
    Sqrt3,
    /// Procedural texture synthesis throughput.
    Synth,
    /// Native sqrt(3) against OpenMesh's Sqrt3T and OpenSubdiv's Loop, one core.
    Subdiv,
    /// Terrain meshes: the lattice against sqrt(3)'s steps and OpenSubdiv's Loop, one core.
    Terrain,
    /// A terrain bake whole and in tiles: time and peak resident memory.
    Tiles,
    /// Blender Cycles' render time and noise floor per sample count (needs Blender; not in
    /// `all`).
    Cycles,
    /// `lodplan demo` as its own process, beside `--baseline` (an earlier build) in the same
    /// run: wall time and peak resident memory (not in `all`).
    Demo,
    /// Every suite but `cycles` and `demo`.
    All,
}

#[derive(Debug, Default, Serialize)]
struct Report {
    /// One-thread memory copy speed, the ceiling the throughputs are held against.
    #[serde(skip_serializing_if = "Option::is_none")]
    copy_bandwidth: Option<bandwidth::Bandwidth>,
    #[serde(skip_serializing_if = "Option::is_none")]
    prepass: Option<prepass::PrepassReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sqrt3: Option<Vec<sqrt3::Sqrt3Row>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    synth: Option<Vec<synth::SynthRow>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    subdiv: Option<Vec<peers::PeerRow>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    terrain: Option<Vec<terrain::TerrainRow>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tiles: Option<Vec<tiles::TilesRow>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cycles: Option<Vec<cycles::CyclesRow>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    demo: Option<Vec<demo::DemoRow>>,
}

pub(super) fn run_bench(
    suite: Suite,
    runs: usize,
    baseline: Option<&Path>,
    json: Option<&Path>,
) -> Result<()> {
    if baseline.is_some() && suite != Suite::Demo {
        anyhow::bail!("--baseline is a binary to run the demo beside: it needs `bench demo`");
    }
    let runs = runs.max(1);
    let mut report = Report::default();
    if matches!(suite, Suite::Prepass | Suite::All) {
        report.prepass = Some(prepass::run(runs)?);
    }
    if !matches!(
        suite,
        Suite::Prepass | Suite::Tiles | Suite::Cycles | Suite::Demo
    ) {
        report.copy_bandwidth = Some(bandwidth::measure(runs));
    }
    let copy = report.copy_bandwidth;
    if matches!(suite, Suite::Sqrt3 | Suite::All) {
        report.sqrt3 = Some(sqrt3::run(runs, copy)?);
    }
    if matches!(suite, Suite::Synth | Suite::All) {
        report.synth = Some(synth::run(runs, copy)?);
    }
    if matches!(suite, Suite::Subdiv | Suite::All) {
        report.subdiv = Some(peers::run(runs)?);
    }
    if matches!(suite, Suite::Terrain | Suite::All) {
        report.terrain = Some(terrain::run(runs, copy)?);
    }
    if matches!(suite, Suite::Tiles | Suite::All) {
        report.tiles = Some(tiles::run(runs)?);
    }
    if suite == Suite::Cycles {
        report.cycles = Some(cycles::run(runs)?);
    }
    if suite == Suite::Demo {
        report.demo = Some(demo::run(runs, baseline)?);
    }
    if let Some(path) = json {
        super::write_json(path, &report)?;
        println!("written to {}", path.display());
    }
    Ok(())
}

/// The median of `values` (the mean of the middle two for an even count).
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
fn progress(len: usize) -> Result<indicatif::ProgressBar> {
    Ok(
        indicatif::ProgressBar::new(len as u64).with_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} runs {msg}")?,
        ),
    )
}
