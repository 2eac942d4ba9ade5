//! Periodic lattice noise: gradient (Perlin) noise and cellular (Worley) noise.
//!
//! Both repeat with an integer `period` in lattice cells, so a texture built from them tiles
//! seamlessly over the (u, v) unit square (materials tile textures with `uv_transform`).

use glam::Vec2;

mod lanes;

pub use lanes::Lanes;
use lanes::Word;

/// A 32-bit integer hash (lowbias32), deterministic across platforms, on one word or eight.
fn hash<W: Word>(mut x: W) -> W {
    x = x ^ x.shr(16);
    x = x.wrapping_mul(0x7feb_352d);
    x = x ^ x.shr(15);
    x = x.wrapping_mul(0x846c_a68b);
    x ^ x.shr(16)
}

/// One hash per lattice point: the coordinates folded with large odd multipliers first.
fn hash3<W: Word>(seed: u32, i: W, j: W) -> W {
    hash(
        i.wrapping_mul(0x8da6_b343)
            .wrapping_add(j.wrapping_mul(0xd816_3841))
            .wrapping_add(W::splat(seed.wrapping_mul(0xcb1a_b31f))),
    )
}

/// Perlin's quintic fade.
fn fade<L: Lanes>(t: L) -> L {
    t * t * t * (t * (t * L::splat(6.0) - L::splat(15.0)) + L::splat(10.0))
}

/// A 2D vector of lanes.
type Pair<L> = (L, L);

fn dot<L: Lanes>((ax, ay): Pair<L>, (bx, by): Pair<L>) -> L {
    ax * bx + ay * by
}

/// The lattice cell around `(x, y)` (repeating every `period` cells): the offset inside it and
/// the gradients at its corners `[00, 10, 01, 11]`.
fn cell_gradients<L: Lanes>(x: L, y: L, period: i32, seed: u32) -> (Pair<L>, [Pair<L>; 4]) {
    let (cx, cy) = (x.floor(), y.floor());
    let g = |di: i32, dj: i32| {
        let h = hash3(
            seed,
            cx.wrapped_cell(di, period),
            cy.wrapped_cell(dj, period),
        );
        L::gradient(h.shr(28))
    };
    ((x - cx, y - cy), [g(0, 0), g(1, 0), g(0, 1), g(1, 1)])
}

/// sqrt(2) brings the extremes of 2D gradient noise to about +-1.
const PERLIN_SCALE: f32 = std::f32::consts::SQRT_2;

/// The four corners' values of gradient noise in the cell at offset `(fx, fy)`.
fn corner_values<L: Lanes>((fx, fy): Pair<L>, g: [Pair<L>; 4]) -> [L; 4] {
    let one = L::splat(1.0);
    [
        dot(g[0], (fx, fy)),
        dot(g[1], (fx - one, fy)),
        dot(g[2], (fx, fy - one)),
        dot(g[3], (fx - one, fy - one)),
    ]
}

/// Gradient noise at `(x, y)` (in lattice cells) repeating every `period` cells; about [-1, 1].
/// One point, or eight (`wide::f32x8`) with the same result per lane.
pub fn perlin<L: Lanes>(x: L, y: L, period: i32, seed: u32) -> L {
    let (f, g) = cell_gradients(x, y, period, seed);
    let [v00, v10, v01, v11] = corner_values(f, g);
    let (u, v) = (fade(f.0), fade(f.1));
    let bottom = v00 + u * (v10 - v00);
    let top = v01 + u * (v11 - v01);
    L::splat(PERLIN_SCALE) * (bottom + v * (top - bottom))
}

/// [`perlin`] and its gradient (per lattice cell) at `p`, in one pass: the chain rule through
/// the quintic fade, so a filter that needs the slope pays for one noise evaluation, not three.
pub fn perlin_with_gradient(p: Vec2, period: i32, seed: u32) -> (f32, Vec2) {
    let (f, g) = cell_gradients(p.x, p.y, period, seed);
    let [v00, v10, v01, v11] = corner_values(f, g);
    let [g00, g10, g01, g11] = g.map(|(x, y)| Vec2::new(x, y));
    let (u, v) = (fade(f.0), fade(f.1));
    let (du, dv) = (fade_slope(f.0), fade_slope(f.1));
    let bottom = v00 + u * (v10 - v00);
    let top = v01 + u * (v11 - v01);
    let bottom_slope = g00 + u * (g10 - g00) + Vec2::new(du * (v10 - v00), 0.0);
    let top_slope = g01 + u * (g11 - g01) + Vec2::new(du * (v11 - v01), 0.0);
    let slope = bottom_slope + v * (top_slope - bottom_slope) + Vec2::new(0.0, dv * (top - bottom));
    (
        PERLIN_SCALE * (bottom + v * (top - bottom)),
        PERLIN_SCALE * slope,
    )
}

/// The derivative of [`fade`].
fn fade_slope(t: f32) -> f32 {
    30.0 * t * t * (t - 1.0) * (t - 1.0)
}

/// Distance from `p` (in cells) to the nearest feature point, one per cell, repeating every
/// `period` cells; in [0, about 1.2].
pub fn worley(p: Vec2, period: i32, seed: u32) -> f32 {
    let cell = p.floor();
    let mut nearest = f32::INFINITY;
    for dj in -1..=1 {
        for di in -1..=1 {
            let c = cell + Vec2::new(di as f32, dj as f32);
            let h = hash3(
                seed,
                c.x.wrapped_cell(0, period),
                c.y.wrapped_cell(0, period),
            );
            let jitter = Vec2::new((h & 0xffff) as f32 / 65536.0, (h >> 16) as f32 / 65536.0);
            nearest = nearest.min((c + jitter).distance(p));
        }
    }
    nearest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gradient_is_the_noise_slope() {
        // Central differences of `perlin` agree with the analytic gradient, and the value is
        // `perlin`'s, bit for bit.
        for k in 0..200 {
            let p = Vec2::new(k as f32 * 0.377 + 0.01, k as f32 * 0.213 + 0.02);
            let (value, gradient) = perlin_with_gradient(p, 16, 5);
            assert_eq!(value, perlin(p.x, p.y, 16, 5));
            let h = 1e-3;
            let dx = (perlin(p.x + h, p.y, 16, 5) - perlin(p.x - h, p.y, 16, 5)) / (2.0 * h);
            let dy = (perlin(p.x, p.y + h, 16, 5) - perlin(p.x, p.y - h, 16, 5)) / (2.0 * h);
            assert!(
                (gradient - Vec2::new(dx, dy)).length() < 2e-2,
                "{p}: {gradient} vs {dx}, {dy}"
            );
        }
    }
}
