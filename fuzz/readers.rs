//! What every reader of files lodplan did not write must do with any bytes, checked one input
//! at a time: load something usable (finite, in range, and for a scene a plan without NaN or
//! Inf) or refuse with an error that names the file; never panic. One copy of these checks,
//! included by the coverage-guided fuzz target (`fuzz/fuzz_targets/read.rs`, run by
//! `scripts/fuzz`) and by the suite (`tests/suite/fuzz_cases.rs`, which replays the kept corpus,
//! the crashes found and a few thousand mutations per reader on every run).

use lodplan::bake::{bake, BakeSettings, Manifest};
use lodplan::eval::MipTexture;
use lodplan::lod::{BakeLayout, Plan, Planner, UniformReference};
use lodplan::mesh::TriMesh;
use lodplan::prepass::BackendChoice;
use lodplan::scene::{load_scene, load_scene_str, Geometry, Scene, TextureUsage};
use lodplan::terrain::HeightMap;
use lodplan::texture::ImageOrigin;
use std::path::{Path, PathBuf};

/// A reader of outside files, by what it reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reader {
    /// A scene file (JSON), with the height map and OBJ it names.
    Scene,
    /// A plan file (JSON) for a fixed scene, as `bake --plan` reads it.
    Plan,
    /// A bake's `manifest.json`, as `merge` and the Python package read it.
    Manifest,
    /// A Wavefront OBJ mesh.
    Obj,
    /// A PNG, as a height map and as a texture.
    Png,
    /// A JPEG, as a height map and as a texture.
    Jpeg,
    /// An OpenEXR image, as a height map and as a texture.
    Exr,
    /// A glTF 2.0 JSON file with an external buffer and external PNG images.
    Gltf,
    /// A binary glTF 2.0 (.glb) with its buffer and an image inside.
    Glb,
}

impl Reader {
    /// Every reader, in the order `scripts/fuzz` runs them.
    pub const ALL: [Reader; 9] = [
        Reader::Scene,
        Reader::Plan,
        Reader::Manifest,
        Reader::Obj,
        Reader::Png,
        Reader::Jpeg,
        Reader::Exr,
        Reader::Gltf,
        Reader::Glb,
    ];

    /// Its name: the corpus folder's and `LODPLAN_FUZZ_READER`'s.
    pub fn name(self) -> &'static str {
        match self {
            Reader::Scene => "scene",
            Reader::Plan => "plan",
            Reader::Manifest => "manifest",
            Reader::Obj => "obj",
            Reader::Png => "png",
            Reader::Jpeg => "jpeg",
            Reader::Exr => "exr",
            Reader::Gltf => "gltf",
            Reader::Glb => "glb",
        }
    }

    /// The reader called `name`.
    pub fn named(name: &str) -> Option<Reader> {
        Reader::ALL.into_iter().find(|r| r.name() == name)
    }

    /// The file an input is written to: errors must name it.
    fn file_name(self) -> &'static str {
        match self {
            Reader::Scene => "mutant.json",
            Reader::Plan => "mutant_plan.json",
            Reader::Manifest => "manifest.json",
            Reader::Obj => "mutant.obj",
            Reader::Png => "mutant.png",
            Reader::Jpeg => "mutant.jpg",
            Reader::Exr => "mutant.exr",
            Reader::Gltf => "mutant.gltf",
            Reader::Glb => "mutant.glb",
        }
    }

    /// Whether a mutation should write text (digits, JSON and OBJ punctuation) or any byte.
    pub fn is_text(self) -> bool {
        matches!(
            self,
            Reader::Scene | Reader::Plan | Reader::Manifest | Reader::Obj | Reader::Gltf
        )
    }
}

/// What a reader did with an input that broke no rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// It loaded, and what loaded is usable.
    Loaded,
    /// It was refused with an error naming the file.
    Refused,
    /// An image whose header claims more than [`MOST_TEXELS_DECODED`]: its header was read
    /// and checked, not its texels.
    HeaderOnly,
}

/// The most texels an image input is decoded at. A few hundred bytes of JPEG or PNG can claim
/// millions of texels, and decoding them takes time in proportion to the claim, not to the
/// input: real work, which `--max-memory-gb` bounds in a bake (it refuses from the header), not
/// a hang. Above this only the header is read, so the 1 s bound speaks about the readers.
pub const MOST_TEXELS_DECODED: u64 = 1 << 20;

/// A small scene with every kind of input: a terrain on a height map, a textured mesh, a
/// procedural texture, a camera.
pub const SCENE: &str = r#"{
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

/// The glTF fixture the glTF and .glb seeds are made of (Khronos' TextureTransformTest, CC0).
const GLTF_FIXTURE: &str = "terrain_fixtures/gltf/texture_transform";

/// A folder holding what the inputs refer to (the scene's height map and OBJ, the glTF's
/// buffer and images), the scene the plan inputs are checked against, and the seeds.
pub struct Workspace {
    dir: tempfile::TempDir,
    scene: Scene,
    plan_seed: String,
    manifest_seed: String,
}

/// The repository root, from this crate's or the fuzz crate's manifest folder.
fn repo_root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    match here.join("terrain_fixtures").is_dir() {
        true => here.to_path_buf(),
        false => here
            .parent()
            .expect("fuzz/ is inside the repository")
            .to_path_buf(),
    }
}

fn quiet<T>(what: &str, r: anyhow::Result<T>) -> T {
    r.unwrap_or_else(|e| panic!("the fuzz workspace: {what}: {e:#}"))
}

impl Workspace {
    /// Writes the side files into a new temporary folder and plans and bakes [`SCENE`] once,
    /// for the plan and manifest seeds.
    pub fn new() -> Self {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let root = repo_root();
        let copy = |from: &Path, name: &str| {
            std::fs::copy(from, dir.path().join(name)).expect("a fixture to copy");
        };
        copy(&root.join("terrain_fixtures/demo/quad.obj"), "quad.obj");
        for entry in std::fs::read_dir(root.join(GLTF_FIXTURE)).expect("the glTF fixture") {
            let path = entry.expect("a fixture file").path();
            copy(&path, path.file_name().unwrap().to_str().unwrap());
        }
        image::ImageBuffer::from_fn(9, 7, |x, y| image::Luma([(x * 5000 + y * 3000) as u16]))
            .save(dir.path().join("seed.png"))
            .expect("the seed height map");
        let scene = quiet("the seed scene", load_scene_str(SCENE, dir.path()));
        let plan = quiet(
            "its plan",
            Planner::open(BackendChoice::Cpu).and_then(|p| p.reproducible(true).plan(&scene)),
        );
        let settings = BakeSettings {
            layout: BakeLayout {
                tile_leaves: None,
                uniform: UniformReference::Skip,
            },
            max_memory_gb: 1.0,
            reproducible: true,
            texture_format: None,
        };
        let baked = dir.path().join("seed_bake");
        std::fs::create_dir(&baked).expect("the seed bake's folder");
        let manifest = quiet("its bake", bake(&scene, &plan, &baked, &settings, &|| {}));
        std::fs::create_dir(dir.path().join("manifest")).expect("the manifest folder");
        Self {
            plan_seed: serde_json::to_string_pretty(&plan).expect("the plan as JSON"),
            manifest_seed: serde_json::to_string_pretty(&manifest).expect("the manifest"),
            scene,
            dir,
        }
    }

    /// The inputs mutations start from: valid files of each kind.
    pub fn seeds(&self, reader: Reader) -> Vec<Vec<u8>> {
        let encode = |img: image::DynamicImage, format: image::ImageFormat| {
            let mut bytes = std::io::Cursor::new(Vec::new());
            img.write_to(&mut bytes, format).expect("a seed image");
            bytes.into_inner()
        };
        let gray16 = || {
            image::DynamicImage::ImageLuma16(image::ImageBuffer::from_fn(9, 7, |x, y| {
                image::Luma([(x * 7000 + y * 900) as u16])
            }))
        };
        let rgb8 = || {
            image::DynamicImage::ImageRgb8(image::ImageBuffer::from_fn(8, 6, |x, y| {
                image::Rgb([(x * 30) as u8, (y * 40) as u8, 128])
            }))
        };
        let gray8 = || {
            image::DynamicImage::ImageLuma8(image::ImageBuffer::from_fn(8, 8, |x, y| {
                image::Luma([(x * 20 + y * 9) as u8])
            }))
        };
        let float = |channels| {
            let img = image::Rgb32FImage::from_fn(8, 8, |x, y| {
                let h = x as f32 * 0.3 - y as f32 * y as f32 * 0.05;
                image::Rgb([h, h, h])
            });
            match channels {
                3 => image::DynamicImage::ImageRgb32F(img),
                _ => image::DynamicImage::ImageRgba32F(image::DynamicImage::from(img).to_rgba32f()),
            }
        };
        use image::ImageFormat::{Jpeg, OpenExr, Png};
        match reader {
            Reader::Scene => vec![SCENE.as_bytes().to_vec()],
            Reader::Plan => vec![self.plan_seed.as_bytes().to_vec()],
            Reader::Manifest => vec![self.manifest_seed.as_bytes().to_vec()],
            Reader::Obj => vec![std::fs::read(self.dir.path().join("quad.obj")).unwrap()],
            Reader::Png => vec![encode(gray16(), Png), encode(rgb8(), Png)],
            Reader::Jpeg => vec![encode(gray8(), Jpeg), encode(rgb8(), Jpeg)],
            Reader::Exr => vec![encode(float(3), OpenExr), encode(float(4), OpenExr)],
            Reader::Gltf => vec![self.gltf_json()],
            Reader::Glb => vec![self.glb()],
        }
    }

    /// The glTF fixture with a camera in front of its quads (a glTF given alone is planned
    /// from its own cameras).
    fn gltf_document(&self) -> serde_json::Value {
        let file = std::fs::read(self.dir.path().join("TextureTransformTest.gltf")).unwrap();
        let mut json: serde_json::Value = serde_json::from_slice(&file).unwrap();
        json["cameras"] = serde_json::json!([
            { "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1, "zfar": 100 } }
        ]);
        let nodes = json["nodes"].as_array_mut().unwrap();
        nodes.push(serde_json::json!({ "camera": 0, "translation": [0, 0, 3] }));
        let camera = nodes.len() - 1;
        let scene = json["scene"].as_u64().unwrap_or(0) as usize;
        json["scenes"][scene]["nodes"]
            .as_array_mut()
            .unwrap()
            .push(camera.into());
        json
    }

    fn gltf_json(&self) -> Vec<u8> {
        serde_json::to_vec_pretty(&self.gltf_document()).unwrap()
    }

    /// The glTF fixture as one .glb: its buffer, then one of its images, in the BIN chunk
    /// (every image the same embedded PNG, so the seed stays small).
    fn glb(&self) -> Vec<u8> {
        let mut json = self.gltf_document();
        let mut bin = std::fs::read(self.dir.path().join("TextureTransformTest.bin")).unwrap();
        let image = std::fs::read(self.dir.path().join("Arrow.png")).unwrap();
        let pad = |bytes: &mut Vec<u8>, with: u8| bytes.resize(bytes.len().div_ceil(4) * 4, with);
        pad(&mut bin, 0);
        let image_at = bin.len();
        bin.extend(&image);
        pad(&mut bin, 0);
        let views = json["bufferViews"].as_array_mut().unwrap();
        views.push(serde_json::json!({
            "buffer": 0, "byteOffset": image_at, "byteLength": image.len()
        }));
        let image_view = views.len() - 1;
        for img in json["images"].as_array_mut().unwrap() {
            *img = serde_json::json!({ "bufferView": image_view, "mimeType": "image/png" });
        }
        json["buffers"] = serde_json::json!([{ "byteLength": bin.len() }]);
        let mut text = serde_json::to_vec(&json).unwrap();
        pad(&mut text, b' ');
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend((12 + 8 + text.len() as u32 + 8 + bin.len() as u32).to_le_bytes());
        glb.extend((text.len() as u32).to_le_bytes());
        glb.extend(b"JSON");
        glb.extend(text);
        glb.extend((bin.len() as u32).to_le_bytes());
        glb.extend(b"BIN\0");
        glb.extend(bin);
        glb
    }

    /// Reads `input` as `reader` does and checks what happened: `Err` says which rule broke
    /// (a panic is left to the caller: libFuzzer records it, the suite catches it).
    pub fn check(&self, reader: Reader, input: &[u8]) -> Result<Outcome, String> {
        let name = reader.file_name();
        let path = match reader {
            Reader::Manifest => self.dir.path().join("manifest").join(name),
            _ => self.dir.path().join(name),
        };
        std::fs::write(&path, input).map_err(|e| format!("cannot write the input: {e}"))?;
        let loaded = match reader {
            Reader::Scene | Reader::Gltf | Reader::Glb => {
                load_scene(&path).map(|scene| check_scene(&scene, input))
            }
            Reader::Plan => Plan::load(&path, &self.scene).map(|plan| finite("the plan", &plan)),
            Reader::Manifest => Manifest::load(&self.dir.path().join("manifest"))
                .map(|manifest| finite("the manifest", &manifest)),
            Reader::Obj => TriMesh::load_obj(&path).map(|mesh| check_mesh("the mesh", &mesh)),
            Reader::Png | Reader::Jpeg | Reader::Exr => return check_image(&path, name),
        };
        judge(loaded, name)
    }
}

impl Default for Workspace {
    fn default() -> Self {
        Self::new()
    }
}

/// `Ok(Loaded)` for a usable result, `Ok(Refused)` for an error naming `name`, else why not.
fn judge(loaded: anyhow::Result<Result<(), String>>, name: &str) -> Result<Outcome, String> {
    match loaded {
        Ok(Ok(())) => Ok(Outcome::Loaded),
        Ok(Err(why)) => Err(format!("it loaded, but {why}")),
        Err(e) => {
            let message = format!("{e:#}");
            match message.contains(name) {
                true => Ok(Outcome::Refused),
                false => Err(format!("the error does not name {name}: {message}")),
            }
        }
    }
}

/// A loaded image, as a height map and as a texture: each usable or refused naming the file,
/// and the header's size the decoded image's.
fn check_image(path: &Path, name: &str) -> Result<Outcome, String> {
    let origin = ImageOrigin::File(path.to_path_buf());
    match origin.header() {
        Err(e) => return judge(Err(e), name),
        Ok((w, h, _)) if u64::from(w) * u64::from(h) > MOST_TEXELS_DECODED => {
            return Ok(Outcome::HeaderOnly)
        }
        Ok(_) => {}
    }
    let height_map = HeightMap::load(path).map(|map| {
        let n = map.width as usize * map.height as usize;
        match (
            map.values.len() == n,
            map.values.iter().all(|v| v.is_finite()),
        ) {
            (false, _) => Err(format!("{} values for {n} samples", map.values.len())),
            (true, false) => Err("a height sample is not finite".to_string()),
            (true, true) => Ok(()),
        }
    });
    let as_height_map = judge(height_map, name)?;
    let texture = MipTexture::load(path, TextureUsage::Diffuse).map(|t| {
        // The coarsest level averages every texel: finite only if all are.
        match t.sample(glam::Vec2::splat(0.5), 64.0).is_finite() {
            true => Ok(()),
            false => Err(format!(
                "a {}x{} texture has a texel that is not finite",
                t.width(),
                t.height()
            )),
        }
    });
    let as_texture = judge(texture, name)?;
    if let (Ok(header), Ok(decoded)) = (origin.dimensions(), origin.decode()) {
        if header != (decoded.width(), decoded.height()) {
            return Err(format!(
                "its header says {header:?}, its data {:?}",
                (decoded.width(), decoded.height())
            ));
        }
    }
    Ok(match (as_height_map, as_texture) {
        (Outcome::Refused, Outcome::Refused) => Outcome::Refused,
        _ => Outcome::Loaded,
    })
}

/// Every mesh's triangles index its vertices, and nothing in the scene is NaN or Inf; one in
/// eight scenes (chosen by the input's hash, so a run is reproducible) is planned, and the plan
/// must be finite too. Planning is the slow part.
fn check_scene(scene: &Scene, input: &[u8]) -> Result<(), String> {
    for object in &scene.objects {
        if let Geometry::Mesh(mesh) = &object.geometry {
            check_mesh(&format!("object {}", object.name), mesh)?;
        }
    }
    finite("the scene", scene)?;
    use std::hash::{Hash, Hasher};
    let mut hasher = std::hash::DefaultHasher::new();
    input.hash(&mut hasher);
    if !hasher.finish().is_multiple_of(8) {
        return Ok(());
    }
    let plan = Planner::open(BackendChoice::Cpu)
        .and_then(|p| p.reproducible(true).plan(scene))
        .map_err(|e| format!("its plan failed: {e:#}"))?;
    finite("its plan", &plan)
}

fn check_mesh(what: &str, mesh: &TriMesh) -> Result<(), String> {
    let n = mesh.positions.len() as u32;
    if mesh.triangles.iter().flatten().any(|&i| i >= n) {
        return Err(format!(
            "{what} has a triangle indexing past its {n} vertices"
        ));
    }
    finite(what, mesh)
}

/// Whether `value`'s Debug text holds a NaN or an infinity outside its strings: every float a
/// scene, plan, mesh or manifest holds, without a visitor per type.
fn finite(what: &str, value: &impl std::fmt::Debug) -> Result<(), String> {
    let text = format!("{value:?}");
    let mut words = String::with_capacity(text.len());
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                // Skip a string literal, escapes included.
                while let Some(s) = chars.next() {
                    match s {
                        '\\' => drop(chars.next()),
                        '"' => break,
                        _ => {}
                    }
                }
                words.push(' ');
            }
            _ => words.push(c),
        }
    }
    let bad = words
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .find(|w| *w == "NaN" || *w == "inf");
    match bad {
        Some(word) => Err(format!("{what} holds {word}")),
        None => Ok(()),
    }
}
