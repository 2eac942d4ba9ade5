//! Every reader of outside files (scene, plan and manifest JSON, OBJ, PNG, JPEG, EXR, glTF and
//! .glb) against the fuzz corpus kept in `fuzz/corpus/`, every crash the fuzzer found
//! (`fuzz/regressions/`), and a few thousand mutations of each seed on every run, with the
//! fuzz target's own checks (`fuzz/readers.rs`): no panic, an error that names the file, and what
//! loads is usable (finite, in range; a scene's plan without NaN). Mutations come from a
//! fixed-seed generator, so a failure reproduces; the failing input is printed. Inputs that
//! claim more than they hold are refused before anything is allocated for them.

// The fuzz target uses what the suite does not (a reader by name); one copy serves both.
#[allow(dead_code)]
#[path = "../../fuzz/readers.rs"]
mod checks;

use crate::common::SceneDir;
use checks::{Outcome, Reader, Workspace, SCENE};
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

/// Mutations of each reader's seeds per run, beside its kept corpus and crashes.
const MUTATIONS: usize = 2000;

/// Runs `reader` on every file under `fuzz/<kind>/<reader>` and on [`MUTATIONS`] mutations of
/// its seeds; returns how many inputs loaded and how many were refused. Panics, naming the
/// input, when one breaks a rule or panics.
fn replay(workspace: &Workspace, reader: Reader) -> (usize, usize) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut kept: Vec<(String, Vec<u8>)> = Vec::new();
    for kind in ["corpus", "regressions"] {
        let Ok(entries) = std::fs::read_dir(root.join(kind).join(reader.name())) else {
            continue;
        };
        let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
        files.sort();
        kept.extend(
            files
                .into_iter()
                .map(|f| (f.display().to_string(), std::fs::read(&f).unwrap())),
        );
    }
    let seeds = workspace.seeds(reader);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mutants = (0..MUTATIONS).map(|case| {
        let seed = &seeds[case % seeds.len()];
        (
            format!("mutation {case}"),
            mutate(&mut rng, seed, reader.is_text()),
        )
    });
    let (mut loaded, mut refused) = (0, 0);
    for (label, input) in kept.into_iter().chain(mutants) {
        let shown = || String::from_utf8_lossy(&input[..input.len().min(600)]).into_owned();
        match catch_unwind(AssertUnwindSafe(|| workspace.check(reader, &input))) {
            Err(_) => panic!(
                "{}, {label}: the reader panicked on\n{}",
                reader.name(),
                shown()
            ),
            Ok(Err(why)) => panic!("{}, {label}: {why}:\n{}", reader.name(), shown()),
            Ok(Ok(Outcome::Loaded)) => loaded += 1,
            Ok(Ok(Outcome::Refused | Outcome::HeaderOnly)) => refused += 1,
        }
    }
    (loaded, refused)
}

#[test]
fn every_reader_survives_its_corpus_its_crashes_and_thousands_of_mutations() {
    let workspace = Workspace::new();
    for reader in Reader::ALL {
        for seed in workspace.seeds(reader) {
            let outcome = workspace.check(reader, &seed);
            assert_eq!(outcome, Ok(Outcome::Loaded), "{}'s seed", reader.name());
        }
    }
    let workspace = &workspace;
    let counts: Vec<(Reader, (usize, usize))> = std::thread::scope(|s| {
        let runs: Vec<_> = (Reader::ALL.iter())
            .map(|&r| (r, s.spawn(move || replay(workspace, r))))
            .collect();
        runs.into_iter()
            .map(|(r, h)| (r, h.join().unwrap()))
            .collect()
    });
    for (reader, (loaded, refused)) in counts {
        eprintln!("{}: {loaded} loaded, {refused} refused", reader.name());
        // Both outcomes must occur: inputs that all fail test only the error path (and a reader
        // that refused everything would pass), inputs that all load test nothing of it.
        assert!(
            loaded >= 5 && refused >= 5,
            "{}: {loaded} loaded, {refused} refused",
            reader.name()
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
    let bake_with = |image: &str, extra: &[&str]| {
        let scene = scene.replace("huge.png", image);
        let scene_path = dir.path("image_scene.json");
        std::fs::write(&scene_path, scene).unwrap();
        let out = dir.path("bake");
        let args = [
            &[
                "bake",
                scene_path.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            extra,
        ];
        let err = lodplan(&args.concat());
        assert!(!out.exists(), "nothing written");
        err
    };
    // Refused from its header, before the decoder allocates: --max-memory-gb covers textures.
    let err = bake_with("huge.png", &[]);
    assert!(
        err.contains("huge.png") && err.contains("60000x60000") && err.contains("--max-memory-gb"),
        "{err}"
    );
    // An ordinary image over a small limit is refused the same way, naming the limit.
    image::RgbImage::from_fn(256, 256, |x, y| image::Rgb([x as u8, y as u8, 7]))
        .save(dir.path("paint.png"))
        .unwrap();
    let err = bake_with("paint.png", &["--max-memory-gb", "0.0001"]);
    assert!(
        err.contains("paint.png") && err.contains("256x256") && err.contains("limit of 0.1 MB"),
        "{err}"
    );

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
