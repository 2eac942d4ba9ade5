//! Plans the bundled demo scene through the library and prints what it decided: every texture's
//! planned size and the terrain's regions. `cargo run --release --example plan_demo`.

use lodplan::lod::Planner;
use lodplan::prepass::BackendChoice;
use lodplan::scene::load_scene;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/demo/scene.json");
    let scene = load_scene(&path)?;
    let planner = Planner::open(BackendChoice::Auto)?;
    if let Some(reason) = planner.fallback_reason() {
        eprintln!("no GPU, planning on the CPU: {reason}");
    }
    let plan = planner.plan(&scene)?;
    for t in &plan.textures {
        println!(
            "{:<24} {:>5} x {:<5} (reference {} x {})",
            t.name, t.width, t.height, t.reference[0], t.reference[1]
        );
    }
    for o in plan.objects.iter().filter(|o| o.leaves.is_some()) {
        let levels = o.levels();
        println!(
            "{}: {} regions, levels {}..{}",
            o.name,
            levels.len(),
            levels.iter().min().unwrap_or(&0),
            levels.iter().max().unwrap_or(&0)
        );
    }
    Ok(())
}
