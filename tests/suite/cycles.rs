//! Blender Cycles as the outside referee of terrain geometry: the ground-level fixture (a real
//! DEM seen from the plain below Everest) is baked by lodplan, and the default plan, the two
//! uniform levels around four times its triangles, and a converged uniform reference are
//! rendered in Cycles with the same normal map (`scripts/cycles_render.py`); uniform with four
//! times the plan's geometry (log-log between those levels) must be no closer to the reference. Skipped without `blender` unless `LODPLAN_REQUIRE_CYCLES`
//! is set (`scripts/test` installs Blender as root and sets it).

use crate::common;

use common::*;
use lodplan::bake::Manifest;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn cycles(blender: &Path, scene: &Path, bake: &Path, mesh: &str, out: &Path) -> image::RgbImage {
    cycles_at(blender, scene, bake, &["--mesh", mesh], out)
}

/// `scripts/cycles_render.py` on `bake` with `args`, into `out`.
fn cycles_at(
    blender: &Path,
    scene: &Path,
    bake: &Path,
    args: &[&str],
    out: &Path,
) -> image::RgbImage {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/cycles_render.py");
    let output = Command::new(blender)
        .args(["-b", "--factory-startup", "-noaudio", "-P"])
        .arg(&script)
        .arg("--")
        .args(["--scene", scene.to_str().unwrap()])
        .args(["--bake", bake.to_str().unwrap()])
        .args(args)
        .args(["--out", out.to_str().unwrap()])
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

/// Uniform subdivision at `level` baked into `out` (the manifest's `uniform` mesh); its
/// triangle count.
fn bake_uniform(scene: &Path, out: &Path, level: u64) -> u64 {
    assert_success(&bake_cpu(scene, out, &["--uniform", &level.to_string()]));
    Manifest::load(out).unwrap().objects[0]
        .uniform
        .as_ref()
        .unwrap()
        .triangles as u64
}

/// The ground fixture at half its size (480 x 270), planned for what is rendered.
fn ground_scene(dir: &SceneDir) -> std::path::PathBuf {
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
    dir.write_scene(&scene)
}

/// lodplan's default sky (`DEFAULT_LIGHTING.sky`) through pixel `(x, y)` of the first camera
/// of `scene` rendered at `size`, sRGB-encoded as Cycles' Standard view transform writes it.
fn sky_seen(scene: &Path, x: u32, y: u32, size: [u32; 2]) -> [u8; 3] {
    use glam::Vec3;
    let scene: Value = serde_json::from_str(&std::fs::read_to_string(scene).unwrap()).unwrap();
    let camera = &scene["cameras"][0];
    let point =
        |key: &str| Vec3::from_array([0, 1, 2].map(|i| camera[key][i].as_f64().unwrap() as f32));
    let (eye, target) = (point("eye"), point("target"));
    let forward = (target - eye).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let up = right.cross(forward);
    let tan = (camera["fov_y_deg"].as_f64().unwrap() as f32 / 2.0)
        .to_radians()
        .tan();
    let [w, h] = size.map(|n| n as f32);
    let sx = ((x as f32 + 0.5) / w * 2.0 - 1.0) * tan * w / h;
    let sy = (1.0 - (y as f32 + 0.5) / h * 2.0) * tan;
    let sky = lodplan::scene::DEFAULT_LIGHTING.sky((forward + right * sx + up * sy).normalize());
    sky.to_array()
        .map(|c| (lodplan::texture::linear_to_srgb(c) * 255.0).round() as u8)
}

#[test]
fn in_cycles_the_plan_needs_a_quarter_of_uniform_geometry_at_equal_error() {
    let Some(blender) = blender() else { return };
    let dir = SceneDir::new();
    let scene_path = ground_scene(&dir);

    // The default plan (its own regions), and the reference: uniform one level above the
    // finest region (the manifest's `uniform` level is the first as fine as every region).
    let planned = dir.path("planned");
    assert_success(&bake_cpu(&scene_path, &planned, &[]));
    let m = Manifest::load(&planned).unwrap();
    let object = &m.objects[0];
    let finest = object.uniform.as_ref().unwrap().level as u64;
    let plan_triangles = object.triangles as u64;
    let reference = dir.path("reference");
    bake_uniform(&scene_path, &reference, finest + 1);
    // The two uniform levels around four times the plan's triangles.
    let base = bake_uniform(&scene_path, &dir.path("uniform-0"), 0);
    let below = (0..finest)
        .take_while(|&l| base * 3u64.pow(l as u32) <= 4 * plan_triangles)
        .last()
        .unwrap_or(0);
    let levels = [below, below + 1];

    let render = |bake: &Path, mesh: &str, name: &str| {
        cycles(&blender, &scene_path, bake, mesh, &dir.path(name))
    };
    let reference_image = render(&reference, "uniform", "ref.png");
    // The terrain is grey under a white sun; the sky behind it is blue (its blue channel
    // at least 15 above its red from the horizon to the zenith).
    let grey = |p: &image::Rgb<u8>| p.0[2].abs_diff(p.0[0]) <= 4;
    let terrain = reference_image.pixels().filter(|p| grey(p)).count();
    let sky = reference_image
        .pixels()
        .filter(|p| p.0[2] >= p.0[0].saturating_add(15))
        .count();
    assert!(
        terrain > reference_image.pixels().len() / 4 && sky > 0,
        "Cycles rendered the terrain before the sky ({terrain} grey pixels, {sky} sky pixels)"
    );
    let (w, h) = reference_image.dimensions();
    for x in (0..w).step_by(16) {
        let got = reference_image.get_pixel(x, 0).0;
        let want = sky_seen(&scene_path, x, 0, [w, h]);
        assert!(
            (0..3).all(|c| got[c].abs_diff(want[c]) <= 2),
            "the sky at ({x}, 0) is {got:?} in Cycles, lodplan's sky there is {want:?}"
        );
    }
    let plan_mse = lodplan::eval::mse(&reference_image, &render(&planned, "planned", "plan.png"));
    let uniform: Vec<(f64, f64)> = levels
        .iter()
        .map(|&level| {
            let bake = dir.path(&format!("uniform-{level}"));
            let triangles = bake_uniform(&scene_path, &bake, level);
            let image = render(&bake, "uniform", &format!("uniform-{level}.png"));
            (
                triangles as f64,
                lodplan::eval::mse(&reference_image, &image),
            )
        })
        .collect();
    // Uniform's error at four times the plan's triangles, log-log between the two levels.
    let [(t0, e0), (t1, e1)] = [uniform[0], uniform[1]];
    let at = (4.0 * plan_triangles as f64).ln();
    let w = ((at - t0.ln()) / (t1.ln() - t0.ln())).clamp(0.0, 1.0);
    let uniform_at_4x = (e0.max(1e-9).ln() * (1.0 - w) + e1.max(1e-9).ln() * w).exp();
    eprintln!(
        "Cycles MSE against uniform {}: plan {plan_mse:.3} ({plan_triangles} triangles); \
         uniform {} {e0:.3} ({t0} triangles), uniform {} {e1:.3} ({t1}); uniform at 4x the \
         plan's triangles: {uniform_at_4x:.3}",
        finest + 1,
        levels[0],
        levels[1]
    );
    assert!(
        plan_mse <= uniform_at_4x,
        "plan MSE {plan_mse:.3} ({plan_triangles} triangles) > uniform's {uniform_at_4x:.3} at \
         four times as many triangles"
    );
}

/// In Cycles, on the ground fixture (a real DEM seen from the plain), the plan needs less geometry
/// than a greedy TIN held everywhere to one tolerance (what terrain tools make, blind to the
/// view) at equal image error: the TIN at the plan's own finest tolerance, and at 4, 16 and 64
/// times it, the cheapest of them whose error is no larger than the plan's has more than twice
/// the plan's bytes (measured: 4.6x here; `compare --referee cycles --peers tin`: 4.3x at 1 px).
#[test]
fn in_cycles_the_plan_needs_less_geometry_than_a_view_independent_tin_at_equal_error() {
    let Some(blender) = blender() else { return };
    let dir = SceneDir::new();
    let scene_path = ground_scene(&dir);
    let planned = dir.path("planned");
    assert_success(&bake_cpu(&scene_path, &planned, &[]));
    let object = Manifest::load(&planned).unwrap().objects.remove(0);
    let reference = dir.path("reference");
    bake_uniform(
        &scene_path,
        &reference,
        object.uniform.as_ref().unwrap().level as u64 + 1,
    );
    let render = |bake: &Path, mesh: &str, name: &str| {
        cycles(&blender, &scene_path, bake, mesh, &dir.path(name))
    };
    let reference_image = render(&reference, "uniform", "ref.png");
    let plan_mse = lodplan::eval::mse(&reference_image, &render(&planned, "planned", "plan.png"));
    let finest = (object.regions.iter())
        .filter_map(|r| r.tolerance)
        .fold(f64::INFINITY, f64::min);
    assert!(
        finest.is_finite(),
        "the plan holds its seen regions to a tolerance"
    );
    let scene: Value =
        serde_json::from_str(&std::fs::read_to_string(&scene_path).unwrap()).unwrap();
    let mut tins = Vec::new();
    for factor in [1.0, 4.0, 16.0, 64.0] {
        let mut variant = scene.clone();
        variant["plan"]["subdivision"] = serde_json::json!({ "tin_tolerance": finest * factor });
        let path = dir.write(&format!("tin-{factor}.json"), &variant.to_string());
        let bake = dir.path(&format!("tin-{factor}"));
        assert_success(&bake_cpu(&path, &bake, &["--no-uniform"]));
        let tin = Manifest::load(&bake).unwrap().objects.remove(0);
        let image = render(&bake, "planned", &format!("tin-{factor}.png"));
        tins.push((tin.bytes, lodplan::eval::mse(&reference_image, &image)));
    }
    eprintln!(
        "Cycles MSE: plan {plan_mse:.4} at {} bytes; TINs {tins:?}",
        object.bytes
    );
    let cheapest = (tins.iter()).filter(|t| t.1 <= plan_mse).map(|t| t.0).min();
    let at_least = cheapest.unwrap_or(tins[0].0);
    assert!(
        at_least > 2 * object.bytes,
        "a view-independent TIN at the plan's error ({at_least} bytes) is not twice the plan's {}",
        object.bytes
    );
}

/// Cycles' adaptive subdivision of the ground fixture (the peer `compare --peers cycles-adaptive`
/// measures): uniform level 0 flattened, diced at 1 px and displaced by the height map at render
/// time, shaded by the diced surface's own normals (no map: the surface itself, the judge here),
/// renders as the baked plan does, nearest in the mesh's frame, and Blender reports more peak
/// memory for it than for the plan's few thousand triangles.
#[test]
fn cycles_adaptive_subdivision_renders_the_terrain_the_plan_bakes() {
    use lodplan::eval::cycles::{Adaptive, Cycles};
    use lodplan::lod::{plan_loaded, PlanRun};
    use lodplan::prepass::Backend;
    if blender().is_none() {
        return;
    }
    let dir = SceneDir::new();
    let mut scene = lodplan::scene::load_scene(&ground_scene(&dir)).unwrap();
    scene.render = lodplan::scene::Resolution {
        width: 240,
        height: 135,
    };
    // The flat frame first, the mesh's (the default) below.
    if let lodplan::scene::Geometry::Terrain(t) = &mut scene.objects[0].geometry {
        t.normal_frame = lodplan::terrain::NormalFrame::Flat;
    }
    let plan = plan_loaded(&scene, &Backend::Cpu, &PlanRun::reproducible()).unwrap();
    let mut cycles = Cycles::find(16, &dir.path("work")).unwrap();
    let baked = cycles
        .render_plan(&scene, &plan, &dir.path("plan"), 0, None)
        .unwrap();
    let sizes: Vec<[u32; 2]> = plan.textures.iter().map(|t| [t.width, t.height]).collect();
    let base = plan.with_content(&scene, &sizes, Some(0));
    let adaptive = Adaptive::of(&scene, 1.0).unwrap();
    let diced =
        (cycles.render_plan(&scene, &base, &dir.path("diced"), 0, Some(&adaptive))).unwrap();
    let error = lodplan::eval::mse(&baked.image, &diced.image);
    eprintln!(
        "adaptive against the plan: MSE {error:.3}; Blender peak {:.0} MB against {:.0} MB",
        diced.peak_memory_mb, baked.peak_memory_mb
    );
    assert!(
        error < 8.0,
        "Cycles' displaced terrain is not the plan's: MSE {error}"
    );
    assert!(diced.peak_memory_mb > baked.peak_memory_mb && baked.peak_memory_mb > 0.0);
    // Shaded with its triangles' own normals and the object-space map (at the height map's
    // size), the plan is hardly nearer (measured 2.48 -> 2.36) and brighter, where the flat
    // frame is darker: that map is too coarse to show the surface's creases.
    cycles.true_normals = true;
    let shaded = cycles
        .render_plan(&scene, &plan, &dir.path("true-normals"), 0, None)
        .unwrap();
    let true_error = lodplan::eval::mse(&shaded.image, &diced.image);
    eprintln!("adaptive against the plan with true normals: MSE {true_error:.3}");

    // A scene with a rotated terrain has no such peer, nor true-normal shading.
    let mut tilted = scene.clone();
    if let lodplan::scene::Geometry::Terrain(t) = &mut tilted.objects[0].geometry {
        t.transform = glam::Mat4::from_rotation_y(0.3);
    }
    let refused = Adaptive::of(&tilted, 1.0).unwrap_err().to_string();
    assert!(refused.contains("only translated"), "{refused}");
    let refused = (cycles.render_plan(&tilted, &plan, &dir.path("tilted"), 0, None))
        .err()
        .map(|e| format!("{e:#}"))
        .unwrap_or_default();
    assert!(refused.contains("only translated"), "{refused}");
    // The bake's own remedy, `normal_frame: mesh` (the height field's normals on the vertices,
    // the map baked against their MikkTSpace frame, planned up to 4x the height map's size):
    // the file as imported renders far nearer the diced terrain than either (measured 0.91,
    // mean difference -0.06 levels; flat frame -0.22, true normals +0.20), and the adaptive
    // peer, which reads no map, is baked alike whatever the scene says (the same image).
    cycles.true_normals = false;
    let mut meshed = scene.clone();
    if let lodplan::scene::Geometry::Terrain(t) = &mut meshed.objects[0].geometry {
        t.normal_frame = lodplan::terrain::NormalFrame::Mesh;
    }
    let in_frame = cycles
        .render_plan(&meshed, &plan, &dir.path("mesh-frame"), 0, None)
        .unwrap();
    let frame_error = lodplan::eval::mse(&in_frame.image, &diced.image);
    // The flat frame's darker slopes are a bias, which the mean difference measures apart from
    // the samples' noise: the mesh frame takes most of it away.
    let bias = |image: &image::RgbImage| {
        let sum: f64 = (image.as_raw().iter().zip(diced.image.as_raw()))
            .map(|(&a, &b)| f64::from(a) - f64::from(b))
            .sum();
        sum / image.as_raw().len() as f64
    };
    let (flat_bias, frame_bias) = (bias(&baked.image), bias(&in_frame.image));
    eprintln!(
        "adaptive against the plan in its mesh's frame: MSE {frame_error:.3}; mean difference \
         {frame_bias:.3} (flat frame {flat_bias:.3}, true normals {:.3})",
        bias(&shaded.image)
    );
    assert!(
        frame_error < 0.5 * error.min(true_error) && frame_bias.abs() < 0.5 * flat_bias.abs(),
        "mesh frame {frame_error}, {frame_bias} against flat {error}, {flat_bias} and true \
         normals {true_error}"
    );
    let diced_again =
        (cycles.render_plan(&meshed, &base, &dir.path("diced-again"), 0, Some(&adaptive))).unwrap();
    assert!(
        diced_again.image == diced.image,
        "the adaptive peer moved with the frame"
    );
}

/// A bake in tiles (one OBJ per tile, the script imports them all) renders in Cycles exactly as
/// the whole mesh does: the tiles' border vertices are the same bits, so nothing shows a seam.
#[test]
fn in_cycles_a_tiled_bake_renders_as_the_whole_mesh() {
    let Some(blender) = blender() else { return };
    let dir = SceneDir::new();
    let scene_path = ground_scene(&dir);
    let render = |extra: &[&str], name: &str| {
        let bake = dir.path(name);
        assert_success(&bake_cpu(
            &scene_path,
            &bake,
            &[&["--no-uniform"], extra].concat(),
        ));
        let m = Manifest::load(&bake).unwrap();
        let args = ["--resolution", "240x135"];
        let image = cycles_at(
            &blender,
            &scene_path,
            &bake,
            &args,
            &dir.path(&format!("{name}.png")),
        );
        (m.objects[0].tiles.len(), image)
    };
    let (one, whole) = render(&[], "whole");
    let (many, tiled) = render(&["--tile-leaves", "4"], "tiled");
    assert_eq!(one, 1);
    assert!(many > 8, "{many} tiles");
    assert!(whole == tiled, "the tiled bake renders differently");
}

/// A glTF bake in tiles in the mesh's frame (each tile its own window of the normal map, baked
/// against its own MikkTSpace tangents, which at the tile's border see its side only) renders
/// in Cycles as the whole mesh's bake does, far below the noise between two seeds (measured on
/// the demo at 480 x 270 and 32 samples: MSE 6.7e-6 against a seed floor of 3.8e-4, linear).
#[test]
fn in_cycles_a_tiled_mesh_frame_bake_renders_as_the_whole_mesh() {
    use lodplan::eval::cycles::Cycles;
    if blender().is_none() {
        return;
    }
    let dir = SceneDir::new();
    let mut scene: Value =
        serde_json::from_str(&std::fs::read_to_string(ground_scene(&dir)).unwrap()).unwrap();
    scene["render"] = serde_json::json!({ "width": 240, "height": 135 });
    let scene_path = dir.write_scene(&scene);
    let scene = lodplan::scene::load_scene(&scene_path).unwrap();
    let cycles = Cycles::find(16, &dir.path("work")).unwrap();
    let render = |extra: &[&str], name: &str, seed: u32| {
        let bake = dir.path(name);
        if !bake.exists() {
            assert_success(&bake_cpu(
                &scene_path,
                &bake,
                &[&["--no-uniform"], extra].concat(),
            ));
        }
        let tiles = Manifest::load(&bake).unwrap().objects[0].tiles.len();
        let gltf = bake.join(lodplan::bake::GLTF_FILE);
        (
            tiles,
            cycles.render_gltf(&scene, &gltf, seed, None).unwrap().0,
        )
    };
    let (one, whole) = render(&[], "whole", 0);
    let (_, again) = render(&[], "whole", 1);
    let (many, tiled) = render(&["--tile-leaves", "4"], "tiled", 0);
    assert_eq!(one, 1);
    assert!(many > 8, "{many} tiles");
    let (seams, noise) = (
        lodplan::eval::mse(&whole, &tiled),
        lodplan::eval::mse(&whole, &again),
    );
    eprintln!("tiled against whole: MSE {seams:.4}; two seeds {noise:.4}");
    assert!(
        seams < 0.1 * noise,
        "tiles {seams} against the seeds' {noise}"
    );
}

/// `compare --referee cycles` measures a terrain against its converged surface, as lodplan's
/// renderer does: the reference is the height map's texel grid (the triangles of the grid at
/// the cells per texel it reports), the grid at half those cells is rendered for
/// `half_grid_mse`, and uniform subdivision's top level is one more point, rendered apart from
/// the reference, with uniform's error falling toward it.
#[test]
fn the_cycles_referee_measures_against_the_texel_grid() {
    if blender().is_none() {
        return;
    }
    let dir = SceneDir::new();
    let scene_path = ground_scene(&dir);
    let out = dir.path("compare");
    let extra = [
        "--render",
        "160x90",
        "--pixel-errors",
        "2",
        "--referee",
        "cycles",
        "--samples",
        "4",
        "--seeds",
        "2",
    ];
    assert_success(&compare_cpu(&scene_path, &out, &extra));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let reference = &report["reference"];
    let cells = reference["cells_per_texel"]
        .as_u64()
        .expect("the reference is a texel grid") as u32;
    let scene = lodplan::scene::load_scene(&scene_path).unwrap();
    let lodplan::scene::Geometry::Terrain(terrain) = &scene.objects[0].geometry else {
        panic!("the ground fixture is a terrain")
    };
    let grid = lodplan::terrain::texel_grid_triangles(&terrain.heightmap, cells);
    assert_eq!(reference["triangles"].as_u64(), Some(grid));
    match cells {
        1 => assert!(reference["half_grid_mse"].is_null()),
        _ => assert!(reference["half_grid_mse"].as_f64().unwrap() > 0.0),
    }
    let uniform = |level: u64| {
        (report["points"].as_array().unwrap().iter())
            .find(|p| p["label"] == format!("uniform-{level}"))
            .unwrap_or_else(|| panic!("uniform-{level} is a point"))["mse"]
            .as_f64()
            .unwrap()
    };
    let top = reference["level"].as_u64().unwrap();
    assert!(top >= 2, "uniform reaches level {top}");
    let (coarse, finest) = (uniform(0), uniform(top));
    assert!(
        finest > 0.0 && finest < coarse,
        "uniform-{top} scores {finest} against the grid, uniform-0 {coarse}"
    );
    // At two seeds every MSE is the converged one: below the seed-0 pair's, which carries the
    // noise where a point's samples and the reference's part ways (at 4 samples most of it:
    // uniform 0 measured 11.0 against 17.8 paired at 160 x 90), and above 0 where the mesh
    // differs from the grid.
    assert_eq!(reference["seeds"].as_u64(), Some(2));
    let paired = (report["points"].as_array().unwrap().iter())
        .find(|p| p["label"] == "uniform-0")
        .and_then(|p| p["paired_mse"].as_f64())
        .expect("a paired MSE beside the converged one");
    assert!(
        coarse > 0.0 && coarse < 0.9 * paired,
        "uniform-0: converged {coarse}, paired {paired}"
    );
    for p in report["points"].as_array().unwrap() {
        assert!(p["paired_mse"].as_f64().is_some(), "{}", p["label"]);
    }
    // Every point (each differs from the grid, uniform-0 and uniform-top above) says how
    // noise-like its error is: a correlation.
    for p in report["points"].as_array().unwrap() {
        let correlation = p.get("noise_correlation").and_then(Value::as_f64);
        assert!(
            correlation.is_some_and(|c| (-1.0..=1.0).contains(&c)),
            "{}: MSE {}, noise correlation {correlation:?}",
            p["label"],
            p["mse"]
        );
    }
}
