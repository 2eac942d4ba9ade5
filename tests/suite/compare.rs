//! `lodplan compare` on the demo scene (real DEM, bunny, mirror) at a small size: the plan must
//! beat uniform subdivision on memory at equal image error, and the report must be complete.

use crate::common;

use lodplan::eval::compare::{Comparison, Point, SeriesKind};
use std::path::Path;

/// `lodplan compare SCENE --out OUT --backend cpu EXTRA...`.
fn compare(scene: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "compare",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--backend", "cpu"])
        .args(extra)
        .output()
        .unwrap()
}

/// `report.html` holds the reference, the plan and uniform with their error maps, and the
/// charts, each a decodable data URI; opened in headless Chromium, every one of them loads.
fn report_page_shows_every_image(page: &Path) {
    use base64::Engine;
    let html = std::fs::read_to_string(page).unwrap();
    let images: Vec<&str> = html.split("src=\"data:").skip(1).collect();
    // Reference, plan and uniform with their two error maps; three charts.
    assert_eq!(images.len(), 8, "images and charts in the page");
    for image in &images {
        let (mime, rest) = image.split_once(";base64,").unwrap();
        let encoded = rest.split('"').next().unwrap();
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(encoded)
            .unwrap();
        match mime {
            "image/png" => assert!(bytes.starts_with(b"\x89PNG"), "a PNG"),
            "image/svg+xml" => assert!(String::from_utf8_lossy(&bytes).contains("<svg")),
            other => panic!("unexpected {other}"),
        }
    }
    let Some(chromium) = common::chromium() else {
        return;
    };
    let profile = tempfile::tempdir().unwrap();
    let output = std::process::Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
        ])
        .args([
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(["--virtual-time-budget=10000", "--dump-dom"])
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&output.stdout);
    // The page's script counts its images and the decoded ones once it has loaded.
    assert!(
        dom.contains("data-images=\"8\" data-loaded=\"8\""),
        "Chromium: {}",
        dom.lines()
            .find(|l| l.contains("<body"))
            .unwrap_or("no body")
    );
}

fn read_comparison(out: &Path) -> Comparison {
    serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap()
}

fn run_compare(out: &Path) -> Comparison {
    let scene = common::demo_with(out.parent().unwrap(), |_| {});
    let output = compare(
        &scene,
        out,
        &[
            "--render",
            "320x180",
            "--reference-size",
            "256",
            "--pixel-errors",
            "16,4",
            "--hausdorff-samples",
            "50000",
        ],
    );
    common::assert_success(&output);
    read_comparison(out)
}

#[test]
fn the_plan_beats_uniform_subdivision_and_the_report_is_complete() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let c = run_compare(&out);
    let top = c.reference.level;
    let (uniform, planned): (Vec<&Point>, Vec<&Point>) = c
        .points
        .iter()
        .partition(|p| p.series == SeriesKind::Uniform);
    for series in [SeriesKind::PlannedEdge, SeriesKind::PlannedError] {
        let pes: Vec<f32> = (planned.iter().filter(|p| p.series == series))
            .map(|p| p.pixel_error.unwrap())
            .collect();
        assert_eq!(pes, [16.0, 4.0], "{series:?}");
    }
    // Uniform levels from 0 up, stopping at the first finer than every plan (or at the top).
    let finest = (planned.iter())
        .map(|p| p.mse.min(p.geometry_mse))
        .fold(f64::INFINITY, f64::min);
    let levels: Vec<u32> = uniform.iter().map(|u| u.level.unwrap()).collect();
    assert_eq!(levels, (0..uniform.len() as u32).collect::<Vec<_>>());
    assert!(levels.len() as u32 <= top + 1, "{levels:?} past {top}");
    let (last, below) = uniform.split_last().unwrap();
    assert!(
        below.iter().all(|u| u.mse > finest),
        "{levels:?}: stopped late"
    );
    assert!(
        last.mse <= finest || last.level == Some(top),
        "stopped early at {}",
        last.label
    );
    // The reference is the terrain's converged texel grid, and it measures how converged it
    // is: its own error (about a third of the MSE to the grid at half its cells) is a small
    // part of the finest plan's.
    let r = &c.reference;
    let k = r.cells_per_texel.expect("a texel-grid reference");
    assert!(k >= 2, "{r:?}");
    let half = r.half_grid_mse.unwrap();
    assert!(
        half > 0.0 && half / 3.0 < finest / 4.0,
        "{half} against {finest}"
    );
    report_page_shows_every_image(&out.join("report.html"));
    // The sweep's peak follows its largest terrain (the reference's, or the finest uniform
    // level's): its mesh, tracer and closest-point search, beside the scene and textures.
    // Measured 110-132 MB here (the reference 192,780 triangles); with uniform level 7 as the
    // reference (4.5 M triangles) it was 642 MB.
    let largest = (c.points.iter().map(|p| p.triangles)).fold(r.triangles, usize::max);
    if c.peak_rss_bytes > 0 {
        let bound = 128_000_000 + 180 * largest as u64;
        assert!(
            c.peak_rss_bytes < bound,
            "peak {} MB for a largest terrain of {largest} triangles (bound {} MB)",
            c.peak_rss_bytes / 1_000_000,
            bound / 1_000_000
        );
    }
    let reference = *last;

    for p in &planned {
        let label = &p.label;
        // Less geometry and texture memory than the finest uniform level...
        assert!(p.geometry_bytes < reference.geometry_bytes, "{label}");
        assert!(p.texture_bytes < reference.texture_bytes, "{label}");
        // ...and on or below the uniform series: no uniform point is both cheaper and better.
        for u in &uniform {
            let dominates = u.memory_bytes() <= p.memory_bytes() && u.mse <= p.mse;
            assert!(!dominates, "{} dominates {label}", u.label);
        }
        // Every metric is finite (PSNR is null only for the reference itself).
        let psnr = p.psnr.unwrap_or(f64::NAN);
        for (key, value) in [
            ("mse", p.mse),
            ("psnr", psnr),
            ("flip", p.flip),
            ("hausdorff", p.hausdorff),
            ("render_ms", p.render_ms),
            ("bake_ms", p.bake_ms),
            ("prepass_ms", p.prepass_ms),
        ] {
            assert!(value.is_finite(), "{label}: {key} = {value}");
        }
    }
    // At equal or lower error, uniform needs more memory than every plan; with textures held
    // equal, the default (error) metric at 4 px needs less geometry than uniform, read both ways.
    // Held to margins under what this configuration measures (memory 2.2x to 2.9x; geometry at
    // 4 px 4.07x interpolated, 4.88x at the next level), so that a regression of the guide's
    // headline ratios fails here, not only a loss to uniform.
    assert_eq!(c.equal_error.len(), planned.len());
    for e in &c.equal_error {
        assert!(e.memory_ratio.is_some_and(|r| r >= 1.8), "{e:?}");
        let matched =
            (e.uniform.as_ref()).map(|u| c.points.iter().find(|p| &p.label == u).unwrap());
        assert!(
            matched.is_none_or(|u| u.mse > 0.0),
            "a point, not the reference: {e:?}"
        );
        if e.planned == "planned-error-4" {
            for ratio in [e.interpolated_geometry_ratio, e.next_level_geometry_ratio] {
                assert!(ratio.is_some_and(|r| r >= 3.0), "{e:?}");
            }
        }
    }
    // A coarser target never costs more geometry.
    for series in [SeriesKind::PlannedEdge, SeriesKind::PlannedError] {
        let bytes: Vec<u64> = (planned.iter().filter(|p| p.series == series))
            .map(|p| p.geometry_bytes)
            .collect();
        assert!(
            bytes.windows(2).all(|w| w[0] <= w[1]),
            "{series:?}: {bytes:?}"
        );
    }

    for stem in ["memory_vs_error", "time_vs_error", "geometry_vs_error"] {
        let png = image::open(out.join(format!("{stem}.png"))).unwrap();
        assert_eq!((png.width(), png.height()), (900, 600));
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{stem}.svg");
        let (x_label, y_label) = match stem {
            "time_vs_error" => ("image error (MSE", "time (ms"),
            "memory_vs_error" => ("image error (MSE", "memory (MB"),
            _ => ("geometry MSE", "terrain geometry (MB"),
        };
        for label in [
            x_label,
            y_label,
            "uniform",
            "planned-edge",
            "planned-error",
            "Pareto front",
        ] {
            assert!(svg.contains(label), "{stem}.svg lacks {label:?}");
        }
    }
    for image in [
        "reference",
        "planned-edge-4",
        "planned-edge-4.diff",
        "uniform-0",
    ] {
        let img = image::open(out.join("images").join(format!("{image}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (320, 180), "{image}");
    }
    let report = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        report.contains(&format!(
            "Reference: the terrain's texel grid at {k} x {k} cells per texel"
        )),
        "{report}"
    );
    assert!(
        !out.join("work").exists(),
        "intermediate textures are removed"
    );
}

/// Where even one cell per texel would pass `--max-reference-triangles`, the reference is the
/// top uniform level that fits, scored as a point of its own (MSE 0) that no plan matches.
#[test]
fn a_grid_too_large_for_the_limit_falls_back_to_the_top_uniform_level() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let scene = common::demo_with(dir.path(), |_| {});
    // The demo's grid at one cell per texel has 21,420 triangles, uniform level 2 18,432.
    let args = [
        "--render",
        "160x90",
        "--reference-size",
        "32",
        "--pixel-errors",
        "16",
        "--hausdorff-samples",
        "2000",
        "--max-reference-triangles",
        "20000",
    ];
    common::assert_success(&compare(&scene, &out, &args));
    let c = read_comparison(&out);
    let r = &c.reference;
    assert_eq!(
        (r.cells_per_texel, r.level, r.triangles),
        (None, 2, 18_432),
        "{r:?}"
    );
    let report = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        report.contains("Reference: uniform level 2 (18432 triangles)"),
        "{report}"
    );
    for p in c.points.iter().filter(|p| p.series == SeriesKind::Uniform) {
        assert_eq!(p.mse == 0.0, p.level == Some(2), "{}: {}", p.label, p.mse);
        assert!(
            out.join(format!("images/{}.png", p.label)).exists(),
            "{}",
            p.label
        );
    }
    for e in &c.equal_error {
        assert_ne!(e.uniform.as_deref(), Some("uniform-2"), "{e:?}");
    }
}

#[test]
fn bad_compare_arguments_fail_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let out = dir.path().join("cmp");
    for args in [
        &["--render", "640by360"][..],
        &["--pixel-errors", "1,-2"],
        &["--reference-size", "0"],
    ] {
        let output = compare(&scene, &out, args);
        assert!(!output.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!stderr.is_empty(), "{args:?}");
        assert!(!out.exists(), "{args:?} left {}", out.display());
    }
}

#[test]
fn render_draws_a_bake_and_names_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let scene = common::demo_with(dir.path(), |_| {});
    let bake = dir.path().join("bake");
    let output = common::bake_cpu(&scene, &bake, &[]);
    common::assert_success(&output);
    let render_with = |bake: &Path, png: &Path, extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
            .args([
                "render",
                scene.to_str().unwrap(),
                "--bake",
                bake.to_str().unwrap(),
            ])
            .args(["--render", "160x90", "-o", png.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    let render = |bake: &Path, png: &Path| render_with(bake, png, &[]);
    let png = dir.path().join("render.png");
    let output = render(&bake, &png);
    common::assert_success(&output);
    let image = image::open(&png).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (160, 90));
    let colours: std::collections::BTreeSet<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 100, "a real picture, not a flat fill");
    // 3 x 3 rays per pixel: the same picture, its edges and texture detail averaged.
    let supersampled = dir.path().join("supersampled.png");
    common::assert_success(&render_with(&bake, &supersampled, &["--supersample", "3"]));
    let smooth = image::open(&supersampled).unwrap().to_rgb8();
    let mse = lodplan::eval::mse(&image, &smooth);
    assert!(
        mse > 0.0 && mse < 200.0,
        "MSE {mse} between 1 and 9 rays per pixel"
    );
    let refused = dir.path().join("refused.png");
    let output = render_with(&bake, &refused, &["--supersample", "0"]);
    assert!(!output.status.success() && !refused.exists());

    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let missing = dir.path().join("missing.png");
    let output = render(&empty, &missing);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("manifest.json"));
    assert!(!missing.exists());
}

#[test]
fn traced_reflections_beat_the_screen_cap_at_less_memory() {
    // A mirror in front of the camera shows a papered wall and the bunny behind it: the wall is
    // magnified past "filling the screen" (screen-cap blurs it) while the bunny is small in the
    // mirror (screen-cap gives it its whole image).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let scene =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/mirror_room/scene.json");
    let output = compare(
        &scene,
        &out,
        &[
            "--render",
            "320x180",
            "--reference-size",
            "512",
            "--pixel-errors",
            "1",
        ],
    );
    common::assert_success(&output);
    let c = read_comparison(&out);
    let point = |series: SeriesKind| {
        (c.points.iter().find(|p| p.series == series))
            .unwrap_or_else(|| panic!("no {series:?} point"))
    };
    let traced = point(SeriesKind::ReflectionsTraced);
    for heuristic in [
        SeriesKind::ReflectionsScreenCap,
        SeriesKind::ReflectionsLargestMirror,
    ] {
        let h = point(heuristic);
        assert!(
            traced.memory_bytes() <= h.memory_bytes(),
            "{heuristic:?}: {h:?} vs traced {traced:?}"
        );
    }
    let cap = point(SeriesKind::ReflectionsScreenCap);
    assert!(
        traced.mse < cap.mse,
        "screen-cap {cap:?} vs traced {traced:?}"
    );
    // The scene's own plan is the traced one.
    assert_eq!(
        point(SeriesKind::PlannedEdge).memory_bytes(),
        traced.memory_bytes()
    );
    // Nothing to subdivide: the uniform series is the reference alone.
    let uniform: Vec<&Point> = (c.points.iter())
        .filter(|p| p.series == SeriesKind::Uniform)
        .collect();
    assert_eq!(uniform.len(), 1, "one uniform point without a terrain");
    assert_eq!(uniform[0].mse, 0.0, "and it is the reference");
    for e in &c.equal_error {
        assert!(
            e.interpolated_geometry_ratio.is_none() && e.next_level_geometry_ratio.is_none(),
            "no geometry to compare: {e:?}"
        );
    }
}

/// `--peers tin` on the ground fixture (a real DEM seen from the plain): the greedy TIN is a
/// series of its own (tolerances coarse to fine, more triangles as they tighten, every texture at
/// its reference size, spanning the plans' errors), and at equal error the plan needs a fraction
/// of its geometry. Held under what this configuration measures (4.59x at 2 px, 5.24x at
/// 0.5 px) so a regression of the guide's ratio against the TIN fails here. Cycles' adaptive
/// subdivision is Cycles' alone: asked of lodplan's renderer, it is refused before planning.
#[test]
fn the_plan_needs_a_fraction_of_the_view_independent_tins_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/ground/scene.json");
    let out = dir.path().join("cmp");
    let args = [
        "--render",
        "240x135",
        "--pixel-errors",
        "2,0.5",
        "--peers",
        "tin",
        "--hausdorff-samples",
        "50000",
    ];
    common::assert_success(&compare(&scene, &out, &args));
    let c = read_comparison(&out);
    let tin: Vec<&Point> = c
        .points
        .iter()
        .filter(|p| p.series == SeriesKind::Tin)
        .collect();
    // From the coarsest tolerance to the first finer than every plan.
    let finest = (c.points.iter())
        .filter(|p| !matches!(p.series, SeriesKind::Uniform | SeriesKind::Tin))
        .map(|p| p.mse.min(p.geometry_mse))
        .fold(f64::INFINITY, f64::min);
    let (last, before) = tin.split_last().unwrap();
    assert!(tin.len() >= 4, "{} TIN points", tin.len());
    assert!(last.mse <= finest && before.iter().all(|p| p.mse > finest));
    // Uniform points hold every texture at its reference size.
    let reference = (c.points.iter())
        .find(|p| p.series == SeriesKind::Uniform)
        .unwrap();
    for pair in tin.windows(2) {
        assert!(pair[0].tolerance > pair[1].tolerance, "coarse to fine");
        assert!(
            pair[0].triangles < pair[1].triangles,
            "{} {}",
            pair[0].label,
            pair[1].label
        );
    }
    for p in &tin {
        assert_eq!(p.texture_bytes, reference.texture_bytes, "{}", p.label);
        assert_eq!(p.mse, p.geometry_mse, "{}", p.label);
    }
    let planned_error =
        |e: &&lodplan::eval::compare::EqualError| e.planned.starts_with("planned-error");
    let ratios: Vec<f64> = (c.equal_error.iter().filter(planned_error))
        .map(|e| e.tin_geometry_ratio.expect("the TIN brackets every plan"))
        .collect();
    assert_eq!(ratios.len(), 2);
    assert!(ratios.iter().all(|&r| r >= 3.5), "{ratios:?}");
    assert!(c.equal_error.iter().all(|e| !e.planned.starts_with("tin")));
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        md.contains("| TIN geometry ratio |") && md.contains("| tin | "),
        "{md}"
    );

    // What only Cycles can do is refused for lodplan's referee, before any planning, naming
    // the option and the referee it needs: Cycles' own subdivision, true-normal shading, and
    // several seeds (lodplan's referees are deterministic: no noise to cancel).
    let refused_without_cycles = |name: &str, args: &[&str], option: &str| {
        let out = dir.path().join(name);
        let refused = compare(&scene, &out, args);
        assert!(!refused.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(
            stderr.contains(option) && stderr.contains("--referee cycles"),
            "{args:?}: {stderr}"
        );
        assert!(!out.exists(), "{args:?}: nothing written");
    };
    refused_without_cycles(
        "adaptive",
        &["--peers", "cycles-adaptive"],
        "cycles-adaptive",
    );
    refused_without_cycles("normals", &["--true-normals"], "--true-normals");
    refused_without_cycles("seeds", &["--seeds", "2"], "--seeds");
}
