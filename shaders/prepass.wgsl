// Rasterization prepass: per pixel, the visible object and region, the screen-space
// derivatives of the (material-transformed) UV, and the world-position footprint.
// Must compute what src/prepass/cpu.rs computes; see that file for the conventions.

struct View {
    view_proj: mat4x4<f32>,
    // R_rast / R_rend per axis: turns per-raster-pixel differences into per-rendered-pixel ones.
    pixel_scale: vec2<f32>,
    _pad: vec2<f32>,
}

@group(0) @binding(0) var<uniform> view: View;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) object: u32,
    @location(3) region: u32,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) @interpolate(flat) ids: vec2<u32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = view.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.uv = v.uv;
    out.ids = vec2<u32>(v.object, v.region);
    return out;
}

struct Targets {
    @location(0) ids: vec2<u32>,
    @location(1) uv_derivatives: vec4<f32>,
    @location(2) world_footprint: vec2<f32>,
}

// Singular values (smallest first) of the 3x2 Jacobian [dx, dy]; frame.rs has the twin.
fn jacobian_singular_values(dx: vec3<f32>, dy: vec3<f32>) -> vec2<f32> {
    let a = dot(dx, dx);
    let b = dot(dx, dy);
    let c = dot(dy, dy);
    let mean = 0.5 * (a + c);
    let spread = sqrt(0.25 * (a - c) * (a - c) + b * b);
    return vec2<f32>(sqrt(max(mean - spread, 0.0)), sqrt(max(mean + spread, 0.0)));
}

@fragment
fn fs_main(in: VertexOut) -> Targets {
    let s = view.pixel_scale;
    let duv_dx = dpdxFine(in.uv) * s.x;
    let duv_dy = dpdyFine(in.uv) * s.y;
    let dp_dx = dpdxFine(in.world) * s.x;
    let dp_dy = dpdyFine(in.world) * s.y;
    var out: Targets;
    out.ids = in.ids;
    out.uv_derivatives = vec4<f32>(duv_dx, duv_dy);
    out.world_footprint = jacobian_singular_values(dp_dx, dp_dy);
    return out;
}
