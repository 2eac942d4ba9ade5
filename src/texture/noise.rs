//! Periodic lattice noise: gradient (Perlin) noise and cellular (Worley) noise.
//!
//! Both repeat with an integer `period` in lattice cells, so a texture built from them tiles
//! seamlessly over the (u, v) unit square (materials tile textures with `uv_transform`).

use glam::Vec2;

/// A 32-bit integer hash (lowbias32), deterministic across platforms.
pub fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// One hash per lattice point: the coordinates folded with large odd multipliers first.
fn hash3(seed: u32, i: i32, j: i32) -> u32 {
    hash(
        (i as u32)
            .wrapping_mul(0x8da6_b343)
            .wrapping_add((j as u32).wrapping_mul(0xd816_3841))
            .wrapping_add(seed.wrapping_mul(0xcb1a_b31f)),
    )
}

/// Sixteen unit gradients, evenly spaced in angle: (cos, sin) of k * 22.5 degrees.
const GRADIENTS: [Vec2; 16] = {
    const H: f32 = std::f32::consts::FRAC_1_SQRT_2;
    const C: f32 = 0.923_879_5; // cos 22.5 degrees
    const S: f32 = 0.382_683_43; // sin 22.5 degrees
    const COS: [f32; 16] = [
        1.0, C, H, S, 0.0, -S, -H, -C, -1.0, -C, -H, -S, 0.0, S, H, C,
    ];
    let mut g = [Vec2::ZERO; 16];
    let mut k = 0;
    while k < 16 {
        g[k] = Vec2::new(COS[k], COS[(k + 12) % 16]);
        k += 1;
    }
    g
};

/// Perlin's quintic fade.
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// The lattice cell around `p` (repeating every `period` cells): `p`'s offset inside it and
/// the gradients at its corners `[00, 10, 01, 11]`.
fn cell_gradients(p: Vec2, period: i32, seed: u32) -> (Vec2, [Vec2; 4]) {
    let cell = p.floor();
    let wrap = |c: f32, d: i32| (c as i32 + d).rem_euclid(period);
    let g = |di: i32, dj: i32| {
        GRADIENTS[(hash3(seed, wrap(cell.x, di), wrap(cell.y, dj)) >> 28) as usize]
    };
    (p - cell, [g(0, 0), g(1, 0), g(0, 1), g(1, 1)])
}

/// sqrt(2) brings the extremes of 2D gradient noise to about +-1.
const PERLIN_SCALE: f32 = std::f32::consts::SQRT_2;

/// Gradient noise at `p` (in lattice cells) repeating every `period` cells; about [-1, 1].
pub fn perlin(p: Vec2, period: i32, seed: u32) -> f32 {
    let (f, [g00, g10, g01, g11]) = cell_gradients(p, period, seed);
    let (v00, v10) = (g00.dot(f), g10.dot(f - Vec2::X));
    let (v01, v11) = (g01.dot(f - Vec2::Y), g11.dot(f - Vec2::ONE));
    let (u, v) = (fade(f.x), fade(f.y));
    let bottom = v00 + u * (v10 - v00);
    let top = v01 + u * (v11 - v01);
    PERLIN_SCALE * (bottom + v * (top - bottom))
}

/// [`perlin`] and its gradient (per lattice cell) at `p`, in one pass: the chain rule through
/// the quintic fade, so a filter that needs the slope pays for one noise evaluation, not three.
pub fn perlin_with_gradient(p: Vec2, period: i32, seed: u32) -> (f32, Vec2) {
    let (f, [g00, g10, g01, g11]) = cell_gradients(p, period, seed);
    let (v00, v10) = (g00.dot(f), g10.dot(f - Vec2::X));
    let (v01, v11) = (g01.dot(f - Vec2::Y), g11.dot(f - Vec2::ONE));
    let (u, v) = (fade(f.x), fade(f.y));
    let (du, dv) = (fade_slope(f.x), fade_slope(f.y));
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
                (c.x as i32).rem_euclid(period),
                (c.y as i32).rem_euclid(period),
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
            assert_eq!(value, perlin(p, 16, 5));
            let h = 1e-3;
            let dx = (perlin(p + Vec2::X * h, 16, 5) - perlin(p - Vec2::X * h, 16, 5)) / (2.0 * h);
            let dy = (perlin(p + Vec2::Y * h, 16, 5) - perlin(p - Vec2::Y * h, 16, 5)) / (2.0 * h);
            assert!(
                (gradient - Vec2::new(dx, dy)).length() < 2e-2,
                "{p}: {gradient} vs {dx}, {dy}"
            );
        }
    }
}
