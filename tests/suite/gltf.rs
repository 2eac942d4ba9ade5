//! glTF 2.0 input: a glTF plans as its scene-file twin, real assets plan and bake, bad files are
//! refused by name with nothing written. (The baked glTF's tests are in `gltf_out`.)

use crate::common;
use base64::Engine;
use common::*;
use glam::{Mat2, Vec2};
use lodplan::lod::{plan_loaded, Plan, PlanRun};
use lodplan::prepass::Backend;
use lodplan::scene::load_scene;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

pub(crate) fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/gltf")
}

pub(crate) fn plan_of(path: &Path) -> Plan {
    let scene = load_scene(path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
    plan_loaded(&scene, &Backend::Cpu, &PlanRun::reproducible()).unwrap()
}

/// `KHR_texture_transform` as the specification writes it, on glTF's v-down UVs.
fn khr(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> impl Fn(Vec2) -> Vec2 {
    let (s, c) = rotation.sin_cos();
    // Column-major: the specification's rows [cos, sin] and [-sin, cos].
    let rotate = Mat2::from_cols(Vec2::new(c, -s), Vec2::new(s, c));
    move |uv| rotate * (Vec2::from(scale) * uv) + Vec2::from(offset)
}

/// lodplan's `uv_transform` of the map `lodplan UV -> glTF UV -> transformed -> lodplan UV`,
/// read off the composed map at three points (so not from the importer's closed form).
fn twin_uv_transform(map: impl Fn(Vec2) -> Vec2) -> Value {
    let flip = |p: Vec2| Vec2::new(p.x, 1.0 - p.y);
    let g = |p: Vec2| flip(map(flip(p)));
    let origin = g(Vec2::ZERO);
    let (cu, cv) = (g(Vec2::X) - origin, g(Vec2::Y) - origin);
    json!({
        "scale": [cu.length(), cv.length()],
        "rotation_deg": cu.y.atan2(cu.x).to_degrees(),
        "offset": [origin.x, origin.y],
    })
}

/// A glTF of the unit quad of `QUAD_OBJ` (two triangles, UVs flipped to glTF's convention) under
/// a parent node moved by `translate` and a child scaled by `scale`, with base colour `image`
/// and `KHR_texture_transform`, and a camera node when `camera_eye` is given.
fn quad_gltf(
    image: &str,
    translate: [f32; 3],
    scale: [f32; 3],
    transform: ([f32; 2], f32, [f32; 2]),
    camera_eye: Option<[f32; 3]>,
) -> Value {
    let positions: [[f32; 3]; 4] = [
        [-0.5, -0.5, 0.0],
        [0.5, -0.5, 0.0],
        [0.5, 0.5, 0.0],
        [-0.5, 0.5, 0.0],
    ];
    let uvs: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let indices: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bytes: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&uvs));
    bytes.extend_from_slice(bytemuck::cast_slice(&indices));
    bytes.extend_from_slice(&[0, 0]);
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    );
    let (offset, rotation, tscale) = transform;
    let mut nodes = vec![
        json!({ "name": "parent", "translation": translate, "children": [1] }),
        json!({ "name": "quad", "scale": scale, "mesh": 0 }),
    ];
    let mut roots = vec![0];
    let mut gltf = json!({
        "asset": { "version": "2.0" },
        "extensionsUsed": ["KHR_texture_transform"],
        "scene": 0,
        "buffers": [{ "uri": uri, "byteLength": bytes.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 80, "byteLength": 12 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [-0.5, -0.5, 0.0], "max": [0.5, 0.5, 0.0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR" }
        ],
        "images": [{ "uri": image }],
        "textures": [{ "source": 0 }],
        "materials": [{ "name": "m", "pbrMetallicRoughness": { "baseColorTexture": { "index": 0,
            "extensions": { "KHR_texture_transform": { "offset": offset, "rotation": rotation, "scale": tscale } } },
            "metallicFactor": 0.0 } }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0, "TEXCOORD_0": 1 }, "indices": 2, "material": 0 }] }],
    });
    if let Some(eye) = camera_eye {
        gltf["cameras"] = json!([{ "type": "perspective", "perspective": { "yfov": 0.7, "znear": 0.1, "zfar": 100.0 } }]);
        nodes.push(json!({ "name": "view", "camera": 0, "translation": eye }));
        roots.push(2);
    }
    gltf["nodes"] = Value::Array(nodes);
    gltf["scenes"] = json!([{ "nodes": roots }]);
    gltf
}

/// A scene folder with `tex.png` and the quad glTF over it, untransformed, with a camera
/// (`view`) 3 units in front: the base the error and naming cases edit.
pub(crate) fn plain_quad_with_camera() -> (SceneDir, Value) {
    let dir = SceneDir::new();
    write_png(&dir.path("tex.png"));
    let identity = ([0.0, 0.0], 0.0, [1.0, 1.0]);
    let gltf = quad_gltf(
        "tex.png",
        [0.0; 3],
        [1.0; 3],
        identity,
        Some([0.0, 0.0, 3.0]),
    );
    (dir, gltf)
}

/// Adds to `gltf` (from [`plain_quad_with_camera`]) a second mesh, the quad with `material`,
/// and a root node `name` at `translation` that shows it.
pub(crate) fn add_quad_instance(
    gltf: &mut Value,
    material: usize,
    name: &str,
    translation: [f32; 3],
) {
    let mut mesh = gltf["meshes"][0].clone();
    mesh["primitives"][0]["material"] = json!(material);
    let meshes = gltf["meshes"].as_array_mut().unwrap();
    meshes.push(mesh);
    let mesh = meshes.len() - 1;
    let nodes = gltf["nodes"].as_array_mut().unwrap();
    nodes.push(json!({ "name": name, "mesh": mesh, "translation": translation }));
    let node = nodes.len() - 1;
    gltf["scenes"][0]["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!(node));
}

/// A 64 x 48 PNG with a gradient, so that a wrong UV shows.
fn write_png(path: &Path) {
    let img = image::RgbImage::from_fn(64, 48, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 5) as u8, 128])
    });
    img.save(path).unwrap();
}

#[test]
fn a_gltf_quad_plans_and_renders_as_its_scene_file_twin() {
    let dir = SceneDir::new();
    write_png(&dir.path("tex.png"));
    let (translate, scale) = ([0.3, -0.2, 1.0], [4.0, 3.0, 1.0]);
    let transform = ([0.1, 0.25], 0.4, [2.0, 1.5]);
    let gltf = quad_gltf("tex.png", translate, scale, transform, None);
    dir.write("quad.gltf", &gltf.to_string());
    let camera = json!([{ "eye": [0, 0, 8], "target": [0, 0, 0], "fov_y_deg": 40 }]);
    let render = json!({ "width": 320, "height": 240 });
    let as_gltf = dir.write(
        "gltf.json",
        // No `textures` nor `materials`: the asset brings its own.
        &json!({ "render": render, "cameras": camera,
                 "objects": [{ "name": "q", "gltf": { "path": "quad.gltf" } }] })
        .to_string(),
    );
    let (offset, rotation, tscale) = transform;
    let as_obj = dir.write(
        "obj.json",
        &json!({ "render": render, "cameras": camera,
                 "textures": [{ "name": "t", "usage": "diffuse", "image": { "path": "tex.png" } }],
                 "materials": [{ "name": "m", "textures": { "diffuse": "t" },
                                "uv_transform": twin_uv_transform(khr(offset, rotation, tscale)) }],
                 "objects": [{ "name": "q", "material": "m", "mesh": { "path": "quad.obj" },
                               "transform": { "translate": translate, "scale": scale } }] })
        .to_string(),
    );
    let (a, b) = (plan_of(&as_gltf), plan_of(&as_obj));
    let (ra, rb) = (
        a.textures[0].required.unwrap(),
        b.textures[0].required.unwrap(),
    );
    for axis in 0..2 {
        assert_close(ra[axis], rb[axis], 1e-4, "requirement per axis");
    }
    // Rendered from the bakes, the two are the same picture: the UV flip, the rotation's sign
    // and the offset all show here (a plan sees only the transform's linear part's size).
    let render_png = |scene: &Path, name: &str| {
        let out = dir.path(name);
        assert_success(&bake_cpu(scene, &out, &[]));
        let png = dir.path(&format!("{name}.png"));
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
            .args([
                "render",
                scene.to_str().unwrap(),
                "--bake",
                out.to_str().unwrap(),
            ])
            .args(["-o", png.to_str().unwrap()])
            .output()
            .unwrap();
        assert_success(&output);
        image::open(&png).unwrap().to_rgb8()
    };
    let (ia, ib) = (render_png(&as_gltf, "a"), render_png(&as_obj, "b"));
    let worst = ia
        .pixels()
        .zip(ib.pixels())
        .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap())
        .max()
        .unwrap();
    assert!(
        worst <= 2,
        "the glTF and its twin render {worst} levels apart"
    );
    // The quad shows its gradient: many distinct colours, not a blank frame.
    let colours: std::collections::BTreeSet<[u8; 3]> = ia.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 200,
        "the quad is on screen ({} colours)",
        colours.len()
    );
}

#[test]
fn khr_texture_transform_in_lodplan_uvs_is_the_flip_conjugate() {
    for (offset, rotation, scale) in [
        ([0.0, 0.0], 0.0, [1.0, 1.0]),
        ([0.5, 0.0], 0.0, [1.0, 1.0]),
        ([-0.2, -0.1], 0.3, [1.5, 1.5]),
        ([0.1, 0.7], -1.2, [0.5, 3.0]),
    ] {
        let t = twin_uv_transform(khr(offset, rotation, scale));
        let mapper = serde_json::from_value::<lodplan::scene::UvTransform>(t)
            .unwrap()
            .mapper();
        let map = khr(offset, rotation, scale);
        for p in [
            Vec2::new(0.3, 0.8),
            Vec2::new(-1.0, 2.0),
            Vec2::new(0.0, 0.0),
        ] {
            let flip = |p: Vec2| Vec2::new(p.x, 1.0 - p.y);
            let want = flip(map(flip(p)));
            assert!(
                (mapper(p) - want).length() < 1e-5,
                "{p}: {} vs {want}",
                mapper(p)
            );
        }
    }
}

#[test]
fn real_assets_plan_bake_and_replan_identically() {
    for (scene, textures) in [("texture_transform.json", 5), ("controller.json", 3)] {
        let path = fixtures().join(scene);
        let plan = plan_of(&path);
        assert_eq!(plan.textures.len(), textures, "{scene}");
        assert!(
            plan.textures.iter().all(|t| t.width >= 1 && t.height >= 1),
            "{scene}"
        );
        assert_eq!(plan_of(&path), plan, "{scene}: the same plan twice");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("bake");
        assert_success(&bake_cpu(&path, &out, &[]));
        let manifest: lodplan::bake::Manifest =
            serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap())
                .unwrap();
        for t in &plan.textures {
            let baked = manifest.textures.iter().find(|b| b.name == t.name).unwrap();
            let img = image::open(out.join(&baked.path)).unwrap();
            assert_eq!(
                (img.width(), img.height()),
                (t.width, t.height),
                "{scene}: {}",
                t.name
            );
        }
    }
    // The controller's textures are JPEGs inside the .glb, the metallic-roughness map packed.
    let plan = plan_of(&fixtures().join("controller.json"));
    assert!(plan.textures.iter().any(
        |t| t.name.ends_with("Roughness") && t.usage == lodplan::texture::TextureUsage::Packed
    ));
}

/// An edit that breaks the quad glTF.
type Breakage = fn(&mut Value);

fn plan_cli(scene: &Path, output: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "plan",
            scene.to_str().unwrap(),
            "--backend",
            "cpu",
            "-o",
            output.to_str().unwrap(),
        ])
        .output()
        .unwrap()
}

/// Runs `lodplan plan` on a broken copy of the quad glTF and returns its error, checking that it
/// failed and wrote nothing.
fn refused(edit: Breakage) -> String {
    let (dir, mut gltf) = plain_quad_with_camera();
    edit(&mut gltf);
    let path = dir.write("quad.gltf", &gltf.to_string());
    let plan = dir.path("plan.json");
    let output = plan_cli(&path, &plan);
    assert!(!output.status.success(), "a broken glTF planned");
    assert!(!plan.exists(), "a refused glTF wrote a plan");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn a_gltf_given_directly_plans_from_its_cameras_and_bad_files_are_refused_by_name() {
    // Intact, with a camera: it plans from that camera.
    let (dir, gltf) = plain_quad_with_camera();
    let path = dir.write("quad.gltf", &gltf.to_string());
    let plan = dir.path("plan.json");
    assert_success(&plan_cli(&path, &plan));
    let scene = load_scene(&path).unwrap();
    assert_eq!(scene.camera_names, vec!["view".to_string()]);
    assert_eq!(scene.cameras[0].eye, glam::Vec3::new(0.0, 0.0, 3.0));

    let cases: Vec<(&str, Breakage)> = vec![
        ("has no camera", |g| {
            g.as_object_mut().unwrap().remove("cameras");
            g["nodes"].as_array_mut().unwrap().pop();
            g["scenes"][0]["nodes"] = json!([0]);
        }),
        ("missing.bin", |g| {
            g["buffers"][0]["uri"] = json!("missing.bin")
        }),
        ("nothere.png", |g| {
            g["images"][0]["uri"] = json!("nothere.png")
        }),
        ("accessor 0", |g| g["accessors"][0]["count"] = json!(400)),
        ("baseColorTexture.index", |g| {
            g["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = json!(7)
        }),
        ("KHR_draco_mesh_compression", |g| {
            g["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
            g["extensionsUsed"] = json!(["KHR_texture_transform", "KHR_draco_mesh_compression"]);
        }),
        ("index 9", |g| {
            // Rewrite the index buffer through a second buffer holding an index past the vertices.
            let bytes: [u16; 4] = [0, 1, 9, 0];
            let uri = format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(bytemuck::cast_slice(&bytes))
            );
            g["buffers"]
                .as_array_mut()
                .unwrap()
                .push(json!({ "uri": uri, "byteLength": 8 }));
            g["bufferViews"][2] = json!({ "buffer": 1, "byteOffset": 0, "byteLength": 6 });
            g["accessors"][2]["count"] = json!(3);
        }),
    ];
    for (needle, edit) in cases {
        let error = refused(edit);
        assert!(
            error.contains(needle) && error.contains("quad.gltf"),
            "{needle}: {error}"
        );
    }
}

/// `node tests/validate_gltf.js` on `file`: the validator's error count and messages. `None`
/// (with a note) where `scripts/test` has not installed the validator, which with
/// `LODPLAN_REQUIRE_REFEREE=1` fails instead.
/// glTF does not ask for unique names: two materials called the same and two nodes called the
/// same still load, as distinct materials and objects.
#[test]
fn repeated_gltf_names_are_made_unique() {
    let (dir, mut gltf) = plain_quad_with_camera();
    let material = gltf["materials"][0].clone();
    gltf["materials"].as_array_mut().unwrap().push(material);
    add_quad_instance(&mut gltf, 1, "quad", [1.0, 0.0, 0.0]);
    let path = dir.write("quad.gltf", &gltf.to_string());
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e:#}"));
    let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(names, ["quad/quad", "quad/quad~3"]);
    assert_ne!(scene.objects[0].material, scene.objects[1].material);
    assert_eq!(
        scene.textures.len(),
        1,
        "one image in one usage is one texture"
    );
}

/// `--camera NAME` plans for that view alone (a second glTF camera far away would need less);
/// a name that is not a view is refused with the views listed, nothing written.
#[test]
fn camera_selects_one_view_by_name() {
    let (dir, mut gltf) = plain_quad_with_camera();
    gltf["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "name": "far", "camera": 0, "translation": [0, 0, 30] }));
    gltf["scenes"][0]["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!(3));
    let path = dir.write("quad.gltf", &gltf.to_string());
    let plan_with = |extra: &[&str], out: &str| {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
            .args([
                "plan",
                path.to_str().unwrap(),
                "--backend",
                "cpu",
                "--reproducible",
                "-o",
            ])
            .arg(dir.path(out))
            .args(extra)
            .output()
            .unwrap();
        (output, dir.path(out))
    };
    let read =
        |p: &Path| -> Plan { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let (both, both_path) = plan_with(&[], "both.json");
    assert_success(&both);
    let (far, far_path) = plan_with(&["--camera", "far"], "far.json");
    assert_success(&far);
    let (near, near_path) = plan_with(&["--camera", "view"], "near.json");
    assert_success(&near);
    let (b, f, n) = (read(&both_path), read(&far_path), read(&near_path));
    assert_eq!(
        b.textures[0].width, n.textures[0].width,
        "the near view decides"
    );
    let needs = |p: &Plan| p.textures[0].required.expect("a seen texture")[0];
    assert!(needs(&f) < needs(&n), "the far view needs less");
    let (missing, missing_path) = plan_with(&["--camera", "nowhere"], "missing.json");
    assert!(!missing.status.success());
    assert!(!missing_path.exists());
    let error = String::from_utf8_lossy(&missing.stderr);
    assert!(
        error.contains("\"nowhere\"") && error.contains("\"view\", \"far\""),
        "{error}"
    );
}

/// A normal map's `KHR_texture_transform` is read as the base colour's is (the gltf crate hands
/// it out only as JSON): the same transform on both slots loads as the material's one, a
/// different one is refused naming both slots, and one that is not numbers names the slot.
#[test]
fn a_normal_maps_texture_transform_is_read() {
    let (dir, mut gltf) = plain_quad_with_camera();
    let transform = json!({ "offset": [0.1, 0.2], "rotation": 0.3, "scale": [2.0, 3.0] });
    let material = &mut gltf["materials"][0];
    material["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"] =
        transform.clone();
    material["normalTexture"] =
        json!({ "index": 0, "extensions": { "KHR_texture_transform": transform } });
    let path = dir.write("quad.gltf", &gltf.to_string());
    let scene = load_scene(&path).unwrap_or_else(|e| panic!("{e:#}"));
    let m = &scene.materials[scene.objects[0].material];
    assert!(
        (m.uv_transform.scale[1] - 3.0).abs() < 1e-6,
        "{:?}",
        m.uv_transform
    );
    assert!(m.slots.contains_key("normal"), "{:?}", m.slots.keys());
    for (edit, words) in [
        (
            json!({ "scale": [2.0, 2.0] }),
            &["normal", "different KHR_texture_transform"][..],
        ),
        (
            json!({ "offset": "left" }),
            &["slot normal", "must be numbers"][..],
        ),
    ] {
        gltf["materials"][0]["normalTexture"]["extensions"]["KHR_texture_transform"] = edit;
        let path = dir.write("quad.gltf", &gltf.to_string());
        let error = format!("{:#}", load_scene(&path).unwrap_err());
        for word in words {
            assert!(error.contains(word), "{word} not in: {error}");
        }
    }
}
