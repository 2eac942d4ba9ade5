//! The rasterization prepass: draw the scene once per camera at the raster resolution (plus a
//! guard band) and keep, per pixel, what is visible and its screen-space derivatives; opaque
//! objects first, transparent ones in a second pass against the opaque depth; then trace or
//! estimate what the view's mirrors show, and trace which terrain shadows what it sees.
//! Everything ends as [`Footprints`].

pub mod cpu;
mod draw;
mod footprints;
mod frame;
pub mod gpu;
mod hidden;
mod reflect;
mod shadow;
mod silhouette;
mod subpixel;
mod traced;

pub use draw::{DrawList, Vertex};
pub use footprints::{Footprints, Source};
pub use frame::{jacobian_singular_values, Frame};
pub use gpu::NoGpuAdapter;
pub use traced::TraceStats;

use crate::scene::{Resolution, Scene};
use anyhow::Result;
use footprints::split_by_glass;
use glam::Vec2;
use gpu::{elapsed_ms, GpuPrepass};
use hidden::hidden_ground;
use reflect::{reflections, ViewRays};
use serde::Serialize;
use shadow::shadow_casters;
use silhouette::silhouettes;
use std::time::Instant;
use subpixel::{subpixel_footprints, SubpixelView};
use traced::TracedScene;

/// Which rasterizer the user asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendChoice {
    /// The GPU when a hardware adapter exists, the CPU rasterizer otherwise (a software
    /// adapter, lavapipe, is slower than it).
    #[default]
    Auto,
    /// The GPU (wgpu; lavapipe counts), or fail.
    Gpu,
    /// lodplan's own CPU rasterizer.
    Cpu,
}

/// An opened rasterizer.
pub enum Backend {
    /// A wgpu device and its pipelines.
    Gpu(Box<GpuPrepass>),
    /// lodplan's own CPU rasterizer.
    Cpu,
}

/// Milliseconds per prepass stage, summed over cameras.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimings {
    /// Opening the device and building the pipeline (GPU only).
    pub device_ms: f64,
    /// Building the draw list; uploads (GPU) or clipping and binning (CPU).
    pub setup_ms: f64,
    /// Drawing.
    pub raster_ms: f64,
    /// Copying the targets back to the host (GPU only).
    pub readback_ms: f64,
    /// Sorting pixels by glass, sub-pixel objects and reflections (BVH build, ray tracing).
    pub trace_ms: f64,
}

impl StageTimings {
    /// Every stage together.
    pub fn total_ms(&self) -> f64 {
        self.device_ms + self.setup_ms + self.raster_ms + self.readback_ms + self.trace_ms
    }
}

/// Per view, in scene camera order, the footprints it observed (direct, through glass,
/// reflected).
pub struct PrepassOutput {
    /// Per view, its footprint sets (direct, transparent, silhouette, reflection, shadow,
    /// hidden).
    pub views: Vec<Vec<Footprints>>,
    /// Time per stage.
    pub timings: StageTimings,
    /// Rays traced and the BVH's build.
    pub tracing: TraceStats,
}

/// The raster with its guard band: `size` pixels at the angle per pixel of the unpadded
/// raster, `widen` times the image per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardBand {
    /// Raster size with the band.
    pub size: [u32; 2],
    /// How much wider (taller) than the image the banded raster sees.
    pub widen: Vec2,
}

impl GuardBand {
    /// `fraction` of the raster's width (height) added on the left and right (top and bottom),
    /// rounded to whole pixels.
    pub fn new(raster: Resolution, fraction: f32) -> Self {
        let pad = |n: u32| (fraction as f64 * n as f64).round() as u32;
        let size = [
            raster.width + 2 * pad(raster.width),
            raster.height + 2 * pad(raster.height),
        ];
        Self {
            size,
            widen: Vec2::new(
                size[0] as f32 / raster.width as f32,
                size[1] as f32 / raster.height as f32,
            ),
        }
    }
}

/// A backend as [`Backend::open`] opened it.
pub struct OpenedBackend {
    /// The backend.
    pub backend: Backend,
    /// Why `Auto` fell back to the CPU, when it did.
    pub fallback_reason: Option<String>,
    /// How long opening took (a GPU device is most of a small prepass).
    pub device_ms: f64,
}

impl Backend {
    /// Opens the chosen backend. `Auto` falls back to the CPU when no adapter opens, and returns
    /// the reason so that it can be reported.
    pub fn open(choice: BackendChoice) -> Result<OpenedBackend> {
        let start = Instant::now();
        let (backend, fallback_reason) = match choice {
            BackendChoice::Cpu => (Backend::Cpu, None),
            BackendChoice::Gpu => (Backend::Gpu(Box::new(GpuPrepass::new(true)?)), None),
            // A hardware GPU only: lavapipe is slower than the CPU backend.
            BackendChoice::Auto => match GpuPrepass::new(false) {
                Ok(gpu) => (Backend::Gpu(Box::new(gpu)), None),
                Err(e) => (Backend::Cpu, Some(format!("{e:#}"))),
            },
        };
        Ok(OpenedBackend {
            backend,
            fallback_reason,
            device_ms: elapsed_ms(start),
        })
    }

    /// `"gpu"` or `"cpu"`.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Gpu(_) => "gpu",
            Backend::Cpu => "cpu",
        }
    }

    /// The adapter that draws, in words.
    pub fn adapter(&self) -> String {
        match self {
            Backend::Gpu(gpu) => gpu.context.describe(),
            Backend::Cpu => format!(
                "lodplan CPU rasterizer ({} threads)",
                rayon::current_num_threads()
            ),
        }
    }

    /// Runs the prepass of `scene`: per camera, both raster passes and the reflections.
    pub fn run(&self, scene: &Scene) -> Result<PrepassOutput> {
        let mut timings = StageTimings::default();
        let start = Instant::now();
        let list = DrawList::from_scene(scene);
        timings.setup_ms += elapsed_ms(start);
        let (raster, render) = (scene.raster, scene.render);
        let band = GuardBand::new(raster, scene.plan.guard_band);
        let pixel_scale = Vec2::new(
            raster.width as f32 / render.width as f32,
            raster.height as f32 / render.height as f32,
        );
        let aspect = render.width as f32 / render.height as f32;
        let mut traced = TracedScene::new(scene);
        let bounds = list.region_bounds(scene);
        let mut views = Vec::with_capacity(scene.cameras.len());
        for camera in &scene.cameras {
            let view_proj = camera.widened_view_proj(aspect, band.widen);
            let (opaque, transparent) = match self {
                Backend::Gpu(gpu) => {
                    gpu.rasterize(&list, view_proj, band.size, pixel_scale, &mut timings)?
                }
                Backend::Cpu => {
                    let start = Instant::now();
                    let [w, h] = band.size;
                    let mut depth = cpu::clear_depth(w, h);
                    let draw = |vertices, depth: &mut [f32]| {
                        cpu::rasterize(vertices, view_proj, band.size, pixel_scale, depth)
                    };
                    let opaque = draw(list.opaque_vertices(), &mut depth);
                    let transparent = (!list.transparent_vertices().is_empty())
                        .then(|| draw(list.transparent_vertices(), &mut depth));
                    timings.raster_ms += elapsed_ms(start);
                    (opaque, transparent)
                }
            };
            let start = Instant::now();
            let blur = scene.plan.transparency.refraction_blur;
            let mut footprints = Vec::from(split_by_glass(&opaque, transparent.as_ref(), blur));
            let outline = scene.plan.subdivision.silhouette_error;
            if outline < 1.0 {
                footprints.push(silhouettes(scene, &opaque, outline));
            }
            let frames: Vec<&Frame> = std::iter::once(&opaque).chain(&transparent).collect();
            let rays = ViewRays {
                eye: camera.eye,
                near: camera.near,
                inverse_view_proj: view_proj.inverse(),
                size: band.size,
                rendered_pixel_ndc: Vec2::new(
                    2.0 * pixel_scale.x / band.size[0] as f32,
                    2.0 * pixel_scale.y / band.size[1] as f32,
                ),
            };
            let subpixel = SubpixelView {
                eye: camera.eye,
                view_proj,
                size: band.size,
                pixel_at_unit_depth: 2.0 * (camera.fov_y_deg.to_radians() * 0.5).tan()
                    / render.height as f32,
            };
            let missed = subpixel_footprints(&mut traced, &bounds, &footprints, &subpixel);
            footprints.push(missed);
            let hidden = hidden_ground(&mut traced, &bounds, &footprints, &subpixel);
            footprints.push(hidden);
            let reflected = reflections(&mut traced, &frames, &footprints, &rays);
            footprints.push(reflected);
            let (casters, shadow_rays) = shadow_casters(&mut traced, &opaque, &rays);
            traced.stats.rays += shadow_rays;
            footprints.push(casters);
            timings.trace_ms += elapsed_ms(start);
            views.push(footprints);
        }
        Ok(PrepassOutput {
            views,
            timings,
            tracing: traced.stats,
        })
    }
}
