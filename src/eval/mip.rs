//! Mip-mapped textures for the evaluation renderer: a box-filtered chain in linear values,
//! sampled trilinearly with repeat addressing, as a GPU would with the same LOD.

use crate::texture::TextureUsage;
use crate::texture::{is_colour, srgb_to_linear, stores_linear, ImageOrigin};
use anyhow::Result;
use glam::{Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;

/// One level: linear RGB, row-major from the top row (v = 1), like the baked PNGs.
#[derive(Debug, Clone)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<Vec3>,
}

/// A baked texture as the renderer samples it: its mip chain, in linear light. Shared, not
/// copied, when cloned: a sweep hands the same texture to many points.
#[derive(Debug, Clone)]
pub struct MipTexture {
    levels: Arc<[Level]>,
}

impl MipTexture {
    /// Decodes a texture file as `usage` stores it (colour sRGB-decoded, data as is).
    pub fn load(path: &Path, usage: TextureUsage) -> Result<Self> {
        let img = ImageOrigin::File(path.to_path_buf()).decode()?;
        let srgb = is_colour(usage) && !stores_linear(&img);
        let decode = |c: f32| {
            if srgb {
                srgb_to_linear(c)
            } else {
                c
            }
        };
        let texels = img
            .to_rgb32f()
            .into_raw()
            .chunks_exact(3)
            .map(|c| Vec3::new(decode(c[0]), decode(c[1]), decode(c[2])))
            .collect();
        Ok(Self::new(img.width(), img.height(), texels))
    }

    /// Builds the chain down to 1x1. Each level halves each axis (rounding down, at least 1) and
    /// every texel is the exact area average of the finer texels it covers, odd sizes included.
    pub fn new(width: u32, height: u32, texels: Vec<Vec3>) -> Self {
        assert_eq!(texels.len(), width as usize * height as usize);
        let mut levels = vec![Level {
            width,
            height,
            texels,
        }];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            levels.push(last.halved());
        }
        Self {
            levels: levels.into(),
        }
    }

    /// Width of the finest level.
    pub fn width(&self) -> u32 {
        self.levels[0].width
    }

    /// Height of the finest level.
    pub fn height(&self) -> u32 {
        self.levels[0].height
    }

    /// Trilinear lookup at `uv` (repeat addressing) with level of detail `lod` (log2 of the
    /// texels per pixel on level 0), clamped to the chain.
    pub fn sample(&self, uv: Vec2, lod: f32) -> Vec3 {
        let top = (self.levels.len() - 1) as f32;
        let lod = if lod.is_finite() {
            lod.clamp(0.0, top)
        } else {
            top
        };
        let fine = lod.floor() as usize;
        let t = lod - fine as f32;
        let a = self.levels[fine].bilinear(uv);
        if t == 0.0 {
            return a;
        }
        a.lerp(self.levels[fine + 1].bilinear(uv), t)
    }

    /// Size of a texel of the level `lod` selects, in uv units: the step for finite differences.
    pub fn texel_step(&self, lod: f32) -> Vec2 {
        let level = &self.levels[(lod.max(0.0).round() as usize).min(self.levels.len() - 1)];
        Vec2::new(1.0 / level.width as f32, 1.0 / level.height as f32)
    }
}

impl Level {
    /// The bilinear filter of the texels around `uv`, the texture repeating.
    fn bilinear(&self, uv: Vec2) -> Vec3 {
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        if !(x.is_finite() && y.is_finite()) {
            return self.texels[0];
        }
        let (x0, y0) = (floor(x), floor(y));
        let (fx, fy) = (x - x0, y - y0);
        // The two columns and rows the filter reads, wrapped once each: a wrap per texel read
        // was eight 64-bit divisions a lookup (with `floor` inline, the lookup's samples under
        // `perf` fell by a quarter).
        let wrapped = |at: f32, size: u32| {
            let first = (at as i64).rem_euclid(i64::from(size)) as usize;
            [
                first,
                if first + 1 == size as usize {
                    0
                } else {
                    first + 1
                },
            ]
        };
        let [c0, c1] = wrapped(x0, self.width);
        let [r0, r1] = wrapped(y0, self.height).map(|r| r * self.width as usize);
        let texel = |row: usize, column: usize| self.texels[row + column];
        let top = texel(r0, c0).lerp(texel(r0, c1), fx);
        let bottom = texel(r1, c0).lerp(texel(r1, c1), fx);
        top.lerp(bottom, fy)
    }

    fn halved(&self) -> Level {
        let width = (self.width / 2).max(1);
        let height = (self.height / 2).max(1);
        let columns = box_weights(self.width, width);
        let rows = box_weights(self.height, height);
        let mut texels = Vec::with_capacity(width as usize * height as usize);
        for row in &rows {
            for column in &columns {
                let mut sum = Vec3::ZERO;
                for &(y, wy) in row {
                    for &(x, wx) in column {
                        sum += self.texels[y * self.width as usize + x] * (wx * wy);
                    }
                }
                texels.push(sum);
            }
        }
        Level {
            width,
            height,
            texels,
        }
    }
}

/// `v.floor()` for a finite `v`, inline: without SSE4.1 `floor` is a call into libm, two per
/// bilinear lookup. Below 2^23 a truncation toward zero, one lower for a negative fraction;
/// from there every `f32` is an integer.
fn floor(v: f32) -> f32 {
    if v.abs() < 8_388_608.0 {
        let truncated = v as i32 as f32;
        if truncated > v {
            truncated - 1.0
        } else {
            truncated
        }
    } else {
        v
    }
}

/// For each of `to` target cells, the source cells it overlaps and their weights (summing to 1):
/// an exact box filter from `from` cells onto `to`.
fn box_weights(from: u32, to: u32) -> Vec<Vec<(usize, f32)>> {
    let ratio = from as f64 / to as f64;
    (0..to)
        .map(|i| {
            let (lo, hi) = (i as f64 * ratio, (i + 1) as f64 * ratio);
            (lo.floor() as usize..(hi.ceil() as usize).min(from as usize))
                .map(|s| {
                    let overlap = (hi.min(s as f64 + 1.0) - lo.max(s as f64)).max(0.0);
                    (s, (overlap / ratio) as f32)
                })
                .filter(|&(_, w)| w > 0.0)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_levels_keep_the_mean() {
        let texels: Vec<Vec3> = (0..15).map(|i| Vec3::splat(i as f32)).collect();
        let tex = MipTexture::new(5, 3, texels);
        let mean = 7.0;
        for level in tex.levels.iter() {
            let m: f32 = level.texels.iter().map(|t| t.x).sum::<f32>() / level.texels.len() as f32;
            assert!((m - mean).abs() < 1e-4, "{m}");
        }
        assert_eq!(tex.levels.last().map(|l| (l.width, l.height)), Some((1, 1)));
    }

    #[test]
    fn texel_centres_sample_exactly_and_lod_clamps() {
        let texels: Vec<Vec3> = (0..4).map(|i| Vec3::splat(i as f32)).collect();
        let tex = MipTexture::new(2, 2, texels);
        // Top-left texel (row 0 is v = 1) at its centre.
        assert_eq!(tex.sample(Vec2::new(0.25, 0.75), 0.0), Vec3::splat(0.0));
        assert_eq!(tex.sample(Vec2::new(0.75, 0.25), -3.0), Vec3::splat(3.0));
        assert_eq!(tex.sample(Vec2::new(0.1, 0.9), 9.0), Vec3::splat(1.5));
        assert_eq!(
            tex.sample(Vec2::new(0.25, 0.75), f32::NAN),
            Vec3::splat(1.5)
        );
    }

    #[test]
    fn floor_is_the_standard_floor_and_lookups_wrap_on_both_sides() {
        let values = [
            -8_388_609.0,
            -2.5,
            -2.0,
            -0.25,
            0.0,
            0.75,
            3.0,
            1e9,
            f32::MAX,
            -f32::MAX,
        ];
        for v in values
            .into_iter()
            .chain((0..2000).map(|i| (i as f32 - 1000.0) * 0.137))
        {
            assert_eq!(floor(v), v.floor(), "{v}");
        }
        // A 3 x 2 texture read a whole number of repeats away is read where it started.
        let texels: Vec<Vec3> = (0..6).map(|i| Vec3::splat(i as f32)).collect();
        let tex = MipTexture::new(3, 2, texels);
        for uv in [
            Vec2::new(0.3, 0.6),
            Vec2::new(0.01, 0.99),
            Vec2::new(0.99, 0.01),
        ] {
            for repeat in [-3.0, -1.0, 2.0] {
                let far = tex.sample(uv + Vec2::splat(repeat), 0.0);
                assert!(
                    (far - tex.sample(uv, 0.0)).abs().max_element() < 1e-4,
                    "{uv}"
                );
            }
        }
    }
}
