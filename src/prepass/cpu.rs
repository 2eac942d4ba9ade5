//! The CPU rasterizer: the fallback without a GPU adapter and the oracle for the GPU path.
//!
//! It reproduces what the GPU pipeline computes rather than an idealized version of it:
//! homogeneous clipping against the near and far planes, pixel-centre sampling with a top-left
//! style tie rule, a strict `less` depth test in submission order, and derivatives taken as
//! *fine* differences inside each 2x2 pixel quad (`dpdxFine`/`dpdyFine`), with the quad's helper
//! pixels extrapolating the triangle's plane equations exactly as GPU helper invocations do.

use super::draw::{clip_to_pixels, Vertex};
use super::frame::{jacobian_singular_values, Frame};
use glam::{Mat4, Vec2, Vec4};
use rayon::prelude::*;

/// Rows per parallel band. Bands own disjoint rows of every target, so the result does not
/// depend on scheduling.
const BAND_ROWS: u32 = 16;

/// Interpolated attributes: world position (3) and UV (2).
const ATTRS: usize = 5;

/// A clipped, screen-mapped triangle ready to scan.
struct ScreenTriangle {
    /// Screen position in pixels (y down), depth z/w, and 1/w per corner. Coverage uses the
    /// positions snapped to the sub-pixel grid (as GPUs do), interpolation the exact ones, so
    /// that snapping a sub-pixel triangle does not bend its derivatives.
    snapped: [Vec2; 3],
    xy: [Vec2; 3],
    depth: [f32; 3],
    inv_w: [f32; 3],
    /// Attributes divided by w per corner (perspective-correct interpolation).
    attr_over_w: [[f32; ATTRS]; 3],
    /// 1 / (twice the signed area), orientation normalized to positive.
    inv_area: f64,
    ids: [u32; 2],
    rows: (u32, u32),
    cols: (u32, u32),
}

/// A depth buffer as the rasterizer keeps it: `width * height` values of z/w, 1 farthest.
pub fn clear_depth(width: u32, height: u32) -> Vec<f32> {
    vec![1.0; (width * height) as usize]
}

/// Rasterizes the triangles of `vertices` as seen through `view_proj` into a `width x height`
/// frame, depth-tested against (and updating) `depth`, which a second pass reuses.
/// `pixel_scale` is `R_rast / R_rend` per axis (see [`Frame`]).
pub fn rasterize(
    vertices: &[Vertex],
    view_proj: Mat4,
    [width, height]: [u32; 2],
    pixel_scale: Vec2,
    depth: &mut [f32],
) -> Frame {
    let triangles: Vec<ScreenTriangle> = vertices
        .par_chunks_exact(3)
        .flat_map_iter(|tri| setup_triangle(tri, view_proj, width, height))
        .collect();
    let bands = height.div_ceil(BAND_ROWS);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands as usize];
    for (i, t) in triangles.iter().enumerate() {
        for band in t.rows.0 / BAND_ROWS..=t.rows.1 / BAND_ROWS {
            bins[band as usize].push(i as u32);
        }
    }
    let mut frame = Frame::empty(width, height);
    let band_len = (BAND_ROWS * width) as usize;
    frame
        .ids
        .par_chunks_mut(band_len)
        .zip(frame.uv_derivatives.par_chunks_mut(band_len))
        .zip(frame.world_footprint.par_chunks_mut(band_len))
        .zip(depth.par_chunks_mut(band_len))
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, ((((ids, duv), dpos), depth), bin))| {
            let first_row = band as u32 * BAND_ROWS;
            let last_row = (first_row + BAND_ROWS).min(height) - 1;
            for &t in bin {
                let t = &triangles[t as usize];
                let rows = (t.rows.0.max(first_row), t.rows.1.min(last_row));
                for y in rows.0..=rows.1 {
                    for x in t.cols.0..=t.cols.1 {
                        let Some(z) = t.cover(x, y) else { continue };
                        let i = ((y - first_row) * width + x) as usize;
                        if z >= depth[i] {
                            continue;
                        }
                        depth[i] = z;
                        ids[i] = t.ids;
                        let (ddx, ddy) = t.fine_derivatives(x, y);
                        duv[i] = [
                            ddx[3] * pixel_scale.x,
                            ddx[4] * pixel_scale.x,
                            ddy[3] * pixel_scale.y,
                            ddy[4] * pixel_scale.y,
                        ];
                        let world = |d: [f32; ATTRS], s: f32| [d[0] * s, d[1] * s, d[2] * s];
                        dpos[i] = jacobian_singular_values(
                            world(ddx, pixel_scale.x),
                            world(ddy, pixel_scale.y),
                        );
                    }
                }
            }
        });
    frame
}

/// A vertex in clip space with its attributes, the unit of homogeneous clipping.
#[derive(Clone, Copy)]
struct ClipVertex {
    clip: Vec4,
    attr: [f32; ATTRS],
}

fn lerp_vertex(a: &ClipVertex, b: &ClipVertex, t: f32) -> ClipVertex {
    ClipVertex {
        clip: a.clip.lerp(b.clip, t),
        attr: std::array::from_fn(|k| a.attr[k] + (b.attr[k] - a.attr[k]) * t),
    }
}

/// Sutherland-Hodgman against one plane `dist(v) >= 0`.
fn clip_polygon(poly: &[ClipVertex], dist: impl Fn(Vec4) -> f32) -> Vec<ClipVertex> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (i, a) in poly.iter().enumerate() {
        let b = &poly[(i + 1) % poly.len()];
        let (da, db) = (dist(a.clip), dist(b.clip));
        if da >= 0.0 {
            out.push(*a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            out.push(lerp_vertex(a, b, da / (da - db)));
        }
    }
    out
}

fn setup_triangle(tri: &[Vertex], view_proj: Mat4, width: u32, height: u32) -> Vec<ScreenTriangle> {
    let corners: Vec<ClipVertex> = tri
        .iter()
        .map(|v| ClipVertex {
            clip: view_proj * Vec4::new(v.position[0], v.position[1], v.position[2], 1.0),
            attr: [
                v.position[0],
                v.position[1],
                v.position[2],
                v.uv[0],
                v.uv[1],
            ],
        })
        .collect();
    if corners.iter().any(|c| !c.clip.is_finite()) {
        return Vec::new();
    }
    // wgpu's clip volume: 0 <= z <= w. x and y need no clipping: after the near plane w > 0,
    // and the scan is clamped to the viewport (a guard band of the whole float range).
    let near = clip_polygon(&corners, |c| c.z);
    let poly = clip_polygon(&near, |c| c.w - c.z);
    let ids = [tri[0].object, tri[0].region];
    (1..poly.len().saturating_sub(1))
        .filter_map(|k| screen_triangle([poly[0], poly[k], poly[k + 1]], ids, width, height))
        .collect()
}

fn screen_triangle(
    mut c: [ClipVertex; 3],
    ids: [u32; 2],
    width: u32,
    height: u32,
) -> Option<ScreenTriangle> {
    let to_screen = |v: &ClipVertex| clip_to_pixels(v.clip, [width, height]);
    let mut xy = [to_screen(&c[0]), to_screen(&c[1]), to_screen(&c[2])];
    let mut snapped = xy.map(snap);
    let covered_area = edge(snapped[0], snapped[1], snapped[2]);
    if !(covered_area.is_finite() && covered_area != 0.0) {
        return None;
    }
    if covered_area < 0.0 {
        xy.swap(1, 2);
        snapped.swap(1, 2);
        c.swap(1, 2);
    }
    let mut area = edge(xy[0], xy[1], xy[2]);
    if area.is_nan() || area <= 0.0 {
        // A sliver that snapping turned around: interpolate on the snapped corners.
        xy = snapped;
        area = edge(xy[0], xy[1], xy[2]);
    }
    let lo = snapped[0].min(snapped[1]).min(snapped[2]);
    let hi = snapped[0].max(snapped[1]).max(snapped[2]);
    // Pixel (x, y) has its centre at (x + 0.5, y + 0.5).
    let first = |v: f32| (v - 0.5).ceil().max(0.0);
    let last = |v: f32, n: u32| (v - 0.5).floor().min(n as f32 - 1.0);
    let cols = (first(lo.x), last(hi.x, width));
    let rows = (first(lo.y), last(hi.y, height));
    if cols.0 > cols.1 || rows.0 > rows.1 {
        return None;
    }
    let inv_w = c.map(|v| 1.0 / v.clip.w);
    let attr_over_w = std::array::from_fn(|k| c[k].attr.map(|a| a * inv_w[k]));
    Some(ScreenTriangle {
        snapped,
        xy,
        depth: c.map(|v| v.clip.z / v.clip.w),
        inv_w,
        attr_over_w,
        inv_area: 1.0 / area,
        ids,
        rows: (rows.0 as u32, rows.1 as u32),
        cols: (cols.0 as u32, cols.1 as u32),
    })
}

/// Sub-pixel precision of screen positions, as on GPUs (8 bits, lavapipe's): vertices snap to
/// multiples of 1/256 pixel.
const SUBPIXEL: f32 = 256.0;

fn snap(p: Vec2) -> Vec2 {
    (p * SUBPIXEL).round() / SUBPIXEL
}

/// Twice the signed area of (a, b, p); positive when p is left of a->b in y-down pixels.
/// On snapped positions within 2^17 pixels of the origin this is exact in f64, so `edge(a, b, p)`
/// is exactly `-edge(b, a, p)` and a pixel centre on an edge shared by two triangles is
/// decided the same way for both (f32 left cracks along diagonals).
fn edge(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let [ax, ay, bx, by, px, py] = [a.x, a.y, b.x, b.y, p.x, p.y].map(f64::from);
    (bx - ax) * (py - ay) - (by - ay) * (px - ax)
}

/// Whether an edge function of exactly zero counts as inside: true for one of the two
/// directions of every edge, so a pixel centre on an edge shared by two triangles is drawn once.
fn owns_edge(a: Vec2, b: Vec2) -> bool {
    let d = b - a;
    d.y < 0.0 || (d.y == 0.0 && d.x > 0.0)
}

impl ScreenTriangle {
    /// Barycentric weights at a screen point (may be negative outside the triangle).
    fn barycentric(&self, p: Vec2) -> [f32; 3] {
        let [a, b, c] = self.xy;
        [
            (edge(b, c, p) * self.inv_area) as f32,
            (edge(c, a, p) * self.inv_area) as f32,
            (edge(a, b, p) * self.inv_area) as f32,
        ]
    }

    /// Depth when pixel (x, y)'s centre is covered, `None` otherwise.
    fn cover(&self, x: u32, y: u32) -> Option<f32> {
        let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
        let [a, b, c] = self.snapped;
        let edges = [(b, c), (c, a), (a, b)];
        for (from, to) in edges {
            let e = edge(from, to, p);
            if e < 0.0 || (e == 0.0 && !owns_edge(from, to)) {
                return None;
            }
        }
        let w = self.barycentric(p);
        Some(w[0] * self.depth[0] + w[1] * self.depth[1] + w[2] * self.depth[2])
    }

    /// Perspective-correct attributes at pixel centre (x, y), extrapolated outside the triangle.
    fn attributes(&self, x: u32, y: u32) -> [f32; ATTRS] {
        let w = self.barycentric(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
        let inv_w = w[0] * self.inv_w[0] + w[1] * self.inv_w[1] + w[2] * self.inv_w[2];
        let mut out = [0.0; ATTRS];
        for (a, o) in out.iter_mut().enumerate() {
            let n = w[0] * self.attr_over_w[0][a]
                + w[1] * self.attr_over_w[1][a]
                + w[2] * self.attr_over_w[2][a];
            *o = n / inv_w;
        }
        out
    }

    /// `dpdxFine` and `dpdyFine` of every attribute at pixel (x, y): differences between the two
    /// pixels of its quad row and quad column.
    fn fine_derivatives(&self, x: u32, y: u32) -> ([f32; ATTRS], [f32; ATTRS]) {
        let (x0, y0) = (x & !1, y & !1);
        let sub = |a: [f32; ATTRS], b: [f32; ATTRS]| std::array::from_fn(|k| a[k] - b[k]);
        let ddx = sub(self.attributes(x0 + 1, y), self.attributes(x0, y));
        let ddy = sub(self.attributes(x, y0 + 1), self.attributes(x, y0));
        (ddx, ddy)
    }
}
