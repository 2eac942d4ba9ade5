//! Height maps: loading (8/16-bit grayscale PNG or TIFF, 32-bit float EXR), sampling, and the
//! local variation that the `error` level metric needs.

use anyhow::{bail, Context, Result};
use glam::Vec2;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How a height map is interpolated between texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Bilinear (the default): the four samples around a point.
    #[default]
    Bilinear,
    /// Catmull-Rom: interpolating (passes through every texel) and C1.
    Bicubic,
}

/// A height map as a grid of samples, row 0 at v = 0, texel centres on the grid nodes (u = 0 is
/// the first column, u = 1 the last). Integer formats are normalized to [0, 1]; EXR values are
/// kept as they are.
#[derive(Clone, PartialEq)]
pub struct HeightMap {
    /// The file it was loaded from.
    pub path: PathBuf,
    /// Samples along u.
    pub width: u32,
    /// Samples along v.
    pub height: u32,
    /// Row-major samples, normalized (integer formats) or as stored (EXR).
    pub values: Vec<f32>,
}

/// Its samples as their count and hash, not one by one: `Scene::content_hash` formats the scene
/// with `Debug`, and a 149 M-texel map's samples took most of a shard's time there (and fill a
/// panic message).
impl std::fmt::Debug for HeightMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut hash = crate::fnv::Fnv1a::default();
        for v in &self.values {
            hash.bytes(&v.to_le_bytes());
        }
        f.debug_struct("HeightMap")
            .field("path", &self.path)
            .field("width", &self.width)
            .field("height", &self.height)
            .field(
                "values",
                &format_args!("{} samples, FNV-1a {}", self.values.len(), hash.hex()),
            )
            .finish()
    }
}

impl HeightMap {
    /// Loads a grayscale height map. Colour images are refused (averaging RGB would invent a
    /// surface nobody drew), and so are non-finite samples.
    pub fn load(path: &Path) -> Result<Self> {
        let img = image::open(path)
            .with_context(|| format!("cannot read height map {}", path.display()))?;
        let (width, height) = (img.width(), img.height());
        if width < 2 || height < 2 {
            bail!(
                "height map {} is {width}x{height}: it needs at least 2x2 samples",
                path.display()
            );
        }
        let values: Vec<f32> = match img {
            image::DynamicImage::ImageLuma8(buf) => {
                buf.into_raw().iter().map(|&v| v as f32 / 255.0).collect()
            }
            image::DynamicImage::ImageLuma16(buf) => {
                buf.into_raw().iter().map(|&v| v as f32 / 65535.0).collect()
            }
            // The EXR decoder expands a one-channel (Y) image to equal RGB(A).
            image::DynamicImage::ImageRgb32F(buf) => gray_channels(path, buf.as_raw(), 3)?,
            image::DynamicImage::ImageRgba32F(buf) => gray_channels(path, buf.as_raw(), 4)?,
            other => bail!(
                "height map {} is {:?}, not 8/16-bit grayscale or a float EXR",
                path.display(),
                other.color()
            ),
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            bail!(
                "height map {} has a non-finite sample at column {}, row {}",
                path.display(),
                i as u32 % width,
                i as u32 / width
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            width,
            height,
            values,
        })
    }

    #[inline]
    fn at(&self, x: i64, y: i64) -> f32 {
        let x = x.clamp(0, self.width as i64 - 1) as u32;
        let y = y.clamp(0, self.height as i64 - 1) as u32;
        self.values[(y * self.width + x) as usize]
    }

    /// Texel coordinates of (u, v), clamped to the grid.
    #[inline]
    fn texel(&self, uv: Vec2) -> (f32, f32) {
        (
            uv.x.clamp(0.0, 1.0) * (self.width - 1) as f32,
            uv.y.clamp(0.0, 1.0) * (self.height - 1) as f32,
        )
    }

    /// The surface at `uv` under `sampling`.
    pub fn sample(&self, uv: Vec2, sampling: Sampling) -> f32 {
        match sampling {
            Sampling::Bilinear => self.sample_bilinear(uv),
            Sampling::Bicubic => self.sample_bicubic(uv),
        }
    }

    /// Bilinear interpolation between the four samples around `uv`.
    pub fn sample_bilinear(&self, uv: Vec2) -> f32 {
        let (x, y) = self.texel(uv);
        // Texel coordinates are clamped to be non-negative, so truncation is `floor` (without
        // the libm call `floor` is on targets without SSE4.1).
        let (x0, y0) = (x as i64, y as i64);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let top = self.at(x0, y0) * (1.0 - fx) + self.at(x0 + 1, y0) * fx;
        let bottom = self.at(x0, y0 + 1) * (1.0 - fx) + self.at(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Catmull-Rom interpolation over the 4 x 4 samples around `uv`.
    pub fn sample_bicubic(&self, uv: Vec2) -> f32 {
        let (x, y) = self.texel(uv);
        let (x0, y0) = (x as i64, y as i64);
        let (wx, wy) = (catmull_rom(x - x0 as f32), catmull_rom(y - y0 as f32));
        let mut sum = 0.0;
        for (j, wy) in wy.iter().enumerate() {
            for (i, wx) in wx.iter().enumerate() {
                sum += wx * wy * self.at(x0 - 1 + i as i64, y0 - 1 + j as i64);
            }
        }
        sum
    }

    /// The mean gradient `(dh/du, dh/dv)` (value units per unit of u and v) of the sampled
    /// surface over the (u, v) window `window` centred at `uv`: a central difference across the
    /// window along each axis, averaged over `across` lines spread over the window's other axis.
    ///
    /// With a window of one texel this is the surface's own gradient wherever the surface is at
    /// most quadratic across the window (so for any plane or paraboloid, in both samplings: a
    /// piecewise-linear interpolant of a quadratic has the exact central difference over one
    /// texel). At a bilinear map's kinks, where the true gradient jumps from one texel to the
    /// next, it is the mean of the two sides: a vertex on a crease gets the crease's mean normal,
    /// not one side's. With a wider window (a normal-map texel covering several height texels)
    /// it is the box-filtered gradient, which is what that texel should show. The window is
    /// clipped to the unit square, so border vertices take a one-sided difference.
    pub fn mean_gradient(&self, uv: Vec2, window: Vec2, across: u32, sampling: Sampling) -> Vec2 {
        let lo = (uv - 0.5 * window).clamp(Vec2::ZERO, Vec2::ONE);
        let hi = (uv + 0.5 * window).clamp(Vec2::ZERO, Vec2::ONE);
        let lines = across.max(1);
        let line = |k: u32, lo: f32, hi: f32| {
            if lines == 1 {
                0.5 * (lo + hi)
            } else {
                lo + (hi - lo) * (k as f32 + 0.5) / lines as f32
            }
        };
        let (mut du, mut dv) = (0.0f32, 0.0f32);
        for k in 0..lines {
            let v = line(k, lo.y, hi.y);
            du += self.sample(Vec2::new(hi.x, v), sampling)
                - self.sample(Vec2::new(lo.x, v), sampling);
            let u = line(k, lo.x, hi.x);
            dv += self.sample(Vec2::new(u, hi.y), sampling)
                - self.sample(Vec2::new(u, lo.y), sampling);
        }
        let span = hi - lo;
        let per = |d: f32, span: f32| {
            if span > 0.0 {
                d / (lines as f32 * span)
            } else {
                0.0
            }
        };
        Vec2::new(per(du, span.x), per(dv, span.y))
    }

    /// One texel of the grid in (u, v).
    pub fn texel_uv(&self) -> Vec2 {
        Vec2::new(
            1.0 / (self.width - 1) as f32,
            1.0 / (self.height - 1) as f32,
        )
    }

    /// The largest second differences of the samples (value units per texel squared) over the
    /// texels covering the (u, v) rectangle `[lo, hi]`: along the axes (`h_xx`, `h_yy`: under
    /// bilinear sampling these are the slope jumps at the kinks between texels) and across them
    /// (`2 h_xy`: the twist a bilinear texel has inside it, which a saddle has even where both
    /// axis differences vanish).
    pub fn max_second_differences(&self, lo: Vec2, hi: Vec2) -> SecondDifferences {
        let (x0, y0) = self.texel(lo);
        let (x1, y1) = self.texel(hi);
        // Stencil centres stay one texel inside the grid: at the border a clamped neighbour
        // would turn the second difference into a first one.
        let (w, h) = (self.width as i64, self.height as i64);
        let xs = (x0.floor() as i64).clamp(1, (w - 2).max(1))
            ..=(x1.ceil() as i64).clamp(1, (w - 2).max(1));
        let ys = (y0.floor() as i64).clamp(1, (h - 2).max(1))
            ..=(y1.ceil() as i64).clamp(1, (h - 2).max(1));
        let mut worst = SecondDifferences::default();
        for y in ys {
            for x in xs.clone() {
                let c = self.at(x, y);
                let xx = self.at(x - 1, y) - 2.0 * c + self.at(x + 1, y);
                let yy = self.at(x, y - 1) - 2.0 * c + self.at(x, y + 1);
                let xy = 0.25
                    * (self.at(x + 1, y + 1) - self.at(x - 1, y + 1) - self.at(x + 1, y - 1)
                        + self.at(x - 1, y - 1));
                worst.axis = worst.axis.max(xx.abs()).max(yy.abs());
                worst.twist = worst.twist.max(2.0 * xy.abs());
            }
        }
        worst
    }
}

impl HeightMap {
    /// The largest twist `|h00 - h10 - h01 + h11|` (value units) of a texel touching the (u, v)
    /// rectangle `[lo, hi]`: what is left of a bilinear texel once its four corners are matched,
    /// the part no triangle can follow (the texel grid, `Meshing::TexelGrid`).
    pub fn max_texel_twist(&self, lo: Vec2, hi: Vec2) -> f32 {
        let (x0, y0) = self.texel(lo);
        let (x1, y1) = self.texel(hi);
        let (w, h) = (self.width as i64, self.height as i64);
        let xs = (x0.floor() as i64).clamp(0, (w - 2).max(0))
            ..=(x1.ceil() as i64 - 1).clamp(0, (w - 2).max(0));
        let ys = (y0.floor() as i64).clamp(0, (h - 2).max(0))
            ..=(y1.ceil() as i64 - 1).clamp(0, (h - 2).max(0));
        let mut worst = 0.0f32;
        for y in ys {
            for x in xs.clone() {
                let d =
                    self.at(x, y) - self.at(x + 1, y) - self.at(x, y + 1) + self.at(x + 1, y + 1);
                worst = worst.max(d.abs());
            }
        }
        worst
    }
}

/// See [`HeightMap::max_second_differences`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SecondDifferences {
    /// `max(|h_xx|, |h_yy|)`.
    pub axis: f32,
    /// `2 |h_xy|`.
    pub twist: f32,
}

fn gray_channels(path: &Path, raw: &[f32], channels: usize) -> Result<Vec<f32>> {
    raw.chunks_exact(channels)
        .map(|px| {
            if px[1].to_bits() != px[0].to_bits() || px[2].to_bits() != px[0].to_bits() {
                bail!(
                    "height map {} has colour (its channels differ): a height map is grayscale",
                    path.display()
                );
            }
            Ok(px[0])
        })
        .collect()
}

/// Catmull-Rom weights of the four samples around a point at fraction `t` past the second.
fn catmull_rom(t: f32) -> [f32; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

impl HeightMap {
    /// Largest difference between neighbouring samples (value units per texel) over the texels
    /// covering the (u, v) rectangle `[lo, hi]`, one texel of margin included.
    pub fn max_first_difference(&self, lo: Vec2, hi: Vec2) -> f32 {
        let (x0, y0) = self.texel(lo);
        let (x1, y1) = self.texel(hi);
        let mut worst = 0.0f32;
        for y in (y0.floor() as i64 - 1)..=(y1.ceil() as i64) {
            for x in (x0.floor() as i64 - 1)..=(x1.ceil() as i64) {
                let c = self.at(x, y);
                worst = worst
                    .max((self.at(x + 1, y) - c).abs())
                    .max((self.at(x, y + 1) - c).abs());
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(img: image::DynamicImage, name: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        img.save(&path).unwrap();
        (dir, path)
    }

    #[test]
    fn debug_names_the_samples_by_count_and_hash() {
        let map = |v: f32| HeightMap {
            path: "m.png".into(),
            width: 2,
            height: 2,
            values: vec![0.0, 0.5, v, 1.0],
        };
        let (a, b) = (format!("{:?}", map(0.25)), format!("{:?}", map(0.26)));
        assert!(a.contains("4 samples"), "{a}");
        assert_ne!(a, b, "a changed sample changes the scene's content hash");
        assert!(!a.contains("0.25"), "{a}");
    }

    #[test]
    fn colour_tiny_and_non_finite_height_maps_are_refused() {
        let (_d, rgb) = write(image::DynamicImage::new_rgb8(4, 4), "h.png");
        let err = format!("{:#}", HeightMap::load(&rgb).unwrap_err());
        assert!(
            err.contains("h.png") && err.contains("not 8/16-bit grayscale"),
            "{err}"
        );
        let (_d, tiny) = write(image::DynamicImage::new_luma16(1, 5), "h.png");
        let err = format!("{:#}", HeightMap::load(&tiny).unwrap_err());
        assert!(err.contains("1x5") && err.contains("2x2"), "{err}");
        let mut nan = image::Rgb32FImage::new(3, 3);
        nan.put_pixel(2, 1, image::Rgb([f32::NAN; 3]));
        let (_d, exr) = write(nan.into(), "h.exr");
        let err = format!("{:#}", HeightMap::load(&exr).unwrap_err());
        assert!(
            err.contains("h.exr") && err.contains("non-finite") && err.contains("column 2, row 1"),
            "{err}"
        );
        let mut colour = image::Rgb32FImage::new(3, 3);
        colour.put_pixel(0, 0, image::Rgb([1.0, 0.0, 0.0]));
        let (_d, exr) = write(colour.into(), "c.exr");
        assert!(format!("{:#}", HeightMap::load(&exr).unwrap_err()).contains("colour"));
    }

    #[test]
    fn float_exr_and_16_bit_tiff_load_as_values() {
        let mut img = image::Rgb32FImage::new(2, 2);
        img.put_pixel(1, 1, image::Rgb([-3.5; 3]));
        let (_d, exr) = write(img.into(), "h.exr");
        let h = HeightMap::load(&exr).unwrap();
        assert_eq!(
            h.values,
            vec![0.0, 0.0, 0.0, -3.5],
            "EXR heights are raw values"
        );
        let mut img = image::ImageBuffer::<image::Luma<u16>, _>::new(2, 2);
        img.put_pixel(0, 1, image::Luma([65535]));
        let (_d, tif) = write(img.into(), "h.tif");
        assert_eq!(
            HeightMap::load(&tif).unwrap().values,
            vec![0.0, 0.0, 1.0, 0.0]
        );
    }

    #[test]
    fn sampling_hits_nodes_and_interpolates_between() {
        let mut img = image::ImageBuffer::<image::Luma<u16>, _>::new(4, 4);
        img.put_pixel(1, 0, image::Luma([65535]));
        let (_d, path) = write(img.into(), "h.png");
        let h = HeightMap::load(&path).unwrap();
        let third = 1.0 / 3.0;
        for s in [Sampling::Bilinear, Sampling::Bicubic] {
            assert_eq!(
                h.sample(Vec2::new(third, 0.0), s),
                1.0,
                "{s:?} passes through nodes"
            );
            assert_eq!(h.sample(Vec2::new(1.0, 1.0), s), 0.0);
        }
        let mid = Vec2::new(0.5 * third, 0.0);
        assert!((h.sample_bilinear(mid) - 0.5).abs() < 1e-6);
        // Catmull-Rom between 0 and 1 with neighbours 0 and 0: 0.5625 at the midpoint.
        assert!((h.sample_bicubic(mid) - 0.5625).abs() < 1e-6);
        assert_eq!(
            h.sample_bilinear(Vec2::new(7.0, -3.0)),
            0.0,
            "clamped to the border"
        );
    }
}
