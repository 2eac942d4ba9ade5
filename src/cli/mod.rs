//! The `lodplan` command line.

mod bake;
mod bench;
mod plan;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

pub use plan::{plan_loaded, plan_scene, PlanOptions};

#[derive(Debug, Parser)]
#[command(
    name = "lodplan",
    version,
    about = "Plans the detail of precomputed content from a rasterization prepass"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the prepass on a scene and print (and write) the plan.
    Plan {
        /// Scene description (JSON).
        scene: PathBuf,
        /// Where to write the plan JSON.
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[command(flatten)]
        options: PlanOptions,
    },
    /// Plan, then write the planned terrain meshes (OBJ + PLY), a uniform reference and a manifest.
    Bake {
        /// Scene description (JSON).
        scene: PathBuf,
        #[command(flatten)]
        options: bake::BakeOptions,
    },
    /// Plan the bundled demo scene (terrain_fixtures/demo/scene.json).
    Demo {
        /// Where to write the plan JSON.
        #[arg(short, long, default_value = "out/demo/plan.json")]
        output: PathBuf,
        #[command(flatten)]
        options: PlanOptions,
    },
    /// Measure the prepass and sqrt(3) subdivision (medians over repeated runs).
    Bench {
        /// What to measure.
        #[arg(value_enum, default_value_t = bench::Suite::All)]
        suite: bench::Suite,
        /// Repetitions per configuration.
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Also write the measurements as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

/// The bundled default scene.
pub fn demo_scene_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/demo/scene.json")
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Plan {
            scene,
            output,
            options,
        } => plan::run_plan(&scene, output.as_deref(), &options),
        Command::Demo { output, options } => {
            plan::run_plan(&demo_scene_path(), Some(&output), &options)
        }
        Command::Bake { scene, options } => bake::run_bake(&scene, &options),
        Command::Bench { suite, runs, json } => bench::run_bench(suite, runs, json.as_deref()),
    }
}
