//! Blender Cycles as the referee of whole bakes (`compare --referee cycles`): a bake's glTF
//! through Blender's own importer, textures included. A textured quad renders in Cycles as in
//! lodplan's supersampled referee (orientation, colour space, the glTF UV flip and the texture
//! transform checked end to end); the report states the referee and its noise floor; without
//! Blender the referee names the install command and writes nothing. Blender tests skip
//! without `blender` unless `LODPLAN_REQUIRE_CYCLES` is set (`scripts/test` sets it).

use crate::common::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The quadrants' colours (sRGB), left to right and top to bottom of the image: pale enough
/// that Cycles' specular layer (Principled, roughness 0.5: lodplan's Lambert has none) lifts
/// them by a few levels only.
const QUADRANTS: [[u8; 3]; 4] = [
    [230, 120, 120],
    [120, 220, 120],
    [120, 130, 230],
    [230, 220, 110],
];

/// A 1.2-unit quad head-on at 2 units, its image texture four coloured quadrants repeated twice
/// along u (`uv_transform` scale [2, 1]), the sun oblique (no highlight in view).
fn quadrant_quad(dir: &SceneDir) -> PathBuf {
    let texture = image::RgbImage::from_fn(64, 64, |x, y| {
        image::Rgb(QUADRANTS[(x / 32 + 2 * (y / 32)) as usize])
    });
    texture.save(dir.path("quadrants.png")).unwrap();
    dir.write_scene(&json!({
        "render": { "width": 128, "height": 96 },
        "cameras": [{ "name": "head-on", "eye": [0, 0, 2], "target": [0, 0, 0], "fov_y_deg": 40 }],
        "lights": { "sun_direction": [0.3, 0.5, 0.8] },
        "textures": [{ "name": "quadrants", "usage": "diffuse", "image": { "path": "quadrants.png" } }],
        "materials": [{ "name": "m", "textures": { "diffuse": "quadrants" }, "uv_transform": { "scale": [2, 1] } }],
        "objects": [{ "name": "quad", "material": "m", "mesh": { "path": "quad.obj" },
                      "transform": { "scale": [1.2, 1.2, 1] } }]
    }))
}

fn compare(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    compare_cpu(scene, out, &[&["--pixel-errors", "1"], extra].concat())
}

#[test]
fn cycles_renders_a_textured_quad_as_the_supersampled_referee_does() {
    if blender().is_none() {
        return;
    }
    let dir = SceneDir::new();
    let scene = quadrant_quad(&dir);
    let (cycles, ours) = (dir.path("cycles"), dir.path("supersampled"));
    assert_success(&compare(
        &scene,
        &cycles,
        &["--referee", "cycles", "--samples", "16"],
    ));
    assert_success(&compare(&scene, &ours, &["--referee", "supersampled"]));
    let image = |out: &Path| {
        image::open(out.join("images/reference.png"))
            .unwrap()
            .to_rgb8()
    };
    let (a, b) = (image(&cycles), image(&ours));
    // The quad spans pixels 17..111 across and 1..95 down: eight cells of the texture, four
    // across (two repeats of two quadrants) and two down; each cell's centre pixel.
    let (x0, x1, y0, y1) = (17.0, 111.0, 1.0, 95.0);
    for row in 0..2 {
        for column in 0..4 {
            let x = (x0 + (x1 - x0) * (column as f64 + 0.5) / 4.0) as u32;
            let y = (y0 + (y1 - y0) * (row as f64 + 0.5) / 2.0) as u32;
            let want = QUADRANTS[column % 2 + 2 * row];
            let (got, lit) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            // The same quadrant in both (the brightest channel is the texture's)...
            let brightest = |c: [u8; 3]| (0..3).max_by_key(|&i| c[i]).unwrap();
            assert_eq!(
                brightest(got),
                brightest(want),
                "cell ({column}, {row}) at ({x}, {y}): Cycles {got:?}, texture {want:?}"
            );
            // ...within 24 levels per channel: Cycles' specular layer; a colour decoded twice
            // or not at all moves mid values by 60 levels or more.
            for c in 0..3 {
                assert!(
                    got[c].abs_diff(lit[c]) <= 24,
                    "cell ({column}, {row}) at ({x}, {y}): Cycles {got:?}, lodplan's \
                     supersampled referee {lit:?}"
                );
            }
        }
    }
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(cycles.join("compare.json")).unwrap())
            .unwrap();
    let reference = &report["reference"];
    assert_eq!(reference["referee"], "cycles");
    assert_eq!(reference["samples"], 16);
    let floor = reference["noise_floor_mse"].as_f64().unwrap();
    assert!(floor > 0.0, "two seeds at 16 samples differ: {floor}");
    // uniform-0 is the reference, and the two level metrics plan the same bake: rendered once.
    let hits = report["reuse"]["render_hits"].as_u64().unwrap();
    assert!(hits >= 2, "{}", report["reuse"]);
    // The first plan measured again at the second seed, its first MSE the point's own.
    let repeat = &reference["paired_repeat"];
    let point = (report["points"].as_array().unwrap().iter())
        .find(|p| p["label"] == repeat["point"])
        .expect("the repeated point is a point of the sweep");
    assert!(point["series"].as_str().unwrap().starts_with("planned"));
    assert_eq!(repeat["mse"][0], point["mse"]);
    assert!(repeat["mse"][1].as_f64().unwrap().is_finite());
    let theirs: Value =
        serde_json::from_str(&std::fs::read_to_string(ours.join("compare.json")).unwrap()).unwrap();
    assert_eq!(theirs["reference"]["referee"], "supersampled");
    assert_eq!(theirs["reference"]["supersample"], 4);
    assert!(theirs["reference"].get("noise_floor_mse").is_none());
    let points = theirs["points"].as_array().unwrap();
    assert!(points.iter().all(|p| p.get("noise_correlation").is_none()));
}

#[test]
fn without_blender_the_cycles_referee_names_the_install_command_and_writes_nothing() {
    let dir = SceneDir::new();
    let scene = quadrant_quad(&dir);
    let out = dir.path("out");
    let output = Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "compare",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args([
            "--backend",
            "cpu",
            "--pixel-errors",
            "1",
            "--referee",
            "cycles",
        ])
        .env("LODPLAN_BLENDER", dir.path("no-blender-here"))
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("apt-get install blender"), "{stderr}");
    assert!(stderr.contains("no-blender-here"), "{stderr}");
    assert!(!out.exists(), "nothing partial is written");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path(""))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn lodplan_render_refuses_the_cycles_referee_and_names_what_does() {
    let dir = SceneDir::new();
    let scene = quadrant_quad(&dir);
    let output = Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(["render", scene.to_str().unwrap(), "--bake", "nowhere"])
        .args(["--referee", "cycles", "-o", "x.png"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("compare --referee cycles"), "{stderr}");
}
