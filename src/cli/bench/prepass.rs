//! Prepass stage timings on both backends.
//!
//! Scenes: the demo scene, and the demo scene plus a 1M-triangle wavy sheet (the load a dense
//! production mesh puts on the prepass); raster long sides 512 and 1024. The device is opened
//! once per backend and reported apart: it is a per-process cost, not a per-view one.

use super::{median, progress};
use crate::lod::Stages;
use crate::lod::{plan_loaded, PlanRun};
use crate::prepass::{Backend, BackendChoice};
use crate::scene::{load_scene, Geometry, Object, Resolution, Scene, TriMesh};
use anyhow::Result;
use glam::{Vec2, Vec3};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub(super) struct BenchRow {
    scene: String,
    triangles: usize,
    raster: [u32; 2],
    backend: String,
    adapter: String,
    runs: usize,
    /// Medians over `runs`, in milliseconds.
    median: Stages,
    median_total_ms: f64,
}

#[derive(Debug, Serialize)]
pub(super) struct PrepassReport {
    device_open_ms: Vec<(String, f64)>,
    rows: Vec<BenchRow>,
}

pub(super) fn run(runs: usize) -> Result<PrepassReport> {
    let files = crate::cli::demo::DemoScene::write()?;
    let demo = load_scene(&files.scene_path())?;
    let dense = with_dense_sheet(demo.clone());
    let mut backends = Vec::new();
    let mut device_open_ms = Vec::new();
    for choice in [BackendChoice::Gpu, BackendChoice::Cpu] {
        match Backend::open(choice) {
            Ok(opened) => {
                let backend = opened.backend;
                device_open_ms.push((backend.name().to_string(), opened.device_ms));
                backends.push(backend);
            }
            Err(e) => eprintln!("skipping the GPU: {e:#}"),
        }
    }
    let scenes = [("demo", &demo), ("demo + 1M-triangle sheet", &dense)];
    let configs: Vec<_> = scenes
        .iter()
        .flat_map(|s| [512u32, 1024].map(move |long| (*s, long)))
        .flat_map(|c| backends.iter().map(move |b| (c, b)))
        .collect();
    let progress = progress(configs.len() * (runs + 1))?;
    let mut rows = Vec::new();
    for (((name, scene), long), backend) in configs {
        let mut scene = scene.clone();
        scene.raster = raster_with_long_side(scene.render, long);
        progress.set_message(format!("{name}, {long}, {}", backend.name()));
        let mut samples = Vec::with_capacity(runs);
        for run in 0..=runs {
            let plan = plan_loaded(&scene, backend, &PlanRun::default())?;
            progress.inc(1);
            if run > 0 {
                samples.push(plan.prepass.stages); // run 0 warms caches and shader compilers
            }
        }
        let median = median_stages(&samples);
        rows.push(BenchRow {
            scene: name.to_string(),
            triangles: crate::prepass::DrawList::from_scene(&scene).triangle_count(),
            raster: [scene.raster.width, scene.raster.height],
            backend: backend.name().to_string(),
            adapter: backend.adapter(),
            runs,
            median_total_ms: median.total_ms(),
            median,
        });
    }
    progress.finish_and_clear();
    print_report(&device_open_ms, &rows);
    Ok(PrepassReport {
        device_open_ms,
        rows,
    })
}

fn raster_with_long_side(render: Resolution, long: u32) -> Resolution {
    let scale = long as f64 / render.width.max(render.height) as f64;
    Resolution {
        width: ((render.width as f64 * scale).round() as u32).max(1),
        height: ((render.height as f64 * scale).round() as u32).max(1),
    }
}

/// The demo scene with a 708 x 708-cell wavy sheet (1,002,528 triangles) across the view.
fn with_dense_sheet(mut scene: Scene) -> Scene {
    const CELLS: u32 = 708;
    let mut mesh = TriMesh::default();
    let mut uvs = Vec::new();
    for j in 0..=CELLS {
        for i in 0..=CELLS {
            let uv = Vec2::new(i as f32, j as f32) / CELLS as f32;
            let (x, z) = (-40.0 + 80.0 * uv.x, -30.0 + 70.0 * uv.y);
            let y = 3.0 + 1.5 * (0.3 * x).sin() * (0.2 * z).cos();
            mesh.positions.push(Vec3::new(x, y, z));
            uvs.push(uv);
        }
    }
    let node = |i: u32, j: u32| j * (CELLS + 1) + i;
    for j in 0..CELLS {
        for i in 0..CELLS {
            mesh.triangles
                .push([node(i, j), node(i, j + 1), node(i + 1, j)]);
            mesh.triangles
                .push([node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)]);
        }
    }
    mesh.uvs = Some(uvs);
    scene.objects.push(Object {
        normal_map: None,
        name: "dense_sheet".to_string(),
        material: 0,
        geometry: Geometry::Mesh(mesh),
    });
    scene
}

fn median_stages(samples: &[Stages]) -> Stages {
    let of = |f: fn(&Stages) -> f64| median(samples.iter().map(f).collect());
    Stages {
        device_ms: of(|s| s.device_ms),
        setup_ms: of(|s| s.setup_ms),
        raster_ms: of(|s| s.raster_ms),
        readback_ms: of(|s| s.readback_ms),
        trace_ms: of(|s| s.trace_ms),
        reduce_ms: of(|s| s.reduce_ms),
    }
}

fn print_report(device_open_ms: &[(String, f64)], rows: &[BenchRow]) {
    for (backend, ms) in device_open_ms {
        println!("opening the {backend} backend: {ms:.1} ms (once per process)");
    }
    println!(
        "{:<26} {:>9} {:>10} {:>4} {:>8} {:>8} {:>9} {:>8} {:>8} {:>8}",
        "scene",
        "triangles",
        "raster",
        "on",
        "setup",
        "raster",
        "readback",
        "reduce",
        "total",
        "vs cpu"
    );
    for row in rows {
        let cpu_total = rows
            .iter()
            .find(|r| r.scene == row.scene && r.raster == row.raster && r.backend == "cpu")
            .map_or(f64::NAN, |r| r.median_total_ms);
        let m = &row.median;
        println!(
            "{:<26} {:>9} {:>10} {:>4} {:>8.2} {:>8.2} {:>9.2} {:>8.2} {:>8.2} {:>7.2}x",
            row.scene,
            row.triangles,
            format!("{}x{}", row.raster[0], row.raster[1]),
            row.backend,
            m.setup_ms,
            m.raster_ms,
            m.readback_ms,
            m.reduce_ms,
            row.median_total_ms,
            row.median_total_ms / cpu_total,
        );
    }
    println!(
        "(medians in ms; \"vs cpu\" is this row's total over the CPU backend's in the same run)"
    );
}
