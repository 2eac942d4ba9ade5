//! The `lodplan` command line.

mod bake;
mod bench;
mod compare;
mod demo;
mod layout;
mod plan;
mod referee;
mod render;
mod report_html;
mod stability;
mod subdivide;

use crate::atomic_file::write_json;
use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

pub use bake::{bake_planned, plan_for_bake, BakeOptions};
pub use compare::{compare_scene, CompareOptions};
pub use layout::LayoutOptions;
pub use plan::{plan_scene, PlanOptions};

#[derive(Debug, Parser)]
#[command(
    name = "lodplan",
    version,
    about = "Plans the detail of precomputed content from a rasterization prepass"
)]
/// The command line.
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// lodplan's subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the prepass on a scene and print (and write) the plan.
    Plan {
        /// Scene description (JSON), or a glTF 2.0 file (.gltf, .glb) whose cameras are the views.
        scene: PathBuf,
        /// Where to write the plan JSON.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// How to plan.
        #[command(flatten)]
        options: PlanOptions,
        /// How to cut the bake into shards.
        #[command(flatten)]
        sharding: plan::ShardOptions,
    },
    /// Plan, then write the planned terrain meshes (OBJ + PLY), a uniform reference and a manifest.
    Bake {
        /// Scene description (JSON), or a glTF 2.0 file (.gltf, .glb) whose cameras are the views.
        scene: PathBuf,
        /// How to plan and bake.
        #[command(flatten)]
        options: bake::BakeOptions,
    },
    /// Merge the shards a sharded bake wrote into its directory (`bake --shard K/N`): checks that
    /// every shard is there, from the same plan and complete, then writes the bake's manifest.
    Merge {
        /// The bake directory the shards wrote into.
        dir: PathBuf,
    },
    /// Render a scene with the textures and terrain of a `bake` directory (the evaluation
    /// renderer, from the first camera) to a PNG.
    Render {
        /// Scene description (JSON), or a glTF 2.0 file (.gltf, .glb) whose cameras are the views.
        scene: PathBuf,
        /// A directory written by `lodplan bake`.
        #[arg(long)]
        bake: PathBuf,
        /// Render this size, WIDTHxHEIGHT, instead of the scene's.
        #[arg(long, value_parser = compare::parse_resolution)]
        render: Option<crate::scene::Resolution>,
        /// Which renderer family draws it, and how many rays.
        #[command(flatten)]
        referee: referee::RefereeOptions,
        /// The image (PNG).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Bake, render and measure uniform subdivision and the plan at several targets against a
    /// reference: compare.json, compare.md, charts (PNG + SVG) and images.
    Compare {
        /// Scene description (JSON), or a glTF 2.0 file (.gltf, .glb) whose cameras are the views.
        scene: PathBuf,
        /// What to sweep.
        #[command(flatten)]
        options: compare::CompareOptions,
    },
    /// Plan, bake and compare the bundled scene (terrain_fixtures/demo/scene.json, embedded in the binary), small by
    /// default (640x360, 1024 reference textures); `--full` uses the scene's own sizes.
    Demo {
        /// Output directory (replaced if it exists).
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// The scene's own render size (1920x1080) and 4096 reference textures: minutes more.
        #[arg(long)]
        full: bool,
        /// Rasterizer: a hardware GPU when one opens, else the CPU (auto); the GPU, lavapipe too, or fail (gpu); the CPU (cpu).
        #[arg(long, value_enum, default_value_t = crate::prepass::BackendChoice::Auto)]
        backend: crate::prepass::BackendChoice,
    },
    /// Sweep camera perturbations, grazing angles, raster sizes and an animation, and measure
    /// how much the plan moves: stability.json and charts (PNG + SVG).
    Stability {
        /// Scene description (JSON), or a glTF 2.0 file (.gltf, .glb) whose cameras are the views.
        scene: PathBuf,
        /// What to sweep and how to plan.
        #[command(flatten)]
        options: stability::StabilityOptions,
    },
    /// Subdivide any OBJ with any scheme and write the result (OBJ with normals, UVs when the
    /// mesh has no UV seams).
    Subdivide {
        /// Input mesh (OBJ).
        input: PathBuf,
        /// Subdivision scheme.
        #[arg(long, value_enum, default_value_t = crate::subdiv::Scheme::Sqrt3)]
        scheme: crate::subdiv::Scheme,
        /// Subdivision steps.
        #[arg(long)]
        steps: u32,
        /// Output mesh (OBJ).
        #[arg(short, long)]
        output: PathBuf,
        /// Repair what can be repaired (degenerate and duplicate faces, isolated vertices,
        /// inconsistent winding) instead of refusing the mesh.
        #[arg(long)]
        repair: bool,
    },
    /// Measure the prepass and sqrt(3) subdivision (medians over repeated runs).
    Bench {
        /// What to measure.
        #[arg(value_enum, default_value_t = bench::Suite::All)]
        suite: bench::Suite,
        /// Repetitions per configuration.
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// `demo` only: another lodplan binary (an earlier build) to run the demo beside.
        #[arg(long)]
        baseline: Option<PathBuf>,
        /// Also write the measurements as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

/// MB as every report prints it: 10^6 bytes.
fn megabytes(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

/// Runs one command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Plan {
            scene,
            output,
            options,
            sharding,
        } => plan::run_plan(&scene, output.as_deref(), &options, &sharding),
        Command::Merge { dir } => bake::run_merge(&dir),
        Command::Render {
            scene,
            bake,
            render: size,
            referee,
            output,
        } => render::run_render(&scene, &bake, size, &referee, &output),
        Command::Compare { scene, options } => compare::compare_scene(&scene, &options).map(|_| ()),
        Command::Demo { out, full, backend } => compare::run_demo(out, full, backend),
        Command::Bake { scene, options } => bake::run_bake(&scene, &options),
        Command::Stability { scene, options } => stability::run_stability(&scene, &options),
        Command::Subdivide {
            input,
            scheme,
            steps,
            output,
            repair,
        } => subdivide::run_subdivide(&input, scheme, steps, &output, repair),
        Command::Bench {
            suite,
            runs,
            baseline,
            json,
        } => bench::run_bench(suite, runs, baseline.as_deref(), json.as_deref()),
    }
}
