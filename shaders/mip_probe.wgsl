// Test oracle (tests/gpu_mip_oracle.rs): draws the prepass geometry at render resolution and
// writes, per pixel, the mip level the GPU's own sampler picked. Level k of the probe texture
// holds the value k / 255 in its red channel; sampling is nearest-mip, no anisotropy.

struct Probe {
    view_proj: mat4x4<f32>,
    // Added to the driver's level of detail (textureSampleBias), to bracket it.
    lod_bias: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<uniform> probe: Probe;
@group(0) @binding(1) var levels: texture_2d<f32>;
@group(0) @binding(2) var nearest: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = probe.view_proj * vec4<f32>(v.position, 1.0);
    out.uv = v.uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let level = textureSampleBias(levels, nearest, in.uv, probe.lod_bias).r * 255.0;
    return vec4<f32>(level, 0.0, 0.0, 0.0);
}
