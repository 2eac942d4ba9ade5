//! Blender Cycles as the referee of a whole sweep: bakes a scene's default plan and uniform
//! subdivision at every level up to the reference, renders each terrain in Cycles with
//! `scripts/cycles_render.py` (same normal map, sun and seed: two meshes differ only in
//! geometry), and reports each one's Cycles MSE against the reference with the plan's
//! geometry ratio at equal error (uniform's triangles at the plan's MSE, log-log between the
//! two levels that bracket it), as `lodplan compare` does with its own renderer. Writes
//! `cycles.md`, `cycles.json` and the chart `cycles_geometry_vs_error.{png,svg}` into OUT.
//!
//! ```sh
//! cargo build --release
//! cargo run --release --example cycles_sweep -- SCENE OUT [REFERENCE_LEVEL]
//! ```
//!
//! The reference is uniform at REFERENCE_LEVEL, by default the level the plan's bake writes as
//! its uniform reference (the first as fine as every planned region, as `compare` picks it).
//! The bakes use the CPU prepass and the `lodplan` binary beside this example's
//! (`target/release/lodplan`); only the scene's first terrain is counted.

use anyhow::{bail, ensure, Context, Result};
use lodplan::bake::Manifest;
use lodplan::eval::chart::{Chart, Scale, Series};
use lodplan::eval::compare::cost_at_error;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// One mesh rendered in Cycles.
#[derive(Debug, Clone, Serialize)]
struct Rendered {
    label: String,
    triangles: u64,
    mse: f64,
}

/// What the sweep reports.
#[derive(Debug, Serialize)]
struct Sweep {
    scene: String,
    reference_level: u32,
    reference_triangles: u64,
    plan: Rendered,
    uniform: Vec<Rendered>,
    /// Uniform's triangles at the plan's MSE, log-log between the levels that bracket it.
    uniform_triangles_at_plan_error: Option<f64>,
    geometry_ratio: Option<f64>,
    /// When the plan is closer than every uniform level below the reference: the finest of
    /// them over the plan's triangles, a lower bound of the ratio.
    geometry_ratio_at_least: Option<f64>,
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (scene, out, reference_level) = match args.as_slice() {
        [scene, out] => (scene, out, None),
        [scene, out, level] => (
            scene,
            out,
            Some(level.parse::<u32>().context("REFERENCE_LEVEL")?),
        ),
        _ => bail!("usage: cycles_sweep SCENE OUT [REFERENCE_LEVEL]"),
    };
    let (scene, out) = (PathBuf::from(scene), PathBuf::from(out));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let lodplan = lodplan_binary()?;

    // The plan, with the uniform reference a default bake writes beside it.
    let planned = out.join("bake-planned");
    bake(&lodplan, &scene, &planned, &[])?;
    let plan_manifest = Manifest::load(&planned)?;
    let terrain = (plan_manifest.objects.iter())
        .find(|o| o.uniform.is_some())
        .context("the scene has no terrain")?;
    let top = reference_level.unwrap_or(terrain.uniform.as_ref().expect("found so").level);
    let uniform_bake = |level: u32| -> Result<(PathBuf, u64)> {
        let dir = out.join(format!("bake-uniform-{level}"));
        bake(&lodplan, &scene, &dir, &["--uniform", &level.to_string()])?;
        let manifest = Manifest::load(&dir)?;
        let uniform = (manifest.objects.iter())
            .find_map(|o| o.uniform.as_ref())
            .context("no uniform mesh in the bake")?;
        Ok((dir, uniform.triangles as u64))
    };
    let (reference_dir, reference_triangles) = match reference_level {
        Some(level) => uniform_bake(level)?,
        None => (
            planned.clone(),
            terrain.uniform.as_ref().expect("found so").triangles as u64,
        ),
    };
    let reference = cycles(
        &scene,
        &reference_dir,
        "uniform",
        &out.join("reference.png"),
    )?;

    let score = |label: String, triangles: u64, image: &image::RgbImage| Rendered {
        mse: lodplan::eval::mse(&reference, image),
        label,
        triangles,
    };
    let plan_image = cycles(&scene, &planned, "planned", &out.join("plan.png"))?;
    let plan = score("plan".into(), terrain.triangles as u64, &plan_image);
    let mut uniform = Vec::new();
    for level in 0..top {
        let (dir, triangles) = uniform_bake(level)?;
        let png = out.join(format!("uniform-{level}.png"));
        let image = cycles(&scene, &dir, "uniform", &png)?;
        uniform.push(score(format!("uniform-{level}"), triangles, &image));
        eprintln!("uniform {level}: {triangles} triangles");
    }
    let curve: Vec<(f64, f64)> = (uniform.iter())
        .map(|r| (r.triangles as f64, r.mse))
        .collect();
    let at_plan_error = cost_at_error(&curve, plan.mse);
    let finest_beaten = (uniform.last()).filter(|finest| finest.mse > plan.mse);
    let sweep = Sweep {
        geometry_ratio_at_least: finest_beaten.map(|f| f.triangles as f64 / plan.triangles as f64),
        scene: scene.display().to_string(),
        reference_level: top,
        reference_triangles,
        geometry_ratio: at_plan_error.map(|t| t / plan.triangles as f64),
        uniform_triangles_at_plan_error: at_plan_error,
        plan,
        uniform,
    };
    let json = serde_json::to_string_pretty(&sweep)?;
    std::fs::write(out.join("cycles.json"), json).context("cannot write cycles.json")?;
    let report = markdown(&sweep);
    std::fs::write(out.join("cycles.md"), &report).context("cannot write cycles.md")?;
    chart(&sweep, &out)?;
    print!("{report}");
    Ok(())
}

/// `target/release/lodplan` beside `target/release/examples/cycles_sweep`.
fn lodplan_binary() -> Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .context("no target folder")?;
    let binary = dir.join("lodplan");
    ensure!(
        binary.is_file(),
        "{} is missing: run `cargo build --release` first",
        binary.display()
    );
    Ok(binary)
}

fn bake(lodplan: &Path, scene: &Path, out: &Path, extra: &[&str]) -> Result<()> {
    let output = Command::new(lodplan)
        .arg("bake")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(["--backend", "cpu", "--force"])
        .args(extra)
        .output()
        .context("cannot run lodplan")?;
    ensure!(
        output.status.success(),
        "lodplan bake {} failed:\n{}",
        scene.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    Ok(())
}

/// `scripts/cycles_render.py` on `bake`'s `mesh` (planned or uniform), written to `png`.
fn cycles(scene: &Path, bake: &Path, mesh: &str, png: &Path) -> Result<image::RgbImage> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/cycles_render.py");
    let output = Command::new("blender")
        .args(["-b", "--factory-startup", "-noaudio", "-P"])
        .arg(&script)
        .arg("--")
        .arg("--scene")
        .arg(scene)
        .arg("--bake")
        .arg(bake)
        .args(["--mesh", mesh])
        .arg("--out")
        .arg(png)
        .output()
        .context("cannot run blender (Debian package `blender`)")?;
    ensure!(
        output.status.success() && png.is_file(),
        "blender failed on {}:\n{}",
        bake.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    Ok(image::open(png)
        .with_context(|| format!("cannot read {}", png.display()))?
        .to_rgb8())
}

fn markdown(s: &Sweep) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Cycles sweep: {}\n", s.scene);
    let _ = writeln!(
        md,
        "Reference: uniform level {} ({} triangles), rendered in Cycles like every row.\n",
        s.reference_level, s.reference_triangles
    );
    let _ = writeln!(md, "| mesh | triangles | Cycles MSE |\n|---|---:|---:|");
    for r in s.uniform.iter().chain(std::iter::once(&s.plan)) {
        let _ = writeln!(md, "| {} | {} | {:.3} |", r.label, r.triangles, r.mse);
    }
    match (s.uniform_triangles_at_plan_error, s.geometry_ratio) {
        (Some(t), Some(ratio)) => {
            let _ = writeln!(
                md,
                "\nUniform at the plan's Cycles MSE: {t:.0} triangles (log-log between the \
                 bracketing levels): the plan needs **{ratio:.2}x** less geometry."
            );
        }
        _ => match s.geometry_ratio_at_least {
            Some(ratio) => {
                let _ = writeln!(
                    md,
                    "\nThe plan is closer than every uniform level below the reference: it \
                     needs more than **{ratio:.2}x** less geometry."
                );
            }
            None => {
                let _ = writeln!(md, "\nNo two uniform levels bracket the plan's Cycles MSE.");
            }
        },
    }
    md
}

fn chart(s: &Sweep, out: &Path) -> Result<()> {
    let uniform: Vec<(f64, f64)> = (s.uniform.iter())
        .map(|r| (r.mse, r.triangles as f64))
        .collect();
    Chart {
        title: "Terrain geometry against Cycles image error",
        x_label: "Cycles MSE against the reference",
        y_label: "triangles",
        series: vec![
            Series {
                name: "uniform",
                points: uniform,
            },
            Series {
                name: "plan",
                points: vec![(s.plan.mse, s.plan.triangles as f64)],
            },
        ],
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        pareto: true,
    }
    .write(out, "cycles_geometry_vs_error")
}
