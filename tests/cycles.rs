//! Blender Cycles as the outside referee of terrain geometry: the ground-level fixture (a real
//! DEM seen from the plain below Everest) is baked by lodplan, and the plan, a uniform level with
//! at least as many triangles, and a converged uniform reference are rendered in Cycles with the
//! same normal map (`scripts/cycles_render.py`); the plan must be at least as close to the
//! reference as that uniform level. Skipped without `blender` unless `LODPLAN_REQUIRE_CYCLES`
//! is set (`scripts/test` installs Blender as root and sets it).

mod common;

use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn blender() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join("blender"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("LODPLAN_REQUIRE_CYCLES").is_none(),
            "LODPLAN_REQUIRE_CYCLES is set but no `blender` is on PATH"
        );
        eprintln!("skipped: no blender on PATH (Debian package `blender`)");
    }
    found
}

fn manifest(bake: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(bake.join("manifest.json")).unwrap()).unwrap()
}

fn cycles(blender: &Path, scene: &Path, bake: &Path, mesh: &str, out: &Path) -> image::RgbImage {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/cycles_render.py");
    let output = Command::new(blender)
        .args(["-b", "--factory-startup", "-noaudio", "-P"])
        .arg(&script)
        .arg("--")
        .args(["--scene", scene.to_str().unwrap()])
        .args(["--bake", bake.to_str().unwrap()])
        .args(["--mesh", mesh, "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        output.status.success() && out.is_file(),
        "blender failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    image::open(out).unwrap().to_rgb8()
}

#[test]
fn in_cycles_the_plan_is_at_least_as_close_to_the_reference_as_uniform_with_as_much_geometry() {
    let Some(blender) = blender() else { return };
    let dir = SceneDir::new();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures");
    let mut scene: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures.join("ground/scene.json")).unwrap())
            .unwrap();
    // Half the fixture's size, planned for what is rendered.
    scene["render"] = serde_json::json!({ "width": 480, "height": 270 });
    scene["objects"][0]["terrain"]["heightmap"] = fixtures
        .join("etopo5_everest_128x96.png")
        .to_str()
        .unwrap()
        .into();
    let scene_path = dir.write_scene(&scene);

    // The plan, with the uniform reference one level above its finest region.
    let planned = dir.path("planned");
    assert_success(&bake_cpu(&scene_path, &planned, &[]));
    let m = manifest(&planned);
    let object = &m["objects"][0];
    let finest = object["regions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["level"].as_u64().unwrap())
        .max()
        .unwrap();
    let plan_triangles = object["triangles"].as_u64().unwrap();
    let reference = dir.path("reference");
    let reference_level = (finest + 1).to_string();
    assert_success(&bake_cpu(
        &scene_path,
        &reference,
        &["--uniform", &reference_level],
    ));
    // The cheapest uniform level with at least the plan's triangles (96 base triangles).
    let level = (0..=finest)
        .find(|&l| 96 * 3u64.pow(l as u32) >= plan_triangles)
        .unwrap();
    let uniform = dir.path("uniform");
    assert_success(&bake_cpu(
        &scene_path,
        &uniform,
        &["--uniform", &level.to_string()],
    ));
    let uniform_triangles = manifest(&uniform)["objects"][0]["uniform"]["triangles"]
        .as_u64()
        .unwrap();
    assert!(uniform_triangles >= plan_triangles);

    let reference_image = cycles(
        &blender,
        &scene_path,
        &reference,
        "uniform",
        &dir.path("ref.png"),
    );
    let plan_image = cycles(
        &blender,
        &scene_path,
        &planned,
        "planned",
        &dir.path("plan.png"),
    );
    let uniform_image = cycles(
        &blender,
        &scene_path,
        &uniform,
        "uniform",
        &dir.path("uni.png"),
    );
    let lit = reference_image
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c > 0))
        .count();
    assert!(
        lit > reference_image.pixels().len() / 4,
        "Cycles rendered the terrain ({lit} lit pixels)"
    );
    let plan_mse = lodplan::eval::mse(&reference_image, &plan_image);
    let uniform_mse = lodplan::eval::mse(&reference_image, &uniform_image);
    eprintln!(
        "Cycles MSE against uniform {reference_level}: plan {plan_mse:.3} ({plan_triangles} triangles), \
         uniform {level} {uniform_mse:.3} ({uniform_triangles} triangles)"
    );
    assert!(
        plan_mse <= uniform_mse,
        "plan MSE {plan_mse} ({plan_triangles} triangles) > uniform level {level}'s {uniform_mse} \
         ({uniform_triangles} triangles)"
    );
}
