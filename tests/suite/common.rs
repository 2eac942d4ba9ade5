//! Helpers shared by the integration tests: scenes written to a temporary folder, and the GPU
//! backend when this machine has one.

use lodplan::prepass::{Backend, BackendChoice};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

pub const QUAD_OBJ: &str = "\
v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";

/// Writes a `n x n` float EXR height map of `f(u, v)`.
pub fn write_exr(path: &Path, n: u32, f: impl Fn(f32, f32) -> f32) {
    let mut img = image::Rgb32FImage::new(n, n);
    for y in 0..n {
        for x in 0..n {
            let h = f(x as f32 / (n - 1) as f32, y as f32 / (n - 1) as f32);
            img.put_pixel(x, y, image::Rgb([h; 3]));
        }
    }
    img.save(path).unwrap();
}

/// A scene folder with `quad.obj` in it.
pub struct SceneDir {
    pub dir: tempfile::TempDir,
}

impl SceneDir {
    pub fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("quad.obj"), QUAD_OBJ).unwrap();
        Self { dir }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    pub fn write(&self, name: &str, contents: &str) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, contents).unwrap();
        path
    }

    pub fn write_scene(&self, scene: &Value) -> PathBuf {
        self.write("scene.json", &serde_json::to_string_pretty(scene).unwrap())
    }
}

/// One procedural diffuse texture on a unit quad facing the camera at `distance`, scaled by
/// `size`, with the given UV transform and object rotation.
pub fn quad_scene(
    distance: f32,
    size: f32,
    fov_y_deg: f32,
    uv_transform: Value,
    rotate_deg: [f32; 3],
) -> Value {
    json!({
        "render": { "width": 1024, "height": 768 },
        "raster": { "width": 512, "height": 384 },
        "cameras": [{ "eye": [0, 0, distance], "target": [0, 0, 0], "fov_y_deg": fov_y_deg }],
        "textures": [{ "name": "t", "usage": "diffuse", "procedural": { "generator": "checker" } }],
        "materials": [{ "name": "m", "textures": { "diffuse": "t" }, "uv_transform": uv_transform }],
        "objects": [{ "name": "quad", "material": "m", "mesh": { "path": "quad.obj" },
                      "transform": { "rotate_deg": rotate_deg, "scale": [size, size, 1] } }]
    })
}

/// The rendered pixels a world length at `distance` covers, vertically.
pub fn pixels_per_unit(render_height: f32, distance: f32, fov_y_deg: f32) -> f32 {
    render_height / (2.0 * distance * (fov_y_deg.to_radians() * 0.5).tan())
}

/// The GPU backend, or `None` (with a note) when no adapter opens. With
/// `LODPLAN_REQUIRE_GPU=1` (set by `./scripts/test`, which installs lavapipe) a missing adapter
/// fails the test instead.
pub fn gpu_backend() -> Option<Backend> {
    match Backend::open(BackendChoice::Gpu) {
        Ok(opened) => Some(opened.backend),
        Err(e) if std::env::var("LODPLAN_REQUIRE_GPU").as_deref() != Ok("1") => {
            eprintln!("GPU part skipped: {e:#}");
            None
        }
        Err(e) => panic!("LODPLAN_REQUIRE_GPU=1 but no GPU adapter: {e:#}"),
    }
}

/// Both backends that this machine has: the CPU always, the GPU when it opens.
pub fn backends() -> Vec<Backend> {
    let mut all = vec![Backend::Cpu];
    all.extend(gpu_backend());
    all
}

/// Fails with the command's stderr unless it succeeded.
pub fn assert_success(output: &std::process::Output) {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Adds a second object to `scene`: a unit quad named `name` at `transform`, with its own
/// checker texture ("t2") and material ("m2").
pub fn add_second_quad(scene: &mut Value, name: &str, transform: Value) {
    scene["objects"].as_array_mut().unwrap().push(json!({
        "name": name, "material": "m2", "mesh": { "path": "quad.obj" }, "transform": transform
    }));
    scene["textures"].as_array_mut().unwrap().push(
        json!({ "name": "t2", "usage": "diffuse", "procedural": { "generator": "checker" } }),
    );
    scene["materials"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "name": "m2", "textures": { "diffuse": "t2" } }));
}

pub fn relative_error(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

pub fn assert_close(got: f64, want: f64, tolerance: f64, what: &str) {
    assert!(
        relative_error(got, want) <= tolerance,
        "{what}: got {got}, want {want} (tolerance {tolerance})"
    );
}

/// The demo scene at a small render size (480 x 270: quick texture bakes) and a 4 px terrain
/// target (its finest regions at level 8, 630k triangles uniform, instead of 1.9 M at 1 px: the
/// tests that use it are about contracts, not the metric), with absolute paths so that it can
/// live in `dir`, edited by `edit`.
pub fn demo_with(dir: &Path, edit: impl Fn(&mut Value)) -> PathBuf {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/demo");
    let mut scene: Value =
        serde_json::from_str(&std::fs::read_to_string(demo.join("scene.json")).unwrap()).unwrap();
    scene["render"] = serde_json::json!({ "width": 480, "height": 270 });
    scene["plan"] = serde_json::json!({ "subdivision": { "pixel_error": 4.0 } });
    scene["textures"][0]["image"]["path"] = demo
        .join("../bunny/TextureDouble_A.png")
        .to_str()
        .unwrap()
        .into();
    scene["objects"][0]["terrain"]["heightmap"] =
        demo.join("../topobathy.png").to_str().unwrap().into();
    scene["objects"][1]["mesh"]["path"] = demo
        .join("../bunny/bunny10k_textured.obj")
        .to_str()
        .unwrap()
        .into();
    for o in [2, 3] {
        scene["objects"][o]["mesh"]["path"] = demo.join("quad.obj").to_str().unwrap().into();
    }
    edit(&mut scene);
    let path = dir.join("scene.json");
    std::fs::write(&path, serde_json::to_string(&scene).unwrap()).unwrap();
    path
}

/// [`demo_with`] in `dir/flat-frame`, its terrain's glTF normal map in the flat frame
/// (`"normal_frame": "flat"`; the default is the mesh's).
pub fn flat_frame_demo(dir: &Path) -> PathBuf {
    let flat = dir.join("flat-frame");
    std::fs::create_dir_all(&flat).unwrap();
    demo_with(&flat, |s| {
        s["objects"][0]["terrain"]["normal_frame"] = serde_json::json!("flat");
    })
}

/// Runs `lodplan bake SCENE --out OUT --backend cpu EXTRA...`.
pub fn bake_cpu(scene: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "bake",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ];
    args.extend_from_slice(extra);
    std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(&args)
        .output()
        .unwrap()
}

/// Blender on `PATH`, or `None` (with a note); with `LODPLAN_REQUIRE_CYCLES` set (by
/// `./scripts/test`, which installs Blender as root) a missing Blender fails instead.
pub fn blender() -> Option<PathBuf> {
    tool_on_path(
        "blender",
        "LODPLAN_REQUIRE_CYCLES",
        "Debian package `blender`",
    )
}

/// Chromium on `PATH` (the headless browser that opens `report.html`), or `None` (with a note);
/// with `LODPLAN_REQUIRE_BROWSER` set (by `./scripts/test`, which installs it as root) a missing
/// one fails instead.
pub fn chromium() -> Option<PathBuf> {
    tool_on_path(
        "chromium",
        "LODPLAN_REQUIRE_BROWSER",
        "Debian package `chromium`",
    )
}

/// `name` on `PATH`, or `None` with a note; a failure instead while `require` is set.
fn tool_on_path(name: &str, require: &str, package: &str) -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|p| p.join(name))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        assert!(
            std::env::var_os(require).is_none(),
            "{require} is set but no `{name}` is on PATH"
        );
        eprintln!("skipped: no {name} on PATH ({package})");
    }
    found
}

/// Runs `lodplan compare SCENE --out OUT --backend cpu EXTRA...`.
pub fn compare_cpu(scene: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "compare",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(&["--backend", "cpu"]);
    args.extend_from_slice(extra);
    std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(&args)
        .output()
        .unwrap()
}

/// `fractions` of `need_mb` as `--budgets` takes them, rounded up so that the whole need fits.
pub fn budgets_of(need_mb: f64, fractions: &[f64]) -> Vec<String> {
    (fractions.iter())
        .map(|f| format!("{:.4}", (need_mb * f * 1e4).ceil() / 1e4))
        .collect()
}

/// Runs `compare` with `--budgets` into `out` and checks its budget series: at every budget the
/// budget plan's MSE is no higher than either baseline's (both must fit: a missing baseline is a
/// failure, not a pass), and Spearman's rho of predicted against measured error is at least `min_rho`.
pub fn assert_budget_beats_baselines(
    scene: &Path,
    out: &Path,
    budgets: &[String],
    extra: &[&str],
    min_rho: f64,
) -> lodplan::eval::compare::Comparison {
    use lodplan::eval::compare::SeriesKind;
    let list = budgets.join(",");
    assert_success(&compare_cpu(
        scene,
        out,
        &[extra, &["--budgets", &list]].concat(),
    ));
    let text = std::fs::read_to_string(out.join("compare.json")).unwrap();
    let c: lodplan::eval::compare::Comparison = serde_json::from_str(&text).unwrap();
    let at = |kind: SeriesKind, b: f64| {
        (c.points.iter()).find(|p| p.series == kind && p.budget_mb == Some(b))
    };
    for b in budgets {
        let b: f64 = b.parse().unwrap();
        let planned = at(SeriesKind::Budget, b).expect("a budget point per budget");
        assert!(planned.predicted_error.is_some());
        for baseline in [SeriesKind::BudgetMipBias, SeriesKind::BudgetUniform] {
            let other =
                (at(baseline, b)).unwrap_or_else(|| panic!("{b} MB: no {} point", baseline.name()));
            assert!(
                planned.mse <= other.mse,
                "{b} MB: budget MSE {} against {} {}",
                planned.mse,
                baseline.name(),
                other.mse
            );
        }
    }
    let rho = c.budget_rank_correlation.expect("budget plans to rank");
    assert!(rho >= min_rho, "Spearman's rho {rho}");
    c
}

/// Starts `command()` at `points` kill points spread over `whole` (what one uninterrupted run
/// takes), killing each run there with SIGKILL (no destructor, no clean-up) and calling `after`
/// with the point; returns how many runs had finished before their kill.
pub fn kill_at_points(
    command: impl Fn() -> std::process::Command,
    whole: std::time::Duration,
    points: u32,
    mut after: impl FnMut(u32),
) -> u32 {
    let mut finished = 0;
    for point in 0..points {
        let mut child = (command().stdout(std::process::Stdio::null()))
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(whole * point / points);
        // A run that finished first is reaped by `wait` and counted.
        let _ = child.kill();
        if child.wait().unwrap().success() {
            finished += 1;
        }
        after(point);
    }
    finished
}

/// Every file under `dir`, relative, with its bytes.
pub fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.push((path.strip_prefix(dir).unwrap().to_path_buf(), bytes));
            }
        }
    }
    out.sort();
    out
}

/// The project's `.venv` Python (made by `./scripts/test`) when it can import `module` (an
/// outside referee: pymeshlab, Pixar's USD); `None` and a line saying so when it cannot, or a
/// panic under `LODPLAN_REQUIRE_REFEREE=1`, which `./scripts/test` sets.
pub fn venv_python(module: &str) -> Option<PathBuf> {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    let imports = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if imports {
        return Some(python);
    }
    if std::env::var("LODPLAN_REQUIRE_REFEREE").as_deref() == Ok("1") {
        panic!(
            "LODPLAN_REQUIRE_REFEREE=1 but {} cannot import {module}",
            python.display()
        );
    }
    eprintln!(
        "skipped: {} cannot import {module} (./scripts/test installs it)",
        python.display()
    );
    None
}
