//! Every reader against thousands of mutated inputs (scene JSON, OBJ, PNG and EXR height maps):
//! no panic, an error that names the file, and what loads is usable (finite, in range), and a
//! scene that loads plans without NaN. Mutations come from a fixed-seed generator, so a failure
//! reproduces; the failing input is printed.

use crate::common::{self, SceneDir};
use lodplan::lod::{plan_loaded, PlanRun};
use lodplan::mesh::TriMesh;
use lodplan::prepass::Backend;
use lodplan::scene::load_scene_str;
use lodplan::terrain::HeightMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// xorshift64*: deterministic, and enough to pick bytes.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Text fragments that readers must survive: numbers at the edges of f32, JSON structure.
const TOKENS: &[&str] = &[
    "-",
    "0",
    "1e40",
    "-1e40",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e-45",
    "]",
    "}",
    ",",
    "\"",
    "/",
    "4294967296",
    "-1",
    " ",
    "\n",
    "f 1 1 1",
    "v 1 2",
    "vt",
    "f 0 0 0",
    "f 9 9 9",
];

/// Bytes a text mutation writes: digits and the punctuation of JSON and OBJ.
const TEXT_BYTES: &[u8] = b" 0123456789-.e,:[]{}\"\nfv/";

/// One to three random edits: a byte replaced, a range deleted or repeated, a token inserted,
/// or the end cut off.
fn mutate(rng: &mut Rng, input: &[u8], text: bool) -> Vec<u8> {
    let mut out = input.to_vec();
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(out.len());
        match rng.below(5) {
            0 => {
                if let Some(b) = out.get_mut(at) {
                    *b = if text {
                        TEXT_BYTES[rng.below(TEXT_BYTES.len())]
                    } else {
                        rng.next() as u8
                    };
                }
            }
            1 => {
                let end = (at + 1 + rng.below(16)).min(out.len());
                out.drain(at..end);
            }
            2 => {
                let end = (at + 1 + rng.below(16)).min(out.len());
                let copy = out[at..end].to_vec();
                out.splice(at..at, copy);
            }
            3 => {
                let token = TOKENS[rng.below(TOKENS.len())].as_bytes();
                out.splice(at..at, token.iter().copied());
            }
            _ => out.truncate(at),
        }
    }
    out
}

/// Runs `read` on `cases` mutations of `seed_input` written to `path`; each must not panic, and
/// an error must name the file. `check` judges what loaded. Returns how many loaded.
fn fuzz<T>(
    path: &Path,
    seed_input: &[u8],
    text: bool,
    cases: usize,
    read: impl Fn(&Path) -> anyhow::Result<T>,
    check: impl Fn(&T) -> Result<(), String>,
) -> usize {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ seed_input.len() as u64);
    let name = path.file_name().unwrap().to_str().unwrap().to_string();
    let mut loaded = 0;
    for case in 0..cases {
        let input = mutate(&mut rng, seed_input, text);
        std::fs::write(path, &input).unwrap();
        let shown = || String::from_utf8_lossy(&input[..input.len().min(600)]).into_owned();
        match catch_unwind(AssertUnwindSafe(|| read(path))) {
            Err(_) => panic!("{name}, case {case}: the reader panicked on\n{}", shown()),
            Ok(Err(e)) => {
                let message = format!("{e:#}");
                assert!(message.contains(&name), "{name}, case {case}: {message}");
            }
            Ok(Ok(value)) => {
                if let Err(why) = check(&value) {
                    panic!("{name}, case {case}: loaded but {why}:\n{}", shown());
                }
                loaded += 1;
            }
        }
    }
    loaded
}

#[test]
fn mutated_obj_files_load_finite_and_in_range_or_fail_naming_the_file() {
    let dir = SceneDir::new();
    let obj = std::fs::read(dir.path("quad.obj")).unwrap();
    let loaded = fuzz(
        &dir.path("mutant.obj"),
        &obj,
        true,
        3000,
        TriMesh::load_obj,
        |mesh| {
            let n = mesh.positions.len() as u32;
            if !mesh.positions.iter().all(|p| p.is_finite()) {
                return Err("a position is not finite".into());
            }
            if mesh.uvs.iter().flatten().any(|t| !t.is_finite()) {
                return Err("a UV is not finite".into());
            }
            if mesh.triangles.iter().flatten().any(|&i| i >= n) {
                return Err("a triangle indexes past the vertices".into());
            }
            Ok(())
        },
    );
    assert!(loaded > 100, "the mutations still load sometimes: {loaded}");
}

#[test]
fn mutated_height_maps_load_finite_or_fail_naming_the_file() {
    let dir = SceneDir::new();
    let png_path = dir.path("seed.png");
    image::ImageBuffer::from_fn(9, 7, |x, y| image::Luma([(x * 7000 + y * 900) as u16]))
        .save(&png_path)
        .unwrap();
    let exr_path = dir.path("seed.exr");
    common::write_exr(&exr_path, 8, |u, v| u * u - v);
    let finite = |map: &HeightMap| {
        let n = (map.width * map.height) as usize;
        if map.values.len() != n {
            return Err(format!("{} values for {n} samples", map.values.len()));
        }
        match map.values.iter().all(|v| v.is_finite()) {
            true => Ok(()),
            false => Err("a sample is not finite".to_string()),
        }
    };
    for (seed, mutant) in [(&png_path, "mutant.png"), (&exr_path, "mutant.exr")] {
        let bytes = std::fs::read(seed).unwrap();
        let loaded = fuzz(
            &dir.path(mutant),
            &bytes,
            false,
            1500,
            HeightMap::load,
            finite,
        );
        eprintln!("{mutant}: {loaded} of 1500 loaded");
        // Both outcomes must occur: mutations that all fail test only the error path (and a
        // reader that refused everything would pass), mutations that all load test nothing of
        // it. Measured: 22 PNGs and 10 EXRs of 1500 load (most mutations break a PNG chunk's
        // CRC or an EXR header), so the bound is loose; a CRC-repairing mutator would load more.
        assert!(
            (5..1500).contains(&loaded),
            "{mutant}: {loaded} of 1500 mutations loaded"
        );
    }
}

/// Inputs that claim more than they hold are refused before lodplan allocates for them, naming
/// the file and what is wrong: a glTF accessor of two billion elements on a 36-byte view, a PNG
/// whose header says 60000 x 60000 (the image decoder's 512 MiB limit), a scene whose
/// procedural parameters nest 10^5 deep (serde_json's recursion limit of 128).
#[test]
fn inputs_that_claim_too_much_are_refused_naming_the_file() {
    let dir = SceneDir::new();
    let lodplan = |args: &[&str]| {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
            .args(args)
            .args(["--backend", "cpu"])
            .output()
            .unwrap();
        assert!(!output.status.success(), "{args:?} was accepted");
        String::from_utf8_lossy(&output.stderr).into_owned()
    };
    let triangle: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .chain([0u32, 1, 2].iter().flat_map(|i| i.to_le_bytes()))
        .collect();
    std::fs::write(dir.path("huge.bin"), &triangle).unwrap();
    let gltf = serde_json::json!({
        "asset": { "version": "2.0" }, "scene": 0, "scenes": [{ "nodes": [0, 1] }],
        "nodes": [{ "mesh": 0 }, { "camera": 0, "translation": [0, 0, 3] }],
        "cameras": [{ "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1 } }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1 }] }],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 2_000_000_000u32, "type": "VEC3",
              "min": [0, 0, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR" }],
        "bufferViews": [{ "buffer": 0, "byteLength": 36 },
                        { "buffer": 0, "byteOffset": 36, "byteLength": 12 }],
        "buffers": [{ "byteLength": 48, "uri": "huge.bin" }]
    });
    let gltf_path = dir.path("huge.gltf");
    std::fs::write(&gltf_path, gltf.to_string()).unwrap();
    let err = lodplan(&["plan", gltf_path.to_str().unwrap()]);
    assert!(
        err.contains("huge.gltf")
            && err.contains("2000000000 elements")
            && err.contains("out of range"),
        "{err}"
    );

    // A PNG header of 60000 x 60000 RGBA and almost no data.
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        let body: Vec<u8> = kind.iter().chain(data).copied().collect();
        c.extend(&body);
        c.extend(crc32(&body).to_be_bytes());
        c
    };
    let mut header = 60000u32.to_be_bytes().to_vec();
    header.extend(60000u32.to_be_bytes());
    header.extend([8, 6, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &header));
    // zlib's compression of 100 zero bytes: a first row's worth, far from 60000 of them.
    png.extend(chunk(
        b"IDAT",
        &[120, 156, 99, 96, 160, 61, 0, 0, 0, 100, 0, 1],
    ));
    png.extend(chunk(b"IEND", &[]));
    std::fs::write(dir.path("huge.png"), png).unwrap();
    let scene = SCENE.replace(
        r#""procedural": { "generator": "fbm", "params": { "octaves": 3, "seed": 2 } }"#,
        r#""image": { "path": "huge.png" }"#,
    );
    assert!(scene.contains("huge.png"));
    image::ImageBuffer::from_fn(9, 7, |x, y| image::Luma([(x * 5000 + y * 3000) as u16]))
        .save(dir.path("seed.png"))
        .unwrap();
    let scene_path = dir.path("huge_image.json");
    std::fs::write(&scene_path, scene).unwrap();
    let out = dir.path("bake");
    let err = lodplan(&[
        "bake",
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        err.contains("huge.png") && err.contains("Memory limit exceeded"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");

    let deep = SCENE.replace(
        r#""octaves": 3, "seed": 2"#,
        &format!(
            r#""octaves": 3, "deep": {}{}"#,
            "[".repeat(100_000),
            "]".repeat(100_000)
        ),
    );
    let deep_path = dir.path("deep.json");
    std::fs::write(&deep_path, deep).unwrap();
    let err = lodplan(&["plan", deep_path.to_str().unwrap()]);
    assert!(
        err.contains("deep.json") && err.contains("recursion limit exceeded"),
        "{err}"
    );
}

/// CRC-32 (IEEE), as PNG chunks carry it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A small scene with every kind of input: a terrain on a height map, a textured mesh, a
/// procedural texture, a camera.
const SCENE: &str = r#"{
  "render": { "width": 64, "height": 48 },
  "cameras": [{ "eye": [0, 3, 6], "target": [0, 0, 0], "fov_y_deg": 50, "near": 0.1, "far": 100 }],
  "textures": [{ "name": "paint", "usage": "diffuse",
                 "procedural": { "generator": "fbm", "params": { "octaves": 3, "seed": 2 } } }],
  "materials": [{ "name": "m", "textures": { "diffuse": "paint" }, "uv_transform": { "scale": [2, 2] } }],
  "objects": [
    { "name": "ground", "material": "m",
      "terrain": { "heightmap": "seed.png", "size": [8, 6], "height_scale": 1, "regions": [2, 2] } },
    { "name": "quad", "material": "m", "mesh": { "path": "quad.obj" },
      "transform": { "translate": [0, 1, 0], "scale": [2, 2, 2] } }
  ],
  "plan": { "subdivision": { "pixel_error": 2 } }
}"#;

#[test]
fn mutated_scenes_load_and_plan_without_nan_or_fail_naming_the_scene() {
    let dir = SceneDir::new();
    image::ImageBuffer::from_fn(9, 7, |x, y| image::Luma([(x * 5000 + y * 3000) as u16]))
        .save(dir.path("seed.png"))
        .unwrap();
    load_scene_str(SCENE, dir.dir.path()).expect("the seed scene loads");
    let planned = std::cell::Cell::new(0);
    let loaded = fuzz(
        &dir.path("mutant.json"),
        SCENE.as_bytes(),
        true,
        1500,
        lodplan::scene::load_scene,
        |scene| {
            // Planning is the slow part: every fourth scene that loads.
            planned.set(planned.get() + 1);
            if planned.get() % 4 != 1 {
                return Ok(());
            }
            let plan = plan_loaded(scene, &Backend::Cpu, &PlanRun::reproducible())
                .map_err(|e| format!("its plan failed: {e:#}"))?;
            let finite = |x: f64| x.is_finite();
            for t in &plan.textures {
                if !t.required.is_none_or(|r| r.into_iter().all(finite)) || t.width == 0 {
                    return Err(format!("texture {} planned {:?}", t.name, t));
                }
            }
            for o in &plan.objects {
                for r in &o.regions {
                    if !r.world_per_pixel.is_none_or(finite) {
                        return Err(format!("region {} of {}: {r:?}", r.index, o.name));
                    }
                }
            }
            Ok(())
        },
    );
    assert!(loaded > 10, "the mutations still load sometimes: {loaded}");
}
