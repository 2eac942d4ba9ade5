//! OpenUSD output: every bake's `scene.usda`, read by Pixar's USD (PyPI `usd-core` in the
//! project's `.venv`, through `tests/usd_check.py`): no validator errors (the checks `usdchecker`
//! runs), `upAxis` Y and `metersPerUnit` 1, the terrain's tiles holding the manifest's
//! triangles, every mesh with normals and `st` per point, every texture a file of the bake, a
//! material's UV transform as the scene has it. With `LODPLAN_REQUIRE_REFEREE=1` (set by
//! `./scripts/test`) a missing `pxr` fails instead of skipping.

use crate::common::{assert_success, bake_cpu, demo_with, flat_frame_demo, venv_python};
use serde_json::{json, Value};
use std::path::Path;

fn check(python: &Path, bake: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/usd_check.py");
    let output = std::process::Command::new(python)
        .arg(script)
        .arg(bake.join("scene.usda"))
        .output()
        .unwrap();
    assert_success(&output);
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        report["errors"],
        json!([]),
        "validator errors in {}",
        bake.display()
    );
    assert_eq!(report["up_axis"], "Y");
    assert_eq!(report["meters_per_unit"], 1.0);
    for (path, mesh) in report["meshes"].as_object().unwrap() {
        let points = &mesh["points"];
        assert!(mesh["all_triangles"].as_bool().unwrap(), "{path}");
        assert_eq!(&mesh["normals"], points, "{path}: normals per point");
        assert!(mesh["material"].is_string(), "{path}: bound");
    }
    for (path, material) in report["materials"].as_object().unwrap() {
        for file in material["files"].as_array().unwrap() {
            let file = bake.join(file.as_str().unwrap());
            assert!(
                file.is_file(),
                "{path}: {} is not in the bake",
                file.display()
            );
        }
    }
    report
}

#[test]
fn a_tiled_terrain_bake_is_valid_usd_holding_the_manifests_triangles() {
    let Some(python) = venv_python("pxr.Usd") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // The flat frame: one map, one material for every tile.
    let demo = flat_frame_demo(dir.path());
    let out = dir.path().join("bake");
    assert_success(&bake_cpu(
        &demo,
        &out,
        &["--tile-leaves", "8", "--no-uniform"],
    ));
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let report = check(&python, &out);
    let terrain = &manifest["objects"][0];
    let tiles: Vec<&Value> = (report["meshes"].as_object().unwrap().iter())
        .filter(|(path, _)| path.starts_with("/World/terrain/"))
        .map(|(_, mesh)| mesh)
        .collect();
    assert_eq!(tiles.len(), terrain["tiles"].as_array().unwrap().len());
    assert!(tiles.len() > 1, "tiled");
    let triangles: u64 = tiles.iter().map(|t| t["triangles"].as_u64().unwrap()).sum();
    assert_eq!(triangles, terrain["triangles"].as_u64().unwrap());
    // The terrain's material is the ground's (its own copy, as the glTF's: the map is wired in).
    let bound = tiles[0]["material"].as_str().unwrap();
    assert!(bound.starts_with("/World/Materials/ground"), "{bound}");
    for tile in &tiles {
        assert_eq!(tile["st"], tile["points"], "terrain UVs per point");
        assert_eq!(tile["material"], bound);
    }
    // The ground's albedo and the terrain's tangent-space normal map are read.
    let ground = &report["materials"][bound];
    let files = ground["files"].as_array().unwrap();
    assert!(
        files
            .iter()
            .any(|f| f.as_str().unwrap().ends_with("tangent.png")),
        "{files:?}"
    );
    assert_eq!(ground["uv_transform"]["scale"], json!([6.0, 6.0]));
    assert_eq!(ground["normal"]["wrap"], json!(["clamp", "clamp"]));
    assert_eq!(report["cameras"], json!(["/World/overview"]));
}

/// In its mesh's frame, each tile of a tiled bake binds a material of its own whose normal
/// reader takes the tile's window of the map, through its own transform of the terrain's UVs
/// (the glTF's `KHR_texture_transform` on the `normalTexture`, in USD's v-up UVs).
#[test]
fn a_tiled_mesh_frame_bake_reads_each_tiles_window_in_usd() {
    let Some(python) = venv_python("pxr.Usd") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // The default frame, the mesh's.
    let demo = demo_with(dir.path(), |_| {});
    let out = dir.path().join("bake");
    assert_success(&bake_cpu(
        &demo,
        &out,
        &["--tile-leaves", "8", "--no-uniform"],
    ));
    let manifest = lodplan::bake::Manifest::load(&out).unwrap();
    let report = check(&python, &out);
    let terrain = &manifest.objects[0];
    let mut bound = std::collections::BTreeSet::new();
    for (path, mesh) in report["meshes"].as_object().unwrap() {
        if !path.starts_with("/World/terrain/") {
            continue;
        }
        let material = &report["materials"][mesh["material"].as_str().unwrap()];
        let normal = &material["normal"];
        let file = normal["file"].as_str().unwrap();
        let tile = (terrain.tiles.iter())
            .find(|t| t.normal_map.as_ref().is_some_and(|m| m.path == file))
            .unwrap_or_else(|| panic!("{path} reads {file}, no tile's map"));
        let window = tile.normal_map.as_ref().unwrap().window;
        // glTF's (offset, scale) in v-down UVs; USD's v-up translation is 1 - oy - sy.
        let (offset, scale) = window.texture_transform();
        let t = &normal["transform"];
        let close = |a: &Value, b: f64| (a.as_f64().unwrap() - b).abs() < 1e-4 * b.abs().max(1.0);
        assert!(
            close(&t["scale"][0], scale[0]) && close(&t["scale"][1], scale[1]),
            "{t}"
        );
        assert!(close(&t["translation"][0], offset[0]), "{t}");
        assert!(
            close(&t["translation"][1], 1.0 - offset[1] - scale[1]),
            "{t}"
        );
        assert_eq!(normal["wrap"], json!(["clamp", "clamp"]));
        // The albedo keeps the ground's own transform.
        assert_eq!(material["uv_transform"]["scale"], json!([6.0, 6.0]));
        bound.insert(file.to_string());
    }
    let with_triangles = terrain.tiles.iter().filter(|t| t.bin.is_some()).count();
    assert!(with_triangles > 1);
    assert_eq!(bound.len(), with_triangles, "one map per tile");
}

#[test]
fn a_gltf_assets_texture_transforms_reach_usd_as_the_scene_has_them() {
    let Some(python) = venv_python("pxr.Usd") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = root.join("terrain_fixtures/gltf/texture_transform.json");
    let out = dir.path().join("bake");
    assert_success(&bake_cpu(&scene, &out, &[]));
    let report = check(&python, &out);
    let loaded = lodplan::scene::load_scene(&scene).unwrap();
    let mut transformed = 0;
    for material in &loaded.materials {
        let t = material.uv_transform;
        if t == lodplan::scene::UvTransform::default() {
            continue;
        }
        let usd = (report["materials"].as_object().unwrap().iter())
            .find(|(path, m)| {
                let id: String = (material.name.chars())
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                path.ends_with(&format!("/{id}")) && !m["uv_transform"].is_null()
            })
            .map(|(_, m)| &m["uv_transform"])
            .unwrap_or_else(|| panic!("{}: no UV transform in USD", material.name));
        let close = |a: &Value, b: f32| (a.as_f64().unwrap() - b as f64).abs() < 1e-4;
        assert!(close(&usd["scale"][0], t.scale[0]) && close(&usd["scale"][1], t.scale[1]));
        assert!(
            close(&usd["rotation"], t.rotation_deg),
            "{}: {usd}",
            material.name
        );
        assert!(close(&usd["translation"][0], t.offset[0]));
        assert!(close(&usd["translation"][1], t.offset[1]));
        transformed += 1;
    }
    assert!(transformed >= 3, "{transformed} transformed materials");
}
