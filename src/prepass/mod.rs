//! The rasterization prepass: draw the scene once per camera at the raster resolution and keep,
//! per pixel, what is visible and its screen-space derivatives.

pub mod cpu;
mod draw;
mod frame;
pub mod gpu;

pub use draw::{uv_mapper, DrawList, Vertex};
pub use frame::{jacobian_singular_values, Frame};

use crate::scene::Scene;
use anyhow::Result;
use glam::Vec2;
use gpu::{elapsed_ms, GpuPrepass};
use serde::Serialize;
use std::time::Instant;

/// Which rasterizer the user asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendChoice {
    /// The GPU when an adapter exists, the CPU rasterizer otherwise.
    #[default]
    Auto,
    Gpu,
    Cpu,
}

/// An opened rasterizer.
pub enum Backend {
    Gpu(Box<GpuPrepass>),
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
}

impl StageTimings {
    pub fn total_ms(&self) -> f64 {
        self.device_ms + self.setup_ms + self.raster_ms + self.readback_ms
    }
}

/// One frame per camera, in scene order.
pub struct PrepassOutput {
    pub frames: Vec<Frame>,
    pub timings: StageTimings,
}

impl Backend {
    /// Opens the chosen backend. `Auto` falls back to the CPU when no adapter opens, and returns
    /// the reason so that it can be reported.
    pub fn open(choice: BackendChoice) -> Result<(Self, Option<String>, f64)> {
        let start = Instant::now();
        let opened = match choice {
            BackendChoice::Cpu => (Backend::Cpu, None),
            BackendChoice::Gpu => (Backend::Gpu(Box::new(GpuPrepass::new()?)), None),
            BackendChoice::Auto => match GpuPrepass::new() {
                Ok(gpu) => (Backend::Gpu(Box::new(gpu)), None),
                Err(e) => (Backend::Cpu, Some(format!("{e:#}"))),
            },
        };
        Ok((opened.0, opened.1, elapsed_ms(start)))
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

    /// Runs the prepass of `scene`: one frame per camera.
    pub fn run(&self, scene: &Scene) -> Result<PrepassOutput> {
        let mut timings = StageTimings::default();
        let start = Instant::now();
        let list = DrawList::from_scene(scene);
        timings.setup_ms += elapsed_ms(start);
        let (raster, render) = (scene.raster, scene.render);
        let pixel_scale = Vec2::new(
            raster.width as f32 / render.width as f32,
            raster.height as f32 / render.height as f32,
        );
        let aspect = render.width as f32 / render.height as f32;
        let mut frames = Vec::with_capacity(scene.cameras.len());
        for camera in &scene.cameras {
            let view_proj = camera.view_proj(aspect);
            let frame = match self {
                Backend::Gpu(gpu) => gpu.rasterize(
                    &list,
                    view_proj,
                    raster.width,
                    raster.height,
                    pixel_scale,
                    &mut timings,
                )?,
                Backend::Cpu => {
                    let start = Instant::now();
                    let frame =
                        cpu::rasterize(&list, view_proj, raster.width, raster.height, pixel_scale);
                    timings.raster_ms += elapsed_ms(start);
                    frame
                }
            };
            frames.push(frame);
        }
        Ok(PrepassOutput { frames, timings })
    }
}
