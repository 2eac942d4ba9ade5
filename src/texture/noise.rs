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

/// Gradient noise at `p` (in lattice cells) repeating every `period` cells; about [-1, 1].
pub fn perlin(p: Vec2, period: i32, seed: u32) -> f32 {
    let cell = p.floor();
    let f = p - cell;
    let i = [
        (cell.x as i32).rem_euclid(period),
        (cell.x as i32 + 1).rem_euclid(period),
    ];
    let j = [
        (cell.y as i32).rem_euclid(period),
        (cell.y as i32 + 1).rem_euclid(period),
    ];
    let grad = |di: usize, dj: usize| {
        let g = GRADIENTS[(hash3(seed, i[di], j[dj]) >> 28) as usize];
        g.dot(f - Vec2::new(di as f32, dj as f32))
    };
    let (u, v) = (fade(f.x), fade(f.y));
    let bottom = grad(0, 0) + u * (grad(1, 0) - grad(0, 0));
    let top = grad(0, 1) + u * (grad(1, 1) - grad(0, 1));
    // sqrt(2) brings the extremes of 2D gradient noise to about +-1.
    std::f32::consts::SQRT_2 * (bottom + v * (top - bottom))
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
