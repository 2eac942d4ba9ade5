//! The wgpu prepass: headless, one render pass into three colour targets plus depth, and a
//! second one for transparent objects into three more against the same depth.
//!
//! Target budget: Rg32Uint (8 B) + Rgba32Float (16 B) + Rg32Float (8 B) = 32 B per sample, exactly
//! wgpu's default `max_color_attachment_bytes_per_sample`, so the pass runs on any adapter without
//! splitting. The per-texture reduction runs on the CPU after readback (see `lod::texture`).

use super::draw::{DrawList, Vertex};
use super::frame::Frame;
use super::StageTimings;
use anyhow::{bail, Context, Result};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec2};
use std::time::Instant;
use wgpu::util::DeviceExt;

/// A device and queue on the first adapter wgpu offers (a real GPU, or Mesa's lavapipe).
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What adapter it is.
    pub adapter: wgpu::AdapterInfo,
}

/// No GPU adapter opened: what a caller that asked for the GPU can fall back on (as
/// `BackendChoice::Auto` does), found with `error.downcast_ref::<NoGpuAdapter>()`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no GPU adapter ({reason}); install mesa-vulkan-drivers for lavapipe")]
pub struct NoGpuAdapter {
    /// What wgpu said.
    pub reason: String,
}

impl GpuContext {
    /// Opens a headless device, with every limit the adapter supports (large scenes need big
    /// vertex buffers). With `software: false` a software rasterizer (Mesa's lavapipe, wgpu's
    /// `DeviceType::Cpu`) is refused before its device is made: it draws the prepass about 2x
    /// slower than lodplan's own CPU rasterizer (`lodplan bench prepass`) and its device
    /// reserves about 70 MB.
    pub fn new(software: bool) -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
        });
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| NoGpuAdapter {
            reason: e.to_string(),
        })?;
        let info = adapter.get_info();
        if !software && info.device_type == wgpu::DeviceType::Cpu {
            bail!(
                "the only GPU adapter is a software rasterizer ({}), slower than the CPU backend",
                info.name
            );
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("lodplan"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .context("cannot open the GPU device")?;
        Ok(Self {
            device,
            queue,
            adapter: info,
        })
    }

    /// "name (backend, device type)", as reported in plans.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.adapter.name, self.adapter.backend, self.adapter.device_type
        )
    }

    /// Copies mip level 0 of a 2D texture with texels of type `T` into a tightly packed vector.
    pub fn read_texture<T: Pod>(&self, texture: &wgpu::Texture, mip_level: u32) -> Result<Vec<T>> {
        let size = texture
            .size()
            .mip_level_size(mip_level, texture.dimension());
        let texel = std::mem::size_of::<T>() as u32;
        let row = size.width * texel;
        let padded_row =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: padded_row as u64 * size.height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(size.height),
                },
            },
            wgpu::Extent3d {
                depth_or_array_layers: 1,
                ..size
            },
        );
        self.queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .context("GPU readback did not finish")?;
        rx.recv()
            .context("GPU readback was dropped")?
            .context("cannot map the GPU readback buffer")?;
        let mapped = slice
            .get_mapped_range()
            .context("cannot read the mapped buffer")?;
        let mut out = Vec::with_capacity((size.width * size.height) as usize);
        for r in 0..size.height as usize {
            let start = r * padded_row as usize;
            out.extend_from_slice(bytemuck::cast_slice(&mapped[start..start + row as usize]));
        }
        drop(mapped);
        buffer.unmap();
        Ok(out)
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ViewUniform {
    view_proj: [[f32; 4]; 4],
    pixel_scale: [f32; 2],
    _pad: [f32; 2],
}

const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;
const UV_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const WORLD_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The prepass pipeline on one device; build once, draw many views.
pub struct GpuPrepass {
    /// The device the pipelines run on.
    pub context: GpuContext,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl GpuPrepass {
    /// Opens an adapter and builds the pipelines; fails when no adapter opens, or when the only
    /// one is a software rasterizer and `software` is false ([`GpuContext::new`]).
    pub fn new(software: bool) -> Result<Self> {
        let context = GpuContext::new(software)?;
        let device = &context.device;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("prepass"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/prepass.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("prepass"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("prepass"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(Vertex::buffer_layout())],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[target(ID_FORMAT), target(UV_FORMAT), target(WORLD_FORMAT)],
            }),
            multiview_mask: None,
            cache: None,
        });
        Ok(Self {
            context,
            pipeline,
            layout,
        })
    }

    /// Draws `list` through `view_proj` at `size`, timing upload, raster and readback: the
    /// opaque range into one frame, then, when there is one, the transparent range into a
    /// second frame against the opaque pass's depth (see [`super::Backend::run`]).
    pub fn rasterize(
        &self,
        list: &DrawList,
        view_proj: Mat4,
        size: [u32; 2],
        pixel_scale: Vec2,
        timings: &mut StageTimings,
    ) -> Result<(Frame, Option<Frame>)> {
        let device = &self.context.device;
        let start = Instant::now();
        let max_buffer = device.limits().max_buffer_size;
        let bytes = std::mem::size_of_val(list.vertices.as_slice()) as u64;
        if bytes > max_buffer {
            bail!(
                "the scene's {} triangles need a {bytes}-byte vertex buffer; this adapter allows {max_buffer} (use --backend cpu)",
                list.triangle_count()
            );
        }
        let uniform = ViewUniform {
            view_proj: view_proj.to_cols_array_2d(),
            pixel_scale: pixel_scale.to_array(),
            _pad: [0.0; 2],
        };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("view"),
            contents: bytemuck::bytes_of(&uniform),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let vertices = (!list.vertices.is_empty()).then(|| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("vertices"),
                contents: bytemuck::cast_slice(&list.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            })
        });
        let has_transparent = list.vertices.len() > list.opaque;
        let opaque = Targets::new(device, size);
        let transparent = has_transparent.then(|| Targets::new(device, size));
        let depth = target_texture(device, size, DEPTH_FORMAT, "depth");
        let depth_view = depth.create_view(&Default::default());
        timings.setup_ms += elapsed_ms(start);

        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&Default::default());
        let passes = [
            Some((&opaque, 0..list.opaque, wgpu::LoadOp::Clear(1.0))),
            transparent
                .as_ref()
                .map(|t| (t, list.opaque..list.vertices.len(), wgpu::LoadOp::Load)),
        ];
        for (targets, range, depth_load) in passes.into_iter().flatten() {
            let attachments = targets.views.each_ref().map(|view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            });
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("prepass"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: depth_load,
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let (Some(vertices), false) = (&vertices, range.is_empty()) {
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind_group, &[]);
                pass.set_vertex_buffer(0, vertices.slice(..));
                pass.draw(range.start as u32..range.end as u32, 0..1);
            }
        }
        self.context.queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .context("the GPU prepass did not finish")?;
        timings.raster_ms += elapsed_ms(start);

        let start = Instant::now();
        let opaque = opaque.read(&self.context, size)?;
        let transparent = transparent
            .map(|t| t.read(&self.context, size))
            .transpose()?;
        timings.readback_ms += elapsed_ms(start);
        Ok((opaque, transparent))
    }
}

/// The three colour targets of one pass: ids, UV derivatives, world footprint.
struct Targets {
    textures: [wgpu::Texture; 3],
    views: [wgpu::TextureView; 3],
}

impl Targets {
    fn new(device: &wgpu::Device, size: [u32; 2]) -> Self {
        let textures = [
            (ID_FORMAT, "ids"),
            (UV_FORMAT, "uv derivatives"),
            (WORLD_FORMAT, "world footprint"),
        ]
        .map(|(format, label)| target_texture(device, size, format, label));
        let views = textures
            .each_ref()
            .map(|t| t.create_view(&Default::default()));
        Self { textures, views }
    }

    fn read(&self, context: &GpuContext, [width, height]: [u32; 2]) -> Result<Frame> {
        Ok(Frame {
            width,
            height,
            ids: context.read_texture(&self.textures[0], 0)?,
            uv_derivatives: context.read_texture(&self.textures[1], 0)?,
            world_footprint: context.read_texture(&self.textures[2], 0)?,
        })
    }
}

fn target_texture(
    device: &wgpu::Device,
    [width, height]: [u32; 2],
    format: wgpu::TextureFormat,
    label: &str,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

pub(crate) fn elapsed_ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}
