//! The `lodplan` binary as a user runs it: bad inputs, determinism, backend agreement.

use crate::common;

use common::*;
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Output};

fn lodplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(args)
        .output()
        .expect("run lodplan")
}

/// Runs `lodplan plan` on `scene` writing `plan.json` beside it; returns the output.
fn plan(scene: &Path, extra: &[&str]) -> Output {
    let out = scene.with_file_name("plan.json");
    let mut args = vec!["plan", scene.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    lodplan(&args)
}

/// Asserts that lodplan failed with a message containing every `needle`, and wrote no plan.
fn assert_fails(scene: &Path, needles: &[&str]) {
    let output = plan(scene, &["--backend", "cpu"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "lodplan succeeded on bad input; stderr: {stderr}"
    );
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks {needle:?}: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "lodplan panicked: {stderr}");
    assert!(
        !scene.with_file_name("plan.json").exists(),
        "a plan was written despite the error"
    );
}

fn read_plan(scene: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(scene.with_file_name("plan.json")).unwrap())
        .unwrap()
}

fn facing_quad() -> Value {
    quad_scene(10.0, 4.0, 40.0, json!({}), [0.0; 3])
}

#[test]
fn missing_scene_file_is_named() {
    let dir = SceneDir::new();
    assert_fails(
        &dir.path("nowhere.json"),
        &["nowhere.json", "cannot read scene"],
    );
}

#[test]
fn malformed_json_is_named_with_its_position() {
    let dir = SceneDir::new();
    let scene = dir.write("scene.json", "{ \"render\": { \"width\": 64, ");
    assert_fails(
        &scene,
        &["scene.json", "not a valid scene description", "line 1"],
    );
    let typo = dir.write(
        "scene.json",
        &facing_quad().to_string().replace("fov_y_deg", "fov"),
    );
    assert_fails(&typo, &["scene.json", "unknown field `fov`"]);
}

#[test]
fn a_normal_frame_without_a_normal_map_is_refused() {
    let dir = SceneDir::new();
    let scene = demo_with(&dir.path(""), |s| {
        s["objects"][0]["terrain"]["normal_map"] = json!(false);
        s["objects"][0]["terrain"]["normal_frame"] = json!("mesh");
    });
    assert_fails(
        &scene,
        &["\"terrain\"", "\"normal_frame\"", "no normal map"],
    );
    // Not given, the default frame asks for nothing.
    let scene = demo_with(&dir.path(""), |s| {
        s["objects"][0]["terrain"]["normal_map"] = json!(false);
    });
    lodplan::scene::load_scene(&scene).unwrap_or_else(|e| panic!("{e:#}"));
    let scene = demo_with(&dir.path(""), |s| {
        s["objects"][0]["terrain"]["normal_frame"] = json!("object");
    });
    assert_fails(&scene, &["scene.json", "unknown variant `object`"]);
}

#[test]
fn obj_without_uvs_under_a_textured_material_is_refused() {
    let dir = SceneDir::new();
    dir.write("bare.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let mut scene = facing_quad();
    scene["objects"][0]["mesh"]["path"] = json!("bare.obj");
    assert_fails(
        &dir.write_scene(&scene),
        &["bare.obj", "no texture coordinates", "\"m\""],
    );
}

#[test]
fn nan_vertex_is_refused_with_its_index() {
    let dir = SceneDir::new();
    dir.write(
        "nan.obj",
        "v 0 0 0\nv 1 0 0\nv 0 NaN 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
    );
    let mut scene = facing_quad();
    scene["objects"][0]["mesh"]["path"] = json!("nan.obj");
    assert_fails(
        &dir.write_scene(&scene),
        &["nan.obj", "vertex 3", "non-finite"],
    );
}

#[test]
fn missing_texture_image_and_unknown_references_are_named() {
    let dir = SceneDir::new();
    let mut scene = facing_quad();
    scene["textures"][0] =
        json!({ "name": "t", "usage": "diffuse", "image": { "path": "gone.png" } });
    assert_fails(&dir.write_scene(&scene), &["gone.png", "texture \"t\""]);
    let mut scene = facing_quad();
    scene["materials"][0]["textures"]["bump"] = json!("nope");
    assert_fails(&dir.write_scene(&scene), &["nope", "not defined"]);
}

#[test]
fn degenerate_cameras_are_refused() {
    let dir = SceneDir::new();
    let mut scene = facing_quad();
    scene["cameras"][0]["target"] = scene["cameras"][0]["eye"].clone();
    assert_fails(&dir.write_scene(&scene), &["camera 1", "same point"]);
    let mut scene = facing_quad();
    scene["cameras"][0]["near"] = json!(0);
    assert_fails(&dir.write_scene(&scene), &["camera 1", "near"]);
}

#[test]
fn misplaced_camera_fields_and_unordered_keyframes_are_refused() {
    let dir = SceneDir::new();
    let mut scene = facing_quad();
    scene["cameras"][0]["time"] = json!(1.0);
    assert_fails(
        &dir.write_scene(&scene),
        &["camera 1", "`time`", "keyframes"],
    );
    let path_of = |keys: Vec<Value>| {
        let mut scene = facing_quad();
        let camera = scene["cameras"][0].clone();
        scene["camera_path"] = json!({
            "keyframes": keys
                .into_iter()
                .map(|extra| {
                    let mut k = camera.clone();
                    k.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
                    k
                })
                .collect::<Vec<_>>(),
            "samples": 3,
        });
        scene
    };
    let cases = [
        (vec![json!({})], vec!["keyframe 1", "needs a `time`"]),
        (
            vec![json!({ "time": 0.0, "name": "a" })],
            vec!["keyframe 1", "no `name`"],
        ),
        (
            vec![json!({ "time": 1.0 }), json!({ "time": 1.0 })],
            vec!["keyframe 2", "later than the one before"],
        ),
    ];
    for (keys, words) in cases {
        assert_fails(&dir.write_scene(&path_of(keys)), &words);
    }
}

#[test]
fn degenerate_triangles_give_a_finite_plan() {
    // A zero-area triangle, a triangle whose UVs collapse to a point, one whose UVs collapse to
    // a line (u varies, v does not), and a good quad.
    let dir = SceneDir::new();
    dir.write(
        "degenerate.obj",
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv 2 2 0\nv 3 3 0\nv 4 4 0\n\
         v 2 -2 0\nv 3 -2 0\nv 3 -1 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n\
         f 1/1 2/2 3/3\nf 1/1 3/3 4/4\nf 5/1 6/2 7/3\nf 8/5 9/5 10/5\nf 8/1 9/2 10/2\n",
    );
    let mut scene = facing_quad();
    scene["objects"][0]["mesh"]["path"] = json!("degenerate.obj");
    scene["objects"][0]["transform"]["scale"] = json!([1, 1, 1]);
    let path = dir.write_scene(&scene);
    let output = plan(&path, &["--backend", "cpu"]);
    common::assert_success(&output);
    let plan = read_plan(&path);
    let t = &plan["textures"][0];
    // The good quad (2 units wide at distance 10) decides: the degenerate ones add nothing.
    let want = 2.0 * pixels_per_unit(768.0, 10.0, 40.0) as f64;
    assert_close(t["required"][0].as_f64().unwrap(), want, 1e-3, "width");
    assert_close(t["required"][1].as_f64().unwrap(), want, 1e-3, "height");
}

/// A closed cube of side 2 around the origin, each face with its own [0, 1]^2 UVs.
const CUBE_OBJ: &str = "\
v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
f 1/1 2/2 3/3 4/4\nf 5/1 8/4 7/3 6/2\nf 1/1 5/2 6/3 2/4\nf 4/1 3/2 7/3 8/4\n\
f 1/1 4/2 8/3 5/4\nf 2/1 6/2 7/3 3/4\n";

#[test]
fn camera_inside_an_object_and_objects_behind_it_stay_finite() {
    let dir = SceneDir::new();
    dir.write("cube.obj", CUBE_OBJ);
    let mut scene = facing_quad();
    // The camera (at z = 10) sits at the centre of a closed box of side 6...
    scene["objects"][0]["mesh"]["path"] = json!("cube.obj");
    scene["objects"][0]["transform"] = json!({ "translate": [0, 0, 10], "scale": [3, 3, 3] });
    // ... and a second textured quad sits behind the camera, outside the box.
    common::add_second_quad(&mut scene, "behind", json!({ "translate": [0, 0, 20] }));
    let path = dir.write_scene(&scene);
    for backend in ["cpu", "auto"] {
        let output = plan(&path, &["--backend", backend]);
        common::assert_success(&output);
        let plan = read_plan(&path);
        let text = plan.to_string();
        assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        // The box fills every pixel. The wall ahead, 3 units away, decides; the side walls
        // enter the 40-degree frustum only 6 units out, where they need less.
        // The default guard band adds round(5 %) of each side: 26 and 19 raster pixels.
        assert_eq!(
            plan["objects"][0]["pixels"],
            (512 + 2 * 26) * (384 + 2 * 19)
        );
        let want = 6.0 * pixels_per_unit(768.0, 3.0, 40.0) as f64;
        let walls = &plan["textures"][0]["required"];
        assert_close(walls[0].as_f64().unwrap(), want, 1e-3, "wall width");
        assert_close(walls[1].as_f64().unwrap(), want, 1e-3, "wall height");
        assert_eq!(plan["objects"][1]["status"], "unseen");
        assert_eq!(plan["textures"][1]["status"], "unseen");
        assert_eq!(
            plan["textures"][1]["width"], 1,
            "unseen textures get min_size"
        );
    }
}

#[test]
fn crossing_the_near_plane_clips_instead_of_exploding() {
    // A floor running from under the camera to the horizon crosses the near plane.
    let dir = SceneDir::new();
    let mut scene = facing_quad();
    scene["objects"][0]["transform"] =
        json!({ "translate": [0, -1, 0], "rotate_deg": [-90, 0, 0], "scale": [100, 100, 1] });
    let path = dir.write_scene(&scene);
    let cpu = plan(&path, &["--backend", "cpu"]);
    common::assert_success(&cpu);
    let plan = read_plan(&path);
    let t = &plan["textures"][0];
    assert_eq!(t["status"], "seen");
    assert!(t["required"][0].as_f64().unwrap().is_finite());
}

#[test]
fn same_scene_gives_a_byte_identical_plan() {
    let dir = SceneDir::new();
    let path = dir.write_scene(&facing_quad());
    for backend in ["cpu", "auto"] {
        let read = || std::fs::read(path.with_file_name("plan.json")).unwrap();
        assert!(plan(&path, &["--backend", backend, "--reproducible"])
            .status
            .success());
        let first = read();
        assert!(plan(&path, &["--backend", backend, "--reproducible"])
            .status
            .success());
        assert_eq!(first, read(), "{backend}: plans differ between runs");
    }
}

#[test]
fn demo_plans_agree_between_gpu_and_cpu() {
    if gpu_backend().is_none() {
        return;
    }
    let dir = SceneDir::new();
    let run = |backend: &str| {
        let out = dir.path(&format!("{backend}.json"));
        let demo = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/terrain_fixtures/demo/scene.json"
        );
        let output = lodplan(&[
            "plan",
            demo,
            "--backend",
            backend,
            "-o",
            out.to_str().unwrap(),
        ]);
        common::assert_success(&output);
        let plan: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
        assert_eq!(plan["prepass"]["backend"], backend);
        plan
    };
    let (gpu, cpu) = (run("gpu"), run("cpu"));
    // Tolerance: planned sizes within 1 % (or one texel). The backends differ in float
    // evaluation order and in coverage of pixel centres exactly on edges.
    for (g, c) in gpu["textures"]
        .as_array()
        .unwrap()
        .iter()
        .zip(cpu["textures"].as_array().unwrap())
    {
        assert_eq!(g["status"], c["status"], "{}", g["name"]);
        for axis in ["width", "height"] {
            let (a, b) = (g[axis].as_f64().unwrap(), c[axis].as_f64().unwrap());
            assert!(
                (a - b).abs() <= (0.01 * a).max(1.0),
                "{} {axis}: gpu {a}, cpu {b}",
                g["name"]
            );
        }
    }
    for (g, c) in gpu["objects"]
        .as_array()
        .unwrap()
        .iter()
        .zip(cpu["objects"].as_array().unwrap())
    {
        let (a, b) = (g["pixels"].as_f64().unwrap(), c["pixels"].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 0.01 * a.max(100.0),
            "{} pixels: gpu {a}, cpu {b}",
            g["name"]
        );
    }
}

#[test]
fn without_an_adapter_gpu_fails_and_auto_falls_back_saying_why() {
    // The Vulkan loader finds no driver at all: what a machine without a GPU or lavapipe sees.
    let dir = SceneDir::new();
    let scene = dir.write_scene(&facing_quad());
    let run = |backend: &str| {
        Command::new(env!("CARGO_BIN_EXE_lodplan"))
            .args(["plan", scene.to_str().unwrap(), "--backend", backend])
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .env("VK_DRIVER_FILES", "/nonexistent.json")
            .output()
            .unwrap()
    };
    let gpu = run("gpu");
    let stderr = String::from_utf8_lossy(&gpu.stderr);
    assert!(!gpu.status.success(), "{stderr}");
    assert!(stderr.contains("no GPU adapter"), "{stderr}");
    let auto = run("auto");
    assert_success(&auto);
    let stdout = String::from_utf8_lossy(&auto.stdout);
    assert!(
        stdout.contains("prepass: cpu") && stdout.contains("no GPU adapter"),
        "{stdout}"
    );
}
