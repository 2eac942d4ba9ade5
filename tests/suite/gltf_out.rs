//! glTF 2.0 output: the baked `scene.gltf` passes the Khronos validator, loads in Blender as
//! baked, replans to the sizes it holds, and carries the input's materials as they came.

use super::gltf::{add_quad_instance, fixtures, plain_quad_with_camera, plan_of};
use crate::common;
use common::*;
use glam::{Vec3, Vec4};
use lodplan::scene::load_scene;
use serde_json::{json, Value};
use std::path::Path;

fn khronos_validator(file: &Path) -> Option<(u64, Vec<String>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let module = root.join(".tools/gltf-validator/node_modules/gltf-validator");
    if !module.join("package.json").exists() {
        if std::env::var("LODPLAN_REQUIRE_REFEREE").as_deref() == Ok("1") {
            panic!(
                "LODPLAN_REQUIRE_REFEREE=1 but {} is missing",
                module.display()
            );
        }
        eprintln!(
            "glTF validator skipped: no {} (./scripts/test installs it)",
            module.display()
        );
        return None;
    }
    let output = std::process::Command::new("node")
        .arg(root.join("tests/validate_gltf.js"))
        .arg(&module)
        .arg(file)
        .output()
        .expect("node runs");
    assert_success(&output);
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    let messages = report["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap().to_string());
    Some((report["errors"].as_u64().unwrap(), messages.collect()))
}

/// The plan's bake alone (the glTF holds no uniform reference, and it is 200 MB of the demo's).
fn bake_to(scene: &Path, out: &Path) -> lodplan::bake::Manifest {
    assert_success(&bake_cpu(scene, out, &["--no-uniform"]));
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn every_baked_gltf_passes_the_khronos_validator() {
    let dir = tempfile::tempdir().unwrap();
    // The default frame, the mesh's: per-vertex normals and tangents, the map baked against them.
    let mesh_frame = demo_with(dir.path(), |_| {});
    let flat_frame = flat_frame_demo(dir.path());
    for (name, scene, extra) in [
        // One frame and one map for every vertex and tile.
        ("demo in the flat frame", flat_frame.clone(), &[][..]),
        // In tiles: one primitive and one buffer file per tile.
        (
            "demo in the flat frame in tiles",
            flat_frame,
            &["--tile-leaves", "8"][..],
        ),
        ("demo in its mesh's frame", mesh_frame.clone(), &[]),
        // Each tile its own window of the map, in its own frame, through KHR_texture_transform.
        (
            "demo in its mesh's frame in tiles",
            mesh_frame,
            &["--tile-leaves", "8"],
        ),
        (
            "texture_transform",
            fixtures().join("texture_transform.json"),
            &[],
        ),
        ("controller", fixtures().join("controller.json"), &[]),
    ] {
        let out = dir.path().join(name);
        // The glTF holds the plan's meshes only.
        let extra = [extra, &["--no-uniform"]].concat();
        assert_success(&bake_cpu(&scene, &out, &extra));
        let manifest = lodplan::bake::Manifest::load(&out).unwrap();
        // Without the validator (outside `./scripts/test`) the other checks still run.
        if let Some((errors, messages)) = khronos_validator(&out.join(&manifest.gltf)) {
            assert_eq!(errors, 0, "{name}: {messages:#?}");
        }
        // Every terrain's tiles are its mesh's primitives, vertex for vertex.
        let (document, _, _) = gltf::import(out.join(&manifest.gltf)).unwrap();
        for object in &manifest.objects {
            let node = (document.nodes())
                .find(|n| n.name() == Some(object.name.as_str()))
                .unwrap();
            let primitives: Vec<_> = node.mesh().unwrap().primitives().collect();
            assert_eq!(primitives.len(), object.tiles.len(), "{name}");
            let vertices: usize = (primitives.iter())
                .map(|p| p.get(&gltf::Semantic::Positions).unwrap().count())
                .sum();
            assert_eq!(vertices, object.vertices, "{name}");
        }
    }
    tiles_maps_are_windows_of_the_whole_map(
        &dir.path().join("demo in its mesh's frame"),
        &dir.path().join("demo in its mesh's frame in tiles"),
    );
}

/// A tiled mesh-frame bake's tiles each read their own map through their own material, a
/// window of the whole bake's that covers it with the others: mostly the same texels well
/// inside the tile, where its triangles and tangents are the whole mesh's (measured on the
/// demo: 82 %; shifted by one texel, 0.2 %). Not all: a TIN's long triangles reach inside from
/// the tile's border, whose vertices' tangents see the tile's side only, as Blender's
/// MikkTSpace of the tile's primitive does (`blender_imports_the_baked_gltf_as_baked`); the
/// reading is checked in the tile's own frame by `terrain::mesh_frame`'s tests.
fn tiles_maps_are_windows_of_the_whole_map(whole: &Path, tiled: &Path) {
    let [whole_bake, tiled_bake] =
        [whole, tiled].map(|d| lodplan::bake::Manifest::load(d).unwrap());
    let (object, tiles) = (&whole_bake.objects[0], &tiled_bake.objects[0]);
    let whole_map = object.tiles[0]
        .normal_map
        .as_ref()
        .expect("the whole mesh's map");
    assert!(whole_map.window.is_whole());
    assert_eq!(object.normal_map.as_ref().unwrap().tangent_path, None);
    // The glTF's texture bytes count the tiles' windows, which overlap (measured on the demo:
    // 0.29 MB over its 0.70 MB map), never less than the whole map nor a second map more.
    let map_bytes = lodplan::scene::TextureUsage::Normal.bytes_at(whole_map.window.size);
    let extra = (tiled_bake.gltf_texture_bytes()).saturating_sub(whole_bake.gltf_texture_bytes());
    assert!(
        tiled_bake.gltf_texture_bytes() > whole_bake.gltf_texture_bytes() && extra < map_bytes,
        "tiles' windows add {extra} bytes to a {map_bytes}-byte map"
    );
    let decode = |path: &Path| image::open(path).unwrap().to_rgb8();
    let reference = decode(&whole.join(&whole_map.path));
    let gltf: Value =
        serde_json::from_str(&std::fs::read_to_string(tiled.join(&tiled_bake.gltf)).unwrap())
            .unwrap();
    let mut covered = vec![false; (reference.width() * reference.height()) as usize];
    let (mut same, mut texels) = (0usize, 0usize);
    for tile in tiles.tiles.iter().filter(|t| t.bin.is_some()) {
        let map = tile.normal_map.as_ref().expect("every tile its own map");
        assert!(!map.window.is_whole(), "{:?}", tile.cell);
        // The glTF's material for this tile reads this file through the window's transform.
        let material = (gltf["materials"].as_array().unwrap().iter())
            .find(|m| {
                let image = &gltf["images"]
                    [m["normalTexture"]["index"].as_u64().unwrap_or(u64::MAX) as usize];
                image["uri"] == json!(map.path)
            })
            .unwrap_or_else(|| panic!("no material reads {}", map.path));
        let (offset, scale) = map.window.texture_transform();
        let khr = &material["normalTexture"]["extensions"]["KHR_texture_transform"];
        assert_eq!(khr["offset"], json!(offset), "{}", map.path);
        assert_eq!(khr["scale"], json!(scale), "{}", map.path);
        let own = decode(&tiled.join(&map.path));
        assert_eq!([own.width(), own.height()], map.window.size);
        let [cx, cy] = map.window.corner;
        // The tile's rectangle in texels, rows from the top, less a margin of 3 texels.
        let rect = (tile
            .regions
            .iter()
            .map(|&r| tiles.regions[r as usize].uv_rect))
        .fold(
            [f32::MAX, f32::MAX, f32::MIN, f32::MIN],
            |[a, b, c, d], [u0, v0, u1, v1]| [a.min(u0), b.min(v0), c.max(u1), d.max(v1)],
        );
        let [w, h] = [reference.width(), reference.height()].map(|n| n as f32);
        let inside = |x: u32, y: u32| {
            let (u, t) = ((x as f32 + 0.5) / w, (y as f32 + 0.5) / h);
            let margin = [3.0 / w, 3.0 / h];
            u > rect[0] + margin[0]
                && u < rect[2] - margin[0]
                && 1.0 - t > rect[1] + margin[1]
                && 1.0 - t < rect[3] - margin[1]
        };
        for (x, y, texel) in own.enumerate_pixels() {
            let theirs = reference.get_pixel(x + cx, y + cy);
            covered[((y + cy) * reference.width() + x + cx) as usize] = true;
            if !inside(x + cx, y + cy) {
                continue;
            }
            texels += 1;
            same += usize::from(texel == theirs);
        }
    }
    assert!(
        covered.iter().all(|&c| c),
        "the tiles' windows leave texels out"
    );
    let share = same as f64 / texels as f64;
    assert!(
        share > 0.5,
        "only {share:.3} of the tiles' texels are the whole map's"
    );
}

/// Planning the baked glTF (same render size, its own cameras) asks for the sizes it holds:
/// the cameras, meshes, UVs and transforms came back as they went out.
#[test]
fn a_baked_gltf_replans_to_the_sizes_it_holds() {
    for scene in ["texture_transform.json", "controller.json"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("bake");
        let manifest = bake_to(&fixtures().join(scene), &out);
        let original: Value =
            serde_json::from_str(&std::fs::read_to_string(fixtures().join(scene)).unwrap())
                .unwrap();
        let again = dir.path().join("again.json");
        std::fs::write(
            &again,
            json!({ "render": original["render"], "materials": [],
                    "objects": [{ "name": "baked", "gltf": { "path": "bake/scene.gltf", "cameras": true } }] })
            .to_string(),
        )
        .unwrap();
        let loaded = load_scene(&again).unwrap();
        let first = load_scene(&fixtures().join(scene)).unwrap();
        assert_eq!(loaded.cameras.len(), 1, "{scene}");
        let (a, b) = (loaded.cameras[0], first.cameras[0]);
        assert!(
            (a.eye - b.eye).length() < 1e-5,
            "{scene}: eye {} vs {}",
            a.eye,
            b.eye
        );
        let (da, db) = (
            (a.target - a.eye).normalize(),
            (b.target - b.eye).normalize(),
        );
        assert!(
            da.dot(db) > 1.0 - 1e-6,
            "{scene}: view direction {da} vs {db}"
        );
        // Every mesh's UVs and every material's transform come back as they went out.
        assert_eq!(loaded.objects.len(), first.objects.len(), "{scene}");
        for (a, b) in loaded.objects.iter().zip(&first.objects) {
            let (lodplan::scene::Geometry::Mesh(ma), lodplan::scene::Geometry::Mesh(mb)) =
                (&a.geometry, &b.geometry)
            else {
                panic!("{scene}: meshes came back as something else");
            };
            let (ua, ub) = (ma.uvs.as_ref().unwrap(), mb.uvs.as_ref().unwrap());
            let worst = ua
                .iter()
                .zip(ub)
                .map(|(p, q)| (*p - *q).length())
                .fold(0.0, f32::max);
            assert!(worst < 1e-6, "{scene}, {}: UVs moved by {worst}", b.name);
            let (ta, tb) = (
                loaded.materials[a.material].uv_transform,
                first.materials[b.material].uv_transform,
            );
            let moved = (0..2)
                .map(|k| (ta.scale[k] - tb.scale[k]).abs() + (ta.offset[k] - tb.offset[k]).abs())
                .sum::<f32>()
                + (ta.rotation_deg - tb.rotation_deg).abs();
            assert!(
                moved < 1e-4,
                "{scene}, {}: uv_transform {ta:?} came back as {tb:?}",
                b.name
            );
        }
        let plan = plan_of(&again);
        assert_eq!(plan.textures.len(), manifest.textures.len(), "{scene}");
        let last = |name: &str| name.rsplit('/').next().unwrap().to_string();
        for t in &plan.textures {
            let baked = manifest
                .textures
                .iter()
                .find(|b| last(&b.name) == last(&t.name))
                .unwrap();
            for (got, held) in [(t.width, baked.width), (t.height, baked.height)] {
                assert!(
                    got <= held && got + 1 >= held,
                    "{scene}: {} replans at {got}, holds {held}",
                    t.name
                );
            }
        }
    }
}

/// Blender's own glTF importer reads the baked glTF of the demo (terrain, OBJ meshes, mirror,
/// procedural textures) and of the controller with the meshes, triangles, cameras and image
/// sizes the bake wrote.
#[test]
fn blender_imports_the_baked_gltf_as_baked() {
    let Some(blender) = blender() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mesh_frame = demo_with(dir.path(), |_| {});
    let flat_frame = flat_frame_demo(dir.path());
    for (name, scene, extra) in [
        ("demo-flat-frame", flat_frame, &[][..]),
        ("demo-mesh-frame", mesh_frame.clone(), &[]),
        // Each tile its own map and material, through KHR_texture_transform.
        ("demo-mesh-frame-tiles", mesh_frame, &["--tile-leaves", "8"]),
        ("controller", fixtures().join("controller.json"), &[]),
    ] {
        let out = dir.path().join(name);
        assert_success(&bake_cpu(
            &scene,
            &out,
            &[extra, &["--no-uniform"]].concat(),
        ));
        let manifest = lodplan::bake::Manifest::load(&out).unwrap();
        let report_path = dir.path().join(format!("{name}.blender.json"));
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/blender_import_gltf.py");
        let output = std::process::Command::new(&blender)
            .args(["-b", "--factory-startup", "-noaudio", "-P"])
            .arg(&script)
            .arg("--")
            .arg(out.join(&manifest.gltf))
            .arg(&report_path)
            .output()
            .unwrap();
        assert_success(&output);
        let report: Value =
            serde_json::from_str(&std::fs::read_to_string(&report_path).unwrap()).unwrap();
        let loaded = load_scene(&scene).unwrap();
        // Every object a mesh of its own, with its triangles (a terrain's: the planned bake's).
        let meshes = report["meshes"].as_object().unwrap();
        assert_eq!(meshes.len(), loaded.objects.len(), "{name}: {meshes:?}");
        for object in &loaded.objects {
            let want = match &object.geometry {
                lodplan::scene::Geometry::Mesh(m) => m.triangles.len(),
                lodplan::scene::Geometry::Terrain(_) => {
                    manifest
                        .objects
                        .iter()
                        .find(|o| o.name == object.name)
                        .unwrap()
                        .triangles
                }
            };
            assert_eq!(
                meshes[&object.name].as_u64(),
                Some(want as u64),
                "{name}: {}",
                object.name
            );
        }
        // Blender wires each terrain's tangent-space map, and its own tangent space (MikkTSpace
        // from the normals and UVs) is the frame the map was baked in.
        let maps = report["normal_maps"].as_object().unwrap();
        for object in &loaded.objects {
            let lodplan::scene::Geometry::Terrain(terrain) = &object.geometry else {
                continue;
            };
            let seen = &maps[&object.name];
            let image = seen["image"].as_str().unwrap();
            assert!(image.contains("tangent"), "{name}: Blender wired {image}");
            if terrain.normal_frame == lodplan::terrain::NormalFrame::Mesh {
                blender_frames_are_the_baked_ones(&out.join(&manifest.gltf), &object.name, seen);
                continue;
            }
            let frame = terrain.tangent_frame();
            for (axis, want) in [
                ("tangent", frame.tangent),
                ("bitangent", frame.bitangent),
                ("normal", frame.normal),
            ] {
                let v = &seen[axis];
                let got = Vec3::new(
                    v[0].as_f64().unwrap() as f32,
                    v[1].as_f64().unwrap() as f32,
                    v[2].as_f64().unwrap() as f32,
                );
                assert!(
                    got.normalize().dot(want) > 0.999,
                    "{name}, {}: Blender's {axis} {got} against the map's {want}",
                    object.name
                );
            }
        }
        // Every material a mesh uses, by its name.
        let gltf: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(&manifest.gltf)).unwrap())
                .unwrap();
        let blender_materials = report["materials"].as_array().unwrap();
        for mesh in gltf["meshes"].as_array().unwrap() {
            let m = mesh["primitives"][0]["material"].as_u64().unwrap() as usize;
            let material = &gltf["materials"][m]["name"];
            assert!(
                blender_materials.contains(material),
                "{name}: {material} not among {blender_materials:?}"
            );
        }
        let mut cameras: Vec<String> = loaded.camera_names.clone();
        cameras.sort();
        assert_eq!(report["cameras"], json!(cameras), "{name}");
        let mut sizes: Vec<[u64; 2]> = report["images"]
            .as_object()
            .unwrap()
            .values()
            .map(|s| [s[0].as_u64().unwrap(), s[1].as_u64().unwrap()])
            .collect();
        // Blender loads the images materials use (data maps glTF has no slot for are in
        // extras): those, at their baked sizes.
        let mut used = std::collections::BTreeSet::new();
        for m in gltf["materials"].as_array().unwrap() {
            let pbr = &m["pbrMetallicRoughness"];
            for info in [
                &pbr["baseColorTexture"],
                &pbr["metallicRoughnessTexture"],
                &m["normalTexture"],
                &m["occlusionTexture"],
                &m["emissiveTexture"],
            ] {
                if let Some(t) = info["index"].as_u64() {
                    used.insert(gltf["textures"][t as usize]["source"].as_u64().unwrap() as usize);
                }
            }
        }
        let mut baked: Vec<[u64; 2]> = used
            .iter()
            .map(|&i| {
                let uri = gltf["images"][i]["uri"].as_str().unwrap();
                let (w, h) = image::image_dimensions(out.join(uri)).unwrap();
                [w as u64, h as u64]
            })
            .collect();
        sizes.sort();
        baked.sort();
        assert!(!baked.is_empty(), "{name}: no material uses a texture");
        assert_eq!(sizes, baked, "{name}: image sizes as Blender read them");
    }
}

/// What lodplan does not plan passes through the bake as it came: a glTF material's factors,
/// alpha mode and cut-off, double-sidedness and emissive strength reach the baked glTF and load
/// back equal. `MASK` stays a cut-out (planned opaque), `BLEND` a blend (planned as glass, but
/// not rewritten as transmission); a scene file's glass is written as transmission.
#[test]
fn material_factors_and_alpha_modes_pass_through_the_bake() {
    let (dir, mut gltf) = plain_quad_with_camera();
    let cut_out = &mut gltf["materials"][0];
    cut_out["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.5, 0.25, 1.0, 0.75]);
    cut_out["pbrMetallicRoughness"]["metallicFactor"] = json!(0.25);
    cut_out["pbrMetallicRoughness"]["roughnessFactor"] = json!(0.75);
    cut_out["emissiveFactor"] = json!([0.125, 0.25, 0.5]);
    cut_out["alphaMode"] = json!("MASK");
    cut_out["alphaCutoff"] = json!(0.25);
    cut_out["doubleSided"] = json!(true);
    cut_out["extensions"] =
        json!({ "KHR_materials_emissive_strength": { "emissiveStrength": 4.0 } });
    let mut blend = cut_out.clone();
    blend["name"] = json!("blend");
    blend["alphaMode"] = json!("BLEND");
    blend.as_object_mut().unwrap().remove("alphaCutoff");
    gltf["materials"].as_array_mut().unwrap().push(blend);
    gltf["extensionsUsed"]
        .as_array_mut()
        .unwrap()
        .push(json!("KHR_materials_emissive_strength"));
    add_quad_instance(&mut gltf, 1, "blended", [0.5, 0.0, 0.5]);
    dir.write("quad.gltf", &gltf.to_string());
    // Beside it, a scene file's pane of glass.
    let scene = dir.write(
        "scene.json",
        &json!({ "render": { "width": 320, "height": 240 },
                 "materials": [{ "name": "glass", "transparent": true }],
                 "objects": [
                     { "name": "q", "gltf": { "path": "quad.gltf", "cameras": true } },
                     { "name": "pane", "material": "glass", "mesh": { "path": "quad.obj" },
                       "transform": { "translate": [0, 0, 1] } }] })
        .to_string(),
    );
    let original = load_scene(&scene).unwrap_or_else(|e| panic!("{e:#}"));
    let flags: Vec<bool> = original.materials.iter().map(|m| m.transparent).collect();
    // The scene file's glass, then the glTF's two and its default material.
    assert_eq!(flags, [true, false, true, false]);
    let out = dir.path("bake");
    let manifest = bake_to(&scene, &out);
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(&manifest.gltf)).unwrap()).unwrap();
    let materials = &written["materials"];
    assert_eq!(materials[1]["alphaMode"], "MASK");
    assert_eq!(materials[1]["alphaCutoff"], 0.25);
    assert_eq!(materials[2]["alphaMode"], "BLEND");
    for m in [&materials[1], &materials[2]] {
        assert!(
            m["extensions"]["KHR_materials_transmission"].is_null(),
            "{m}"
        );
    }
    assert_eq!(
        materials[0]["extensions"]["KHR_materials_transmission"]["transmissionFactor"],
        1.0
    );
    // Loaded back, every material shades as it did (names gain the new object's prefix).
    let again = load_scene(&out.join(&manifest.gltf)).unwrap_or_else(|e| panic!("{e:#}"));
    for (before, after) in original.materials.iter().zip(&again.materials) {
        assert_eq!(before.shading, after.shading, "{}", before.name);
        assert_eq!(before.transparent, after.transparent, "{}", before.name);
    }
    if let Some((errors, messages)) = khronos_validator(&out.join(&manifest.gltf)) {
        assert_eq!(errors, 0, "{messages:#?}");
    }
}

/// A terrain baked against its mesh's frame (`normal_frame: mesh`): the NORMAL and TANGENT of
/// every vertex of node `name` in `gltf` are what Blender's importer and its MikkTSpace give
/// (`seen`: the import script's per-vertex frames), so the map is read in the frame it was baked
/// in (measured on the demo's plan: tangents within 0.03 degrees at the 99th percentile; a
/// handful of vertices on near-vertical cliffs, where the triangles' `dP/du` cancel in the
/// vertex's tangent plane, have a tangent neither side can pin down).
fn blender_frames_are_the_baked_ones(gltf: &Path, name: &str, seen: &Value) {
    let (document, buffers, _) = gltf::import(gltf).unwrap();
    let node = document.nodes().find(|n| n.name() == Some(name)).unwrap();
    // A tiled bake's primitives, one per tile, in order: Blender joins them so.
    let (mut normals, mut tangents) = (Vec::<Vec3>::new(), Vec::<Vec4>::new());
    for primitive in node.mesh().unwrap().primitives() {
        let reader = primitive.reader(|b| Some(&buffers[b.index()]));
        normals.extend(reader.read_normals().unwrap().map(Vec3::from));
        tangents.extend(reader.read_tangents().unwrap().map(Vec4::from));
    }
    let vector = |v: &Value| {
        let c = |k: usize| v[k].as_f64().unwrap() as f32;
        Vec3::new(c(0), c(1), c(2))
    };
    let theirs =
        |key: &str| -> Vec<Vec3> { seen[key].as_array().unwrap().iter().map(vector).collect() };
    let (their_tangents, their_normals) = (theirs("vertex_tangents"), theirs("vertex_normals"));
    assert_eq!(
        their_normals.len(),
        normals.len(),
        "{name}: Blender's vertices"
    );
    let distinct = normals
        .iter()
        .filter(|n| n.distance(normals[0]) > 0.01)
        .count();
    assert!(
        distinct * 2 > normals.len(),
        "{name}: the mesh's own normals, not one frame's"
    );
    let degrees = |a: Vec3, b: Vec3| a.angle_between(b).to_degrees();
    let normal_worst = (normals.iter().zip(&their_normals))
        .map(|(&a, &b)| degrees(a, b))
        .fold(0.0f32, f32::max);
    assert!(
        normal_worst < 0.5,
        "{name}: Blender's normals {normal_worst} degrees off"
    );
    let mut off: Vec<f32> = (tangents.iter().zip(&their_tangents))
        .map(|(&a, &b)| degrees(a.truncate(), b))
        .collect();
    off.sort_by(f32::total_cmp);
    let p99 = off[off.len() * 99 / 100];
    let astray = off.iter().filter(|&&a| a > 5.0).count();
    eprintln!(
        "{name}: MikkTSpace against the baked tangents: p99 {p99:.3} degrees, {astray} over 5"
    );
    assert!(p99 < 0.2, "{name}: p99 {p99} degrees");
    assert!(
        astray * 1000 < off.len(),
        "{name}: {astray} of {} over 5 degrees",
        off.len()
    );
}

/// The baked glTF's terrain carries its normal map in tangent space on the frame its NORMAL and
/// TANGENT attributes give (glTF's bitangent rule, `cross(normal, tangent) * w`): decoded there,
/// every texel is the object-space map's normal, to the two maps' 8-bit rounding.
#[test]
fn a_terrain_normal_map_in_tangent_space_gives_back_its_world_normals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bake");
    let flat_frame = flat_frame_demo(dir.path());
    let manifest = bake_to(&flat_frame, &out);
    let terrain = &manifest.objects[0];
    let world_map = terrain
        .normal_map
        .as_ref()
        .expect("the demo's terrain has a normal map");
    let (document, buffers, _) = gltf::import(out.join(&manifest.gltf)).unwrap();
    let node = document
        .nodes()
        .find(|n| n.name() == Some(terrain.name.as_str()))
        .unwrap();
    let primitive = node.mesh().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
    let tangents: Vec<[f32; 4]> = reader.read_tangents().unwrap().collect();
    assert!(
        normals.iter().all(|n| *n == normals[0]),
        "one frame for the mesh"
    );
    assert!(tangents.iter().all(|t| *t == tangents[0]));
    let n = Vec3::from(normals[0]);
    let t = Vec4::from(tangents[0]);
    let b = n.cross(t.truncate()) * t.w;
    let wired = primitive
        .material()
        .normal_texture()
        .unwrap()
        .texture()
        .source();
    let gltf::image::Source::Uri { uri, .. } = wired.source() else {
        panic!("the normal map is a file");
    };
    let decode = |path: &Path| -> Vec<Vec3> {
        let img = image::open(path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (world_map.width, world_map.height));
        img.pixels()
            .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 127.5 - 1.0)
            .collect()
    };
    let world = decode(&out.join(&world_map.path));
    let tangent = decode(&out.join(uri));
    let mut worst = 0.0f32;
    for (w, m) in world.iter().zip(&tangent) {
        let back = t.truncate() * m.x + b * m.y + n * m.z;
        worst = worst.max((back - *w).abs().max_element());
    }
    assert!(worst <= 2.0 / 127.5, "decoded {worst} from the world map");
    // The map is not flat: the test would see a wrong frame.
    let tilted = tangent.iter().filter(|m| m.z < 0.95).count();
    assert!(
        tilted * 20 > tangent.len(),
        "{tilted} of {} texels tilted",
        tangent.len()
    );
}
