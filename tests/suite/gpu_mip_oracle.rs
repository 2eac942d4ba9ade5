//! The GPU's own mip selection as the oracle for the plan.
//!
//! A plan of `W x H` says: at render resolution, the most demanding pixel has a footprint of one
//! texel of a `W x H` texture, and every other pixel at least one. So for a texture 4x larger
//! (two mip levels), the driver's level of detail is `lambda >= 2` everywhere and `lambda == 2`
//! at that pixel. We sample a texture whose level k holds the value k with nearest-mip
//! filtering and no anisotropy, at render resolution, and read back what the driver picked.
//!
//! Nearest-mip selection rounds `lambda`, so a plain sample only tells `lambda` within half a
//! level. We bracket it tighter with the sampler's LOD bias: with bias `-(0.5 - TOLERANCE)` no
//! pixel may pick a level below 2 (so `lambda >= 2 - TOLERANCE` everywhere), and with bias
//! `+(0.5 - TOLERANCE)` some pixel must still pick level 2 (so `lambda < 2 + TOLERANCE` there).

use crate::common;

use bytemuck::{Pod, Zeroable};
use common::*;
use lodplan::lod::{plan_loaded, PlanRun};
use lodplan::prepass::{Backend, DrawList, Vertex};
use lodplan::scene::{load_scene, Scene};
use serde_json::json;
use wgpu::util::DeviceExt;

/// Levels of detail by which the driver may differ from the plan. The plan rounds sizes up to
/// whole texels and the driver computes lambda in its own float precision (Vulkan even allows an
/// approximated scale factor); a tenth of a level is 7 % in size.
const TOLERANCE: f32 = 0.1;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ProbeUniform {
    view_proj: [[f32; 4]; 4],
    lod_bias: f32,
    _pad: [f32; 3],
}

/// A tilted, tiled ground quad: footprints vary by more than a level over the image, in both
/// axes differently, so the plan is neither square nor trivially uniform.
fn tilted_ground() -> serde_json::Value {
    json!({
        "render": { "width": 768, "height": 512 },
        "raster": { "width": 192, "height": 128 },
        "cameras": [{ "eye": [0, 3, 9], "target": [0, 0, -2], "fov_y_deg": 50 }],
        "textures": [{ "name": "t", "usage": "diffuse", "procedural": { "generator": "checker" } }],
        "materials": [{ "name": "m", "textures": { "diffuse": "t" },
                        "uv_transform": { "scale": [3, 5], "rotation_deg": 20 } }],
        "objects": [{ "name": "ground", "material": "m", "mesh": { "path": "quad.obj" },
                      "transform": { "rotate_deg": [-90, 0, 0], "scale": [16, 16, 1] } }],
        // The driver draws the screen only; a guard band would plan the ground beyond it.
        // Free sizes: the oracle checks the formula's size, not the mip chain's rounding.
        "plan": { "guard_band": 0, "mip_chain": false }
    })
}

/// Renders the scene at render resolution and returns the mip level picked per covered pixel.
fn picked_levels(backend: &Backend, scene: &Scene, size: [u32; 2], lod_bias: f32) -> Vec<u32> {
    let Backend::Gpu(gpu) = backend else {
        unreachable!()
    };
    let ctx = &gpu.context;
    let device = &ctx.device;
    let base = [size[0] * 4, size[1] * 4];
    let mip_count = 32 - base[0].max(base[1]).leading_zeros();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("levels"),
        size: wgpu::Extent3d {
            width: base[0],
            height: base[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: mip_count,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for level in 0..mip_count {
        let extent = texture
            .size()
            .mip_level_size(level, wgpu::TextureDimension::D2);
        let texels = vec![[level as u8, 0, 0, 255]; (extent.width * extent.height) as usize];
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(extent.width * 4),
                rows_per_image: Some(extent.height),
            },
            extent,
        );
    }
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Nearest,
        min_filter: wgpu::FilterMode::Nearest,
        mipmap_filter: wgpu::MipmapFilterMode::Nearest,
        anisotropy_clamp: 1,
        ..Default::default()
    });
    let render = scene.render;
    let uniform = ProbeUniform {
        view_proj: scene.cameras[0]
            .view_proj(render.width as f32 / render.height as f32)
            .to_cols_array_2d(),
        lod_bias,
        _pad: [0.0; 3],
    };
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::bytes_of(&uniform),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("mip probe"),
        source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/mip_probe.wgsl").into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("mip probe"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(Vertex::buffer_layout())],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::TextureFormat::R32Float.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(
                    &texture.create_view(&Default::default()),
                ),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    });
    let list = DrawList::from_scene(scene);
    let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&list.vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let target = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("picked levels"),
        size: wgpu::Extent3d {
            width: render.width,
            height: render.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = target.create_view(&Default::default());
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: None,
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: -1.0,
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, vertices.slice(..));
        pass.draw(0..list.vertices.len() as u32, 0..1);
    }
    ctx.queue.submit([encoder.finish()]);
    let picked: Vec<f32> = ctx.read_texture(&target, 0).unwrap();
    picked
        .into_iter()
        .filter(|&v| v >= 0.0)
        .map(|v| v.round() as u32)
        .collect()
}

#[test]
fn driver_mip_selection_confirms_the_plan() {
    let Some(backend) = gpu_backend() else { return };
    let dir = SceneDir::new();
    let scene = load_scene(&dir.write_scene(&tilted_ground())).unwrap();
    for planner in [&Backend::Cpu, &backend] {
        let plan = plan_loaded(&scene, planner, &PlanRun::reproducible()).unwrap();
        let t = &plan.textures[0];
        assert_eq!(t.limited_by, None, "the oracle needs an unclamped plan");
        assert_ne!(
            t.width, t.height,
            "the scene should need a non-square texture"
        );
        let size = [t.width, t.height];
        let who = format!("plan by {} ({}x{})", planner.name(), size[0], size[1]);

        let plain = picked_levels(&backend, &scene, size, 0.0);
        assert!(plain.len() > 10_000, "the quad should cover the image");
        assert_eq!(
            plain.iter().min(),
            Some(&2),
            "{who}: finest level picked without bias"
        );

        let finer = picked_levels(&backend, &scene, size, -(0.5 - TOLERANCE));
        let finest = *finer.iter().min().unwrap();
        assert!(
            finest >= 2,
            "{who}: some pixel needs lambda < {} (picked level {finest})",
            2.0 - TOLERANCE
        );

        let coarser = picked_levels(&backend, &scene, size, 0.5 - TOLERANCE);
        assert_eq!(
            coarser.iter().min(),
            Some(&2),
            "{who}: no pixel has lambda < {}: the plan is too large",
            2.0 + TOLERANCE
        );
    }
}
