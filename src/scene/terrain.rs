//! Height-mapped terrain: the height map and the proxy grid the prepass draws.

use super::TriMesh;
use anyhow::{bail, Context, Result};
use glam::{Mat4, Vec2, Vec3};
use std::path::{Path, PathBuf};

/// A grayscale height map, normalized to [0, 1], row 0 at v = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub values: Vec<f32>,
}

impl HeightMap {
    /// Loads an 8- or 16-bit grayscale PNG. Colour images are refused: a height map has one
    /// channel, and silently averaging RGB would invent a surface nobody drew.
    pub fn load_png(path: &Path) -> Result<Self> {
        let img = image::open(path)
            .with_context(|| format!("cannot read height map {}", path.display()))?;
        let (width, height) = (img.width(), img.height());
        if width < 2 || height < 2 {
            bail!(
                "height map {} is {width}x{height}: it needs at least 2x2 samples",
                path.display()
            );
        }
        let values = match img {
            image::DynamicImage::ImageLuma8(buf) => {
                buf.into_raw().iter().map(|&v| v as f32 / 255.0).collect()
            }
            image::DynamicImage::ImageLuma16(buf) => {
                buf.into_raw().iter().map(|&v| v as f32 / 65535.0).collect()
            }
            other => bail!(
                "height map {} is {:?}, not 8- or 16-bit grayscale",
                path.display(),
                other.color()
            ),
        };
        Ok(Self {
            path: path.to_path_buf(),
            width,
            height,
            values,
        })
    }

    /// Bilinear sample at (u, v) in [0, 1]^2, texel centres at the grid nodes (u = 0 is the first
    /// column, u = 1 the last), clamped at the border.
    pub fn sample_bilinear(&self, uv: Vec2) -> f32 {
        let x = uv.x.clamp(0.0, 1.0) * (self.width - 1) as f32;
        let y = uv.y.clamp(0.0, 1.0) * (self.height - 1) as f32;
        let (x0, y0) = (x.floor() as u32, y.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let at = |x: u32, y: u32| self.values[(y * self.width + x) as usize];
        let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
        let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// A terrain object: height map, extent, and the region grid whose cells get their own levels.
#[derive(Debug, Clone)]
pub struct Terrain {
    pub heightmap: HeightMap,
    pub size: Vec2,
    pub height_scale: f32,
    pub height_offset: f32,
    pub regions: [u32; 2],
    pub transform: Mat4,
}

/// The densest proxy grid the prepass draws for a terrain, per axis. The prepass measures
/// screen-space derivatives, which a proxy at a few hundred cells already resolves; drawing a
/// 4k height map at full density would cost the prepass its cheapness.
pub const MAX_PROXY_CELLS: u32 = 256;

impl Terrain {
    /// Region index (row-major, x fastest) of the point at (u, v).
    pub fn region_of(&self, uv: Vec2) -> u32 {
        let rx = ((uv.x * self.regions[0] as f32) as u32).min(self.regions[0] - 1);
        let rz = ((uv.y * self.regions[1] as f32) as u32).min(self.regions[1] - 1);
        rz * self.regions[0] + rx
    }

    /// World position of the displaced surface at (u, v).
    pub fn position(&self, uv: Vec2) -> Vec3 {
        let h = self.height_offset + self.heightmap.sample_bilinear(uv) * self.height_scale;
        let local = Vec3::new((uv.x - 0.5) * self.size.x, h, (uv.y - 0.5) * self.size.y);
        self.transform.transform_point3(local)
    }

    /// A displaced grid at the height map's resolution (capped by [`MAX_PROXY_CELLS`]), UVs over
    /// [0, 1]^2, with the region of each triangle (by its centroid).
    pub fn proxy_mesh(&self) -> (TriMesh, Vec<u32>) {
        let cells_x = (self.heightmap.width - 1).clamp(1, MAX_PROXY_CELLS);
        let cells_z = (self.heightmap.height - 1).clamp(1, MAX_PROXY_CELLS);
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        for j in 0..=cells_z {
            for i in 0..=cells_x {
                let uv = Vec2::new(i as f32 / cells_x as f32, j as f32 / cells_z as f32);
                positions.push(self.position(uv));
                uvs.push(uv);
            }
        }
        let mut triangles = Vec::new();
        let mut regions = Vec::new();
        let node = |i: u32, j: u32| j * (cells_x + 1) + i;
        for j in 0..cells_z {
            for i in 0..cells_x {
                let centre = Vec2::new(
                    (i as f32 + 0.5) / cells_x as f32,
                    (j as f32 + 0.5) / cells_z as f32,
                );
                let region = self.region_of(centre);
                triangles.push([node(i, j), node(i, j + 1), node(i + 1, j)]);
                triangles.push([node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)]);
                regions.extend([region, region]);
            }
        }
        let mesh = TriMesh {
            positions,
            uvs: Some(uvs),
            triangles,
        };
        (mesh, regions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_png(img: image::DynamicImage) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("h.png");
        img.save(&path).unwrap();
        (dir, path)
    }

    #[test]
    fn colour_and_tiny_height_maps_are_refused() {
        let (_d, rgb) = write_png(image::DynamicImage::new_rgb8(4, 4));
        let err = format!("{:#}", HeightMap::load_png(&rgb).unwrap_err());
        assert!(
            err.contains("h.png") && err.contains("not 8- or 16-bit grayscale"),
            "{err}"
        );
        let (_d, tiny) = write_png(image::DynamicImage::new_luma16(1, 5));
        let err = format!("{:#}", HeightMap::load_png(&tiny).unwrap_err());
        assert!(err.contains("1x5") && err.contains("2x2"), "{err}");
    }

    #[test]
    fn bilinear_sampling_hits_nodes_and_interpolates_between() {
        let mut img = image::ImageBuffer::<image::Luma<u16>, _>::new(2, 2);
        img.put_pixel(1, 0, image::Luma([65535]));
        let (_d, path) = write_png(img.into());
        let h = HeightMap::load_png(&path).unwrap();
        assert_eq!(h.sample_bilinear(Vec2::new(0.0, 0.0)), 0.0);
        assert_eq!(h.sample_bilinear(Vec2::new(1.0, 0.0)), 1.0);
        assert!((h.sample_bilinear(Vec2::new(0.5, 0.5)) - 0.25).abs() < 1e-6);
        assert_eq!(
            h.sample_bilinear(Vec2::new(7.0, -3.0)),
            1.0,
            "clamped to the border"
        );
    }
}
