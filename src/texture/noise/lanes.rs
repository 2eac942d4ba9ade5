//! The arithmetic the noise needs, on one value or on eight at once: [`super::perlin`] and fBm
//! are written once over [`Lanes`], and a row of texels runs them eight texels per instruction
//! (`wide`'s `f32x8`, explicit SIMD on stable Rust: SSE2 pairs on the baseline x86-64 target,
//! AVX with `-C target-cpu`). The operations and their order are the scalar code's, so the
//! eight-lane result is the scalar one bit for bit (tested).

use std::ops::{Add, BitXor, Div, Mul, Sub};
use wide::{f32x8, i32x8, u32x8};

/// Floating-point lanes: `f32`, or eight of them.
pub trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// The matching integer lanes (hashes, lattice coordinates).
    type Word: Word;
    fn splat(x: f32) -> Self;
    fn floor(self) -> Self;
    fn abs(self) -> Self;
    /// Clamped to [0, 1].
    fn clamp01(self) -> Self;
    /// A floored coordinate plus `offset`, as a lattice index wrapped into `[0, period)`. The
    /// eight-lane version wraps one period either way, which covers the coordinates its callers
    /// pass (texel centres inside the unit square).
    fn wrapped_cell(self, offset: i32, period: i32) -> Self::Word;
    /// The unit gradient `GRADIENTS[k]` for `k` per lane.
    fn gradient(k: Self::Word) -> (Self, Self);
}

/// Unsigned 32-bit integer lanes, wrapping.
pub trait Word: Copy + BitXor<Output = Self> {
    fn splat(x: u32) -> Self;
    fn shr(self, bits: u32) -> Self;
    fn wrapping_mul(self, k: u32) -> Self;
    fn wrapping_add(self, other: Self) -> Self;
}

/// Sixteen unit gradients, evenly spaced in angle: (cos, sin) of k * 22.5 degrees.
pub(super) const GRADIENTS: [[f32; 2]; 16] = {
    const H: f32 = std::f32::consts::FRAC_1_SQRT_2;
    const C: f32 = 0.923_879_5; // cos 22.5 degrees
    const S: f32 = 0.382_683_43; // sin 22.5 degrees
    const COS: [f32; 16] = [
        1.0, C, H, S, 0.0, -S, -H, -C, -1.0, -C, -H, -S, 0.0, S, H, C,
    ];
    let mut g = [[0.0; 2]; 16];
    let mut k = 0;
    while k < 16 {
        g[k] = [COS[k], COS[(k + 12) % 16]];
        k += 1;
    }
    g
};

impl Lanes for f32 {
    type Word = u32;
    fn splat(x: f32) -> Self {
        x
    }
    fn floor(self) -> Self {
        f32::floor(self)
    }
    fn abs(self) -> Self {
        f32::abs(self)
    }
    fn clamp01(self) -> Self {
        self.clamp(0.0, 1.0)
    }
    fn wrapped_cell(self, offset: i32, period: i32) -> u32 {
        (self as i32 + offset).rem_euclid(period) as u32
    }
    fn gradient(k: u32) -> (Self, Self) {
        let [x, y] = GRADIENTS[k as usize];
        (x, y)
    }
}

impl Word for u32 {
    fn splat(x: u32) -> Self {
        x
    }
    fn shr(self, bits: u32) -> Self {
        self >> bits
    }
    fn wrapping_mul(self, k: u32) -> Self {
        u32::wrapping_mul(self, k)
    }
    fn wrapping_add(self, other: Self) -> Self {
        u32::wrapping_add(self, other)
    }
}

impl Lanes for f32x8 {
    type Word = u32x8;
    fn splat(x: f32) -> Self {
        f32x8::splat(x)
    }
    fn floor(self) -> Self {
        f32x8::floor(self)
    }
    fn abs(self) -> Self {
        f32x8::abs(self)
    }
    fn clamp01(self) -> Self {
        self.max(f32x8::ZERO).min(f32x8::ONE)
    }
    fn wrapped_cell(self, offset: i32, period: i32) -> u32x8 {
        let period = i32x8::splat(period);
        let c = self.trunc_int() + i32x8::splat(offset);
        let above: i32x8 = c.simd_ge(period);
        let c = above.select(c - period, c);
        let below: i32x8 = c.simd_lt(i32x8::ZERO);
        below.select(c + period, c).cast_unsigned()
    }
    fn gradient(k: u32x8) -> (Self, Self) {
        let g = k.to_array().map(|k| GRADIENTS[k as usize]);
        (
            f32x8::from(g.map(|[x, _]| x)),
            f32x8::from(g.map(|[_, y]| y)),
        )
    }
}

impl Word for u32x8 {
    fn splat(x: u32) -> Self {
        u32x8::splat(x)
    }
    fn shr(self, bits: u32) -> Self {
        self >> bits
    }
    fn wrapping_mul(self, k: u32) -> Self {
        self * u32x8::splat(k)
    }
    fn wrapping_add(self, other: Self) -> Self {
        self + other
    }
}
