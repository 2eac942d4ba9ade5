//! The evaluation renderer: a deterministic ray tracer that turns a scene and a set of baked
//! textures into the 8-bit sRGB image the metrics compare.
//!
//! One primary ray per pixel centre (or a regular grid of them, [`Sampling::rays`] per axis);
//! Lambert shading under the scene's sun (with a shadow ray) plus a uniform sky ambient;
//! textures sampled trilinearly at the level a GPU selects from the camera ray's differentials
//! (the longer texel-space derivative; a ray cone after a mirror), which is what a rasterizer's
//! or a ray-differential renderer's filtering does with a texture of a given size, so a texture
//! baked smaller than needed shows as blur and one baked larger changes nothing; or, without mips
//! ([`Sampling::mips`] false), bilinearly on level 0 as Cycles samples every texture, the rays
//! alone integrating the pixel. Reflective materials
//! get one mirror bounce per level of `MAX_DEPTH`, transparent ones alpha-blend what lies behind.
//! A terrain with a normal map is shaded with the map's world-space normals instead of its
//! vertex normals (bump maps then perturb those).
//! No random numbers anywhere: the same inputs give the same image, bit for bit.

use super::differentials::{gpu_level, uv_jacobian, Differentials};
use super::mip::MipTexture;
use crate::scene::{Camera, Resolution, Scene, TextureUsage};
use crate::texture::linear_to_srgb;
use crate::trace::{SceneGeometry, TriangleShading};
use glam::{Mat2, Vec2, Vec3};
use image::RgbImage;
use rayon::prelude::*;

/// Albedo of materials without a diffuse texture.
pub const DEFAULT_ALBEDO: Vec3 = Vec3::splat(0.6);
/// Opacity of transparent materials without an opacity texture.
pub const DEFAULT_OPACITY: f32 = 0.35;
/// Reflectance of a mirror of zero roughness; roughness r scales it by `1 - r / 2`.
pub const MIRROR_REFLECTANCE: f32 = 0.9;
/// World height of a bump map's full range (0 to 1).
pub const BUMP_HEIGHT: f32 = 0.25;
/// Mirror bounces plus transparent layers a primary ray may take.
pub const MAX_DEPTH: u32 = 4;

/// A level of detail below every level, whatever shift a normal map adds: the lookup clamps to
/// level 0 (an infinite one would read as "no footprint" and take the coarsest level).
const LEVEL_ZERO: f32 = -1.0e30;

/// The fixed tone map: exposure 1 with an exponential shoulder, then sRGB, rounded to 8 bits.
pub fn tone_map(c: Vec3) -> [u8; 3] {
    c.to_array()
        .map(|x| (linear_to_srgb(1.0 - (-x.max(0.0)).exp()) * 255.0).round() as u8)
}

/// How a render integrates each pixel: the evaluation filter, which decides what a texture's
/// size is worth (a plan is right for one renderer family, [`crate::scene::RenderTarget`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    /// Rays per pixel per axis, on a regular grid, averaged before the tone map (a box pixel
    /// filter). At least 1.
    pub rays: u32,
    /// Each ray's lookups filtered over the mip chain at its cone's level (a rasterizer's
    /// trilinear filter at one ray); without, bilinear on level 0 whatever the footprint
    /// (Cycles, which keeps no mips), so only the rays filter.
    pub mips: bool,
}

impl Sampling {
    /// One ray per pixel through the mips: the rasterizer's view, lodplan's default referee.
    pub const MIP_FILTERED: Self = Self {
        rays: 1,
        mips: true,
    };
}

/// Which texture of a material feeds which shading input.
#[derive(Debug, Clone, Copy, Default)]
struct MaterialTextures {
    diffuse: Option<usize>,
    bump: Option<usize>,
    roughness: Option<usize>,
    opacity: Option<usize>,
}

/// The evaluation renderer: a scene's geometry and `N` sets of its baked textures, ready to
/// render. The sets are drawn in one pass: rays, hits and shadow rays follow the geometry alone
/// (a mirror reflects about its interpolated normal; a set whose normal map turns it gets its
/// own reflected ray), so each is traced once and every set shades it, which draws each set's
/// image bit for bit as a pass of its own does. `compare` draws every plan with its own
/// textures and with the reference's.
pub struct Renderer<'a, const N: usize = 1> {
    scene: &'a Scene,
    geometry: &'a SceneGeometry,
    textures: [&'a [MipTexture]; N],
    materials: Vec<MaterialTextures>,
    /// Per object, its terrain normal map and the way back from material UVs to its own.
    normal_maps: Vec<Option<ObjectNormalMap>>,
}

/// A terrain's normal map (world-space normals on the terrain's own UVs), with the inverse of
/// the material's UV transform that the hit's UVs went through.
#[derive(Debug, Clone, Copy)]
struct ObjectNormalMap {
    texture: usize,
    inverse: glam::Mat2,
    offset: Vec2,
    /// `-0.5 log2 |det|` of the UV transform: the ray-cone LOD shift from material UVs to the
    /// terrain's own.
    lod_shift: f32,
}

/// A ray with its cone (width at the origin and spread angle per unit distance) and, for camera
/// rays and what transparent layers pass on, its differentials, which pick texture levels where
/// present; the cone picks them after a mirror.
#[derive(Debug, Clone, Copy)]
struct ConeRay {
    origin: Vec3,
    direction: Vec3,
    width: f32,
    spread: f32,
    differentials: Option<Differentials>,
}

impl<'a> Renderer<'a> {
    /// `textures` is indexed like `scene.textures` (reference or baked sizes).
    pub fn new(scene: &'a Scene, geometry: &'a SceneGeometry, textures: &'a [MipTexture]) -> Self {
        Renderer::with_sets(scene, geometry, [textures])
    }

    /// The image of `camera` ([`Renderer::render_sets`]).
    pub fn render(&self, camera: &Camera, resolution: Resolution, sampling: Sampling) -> RgbImage {
        let [image] = self.render_sets(camera, resolution, sampling);
        image
    }
}

impl<'a, const N: usize> Renderer<'a, N> {
    /// Each of `textures` is indexed like `scene.textures` (reference or baked sizes).
    pub fn with_sets(
        scene: &'a Scene,
        geometry: &'a SceneGeometry,
        textures: [&'a [MipTexture]; N],
    ) -> Self {
        for set in textures {
            assert_eq!(set.len(), scene.textures.len());
        }
        let materials = scene
            .materials
            .iter()
            .map(|m| {
                let mut slots = MaterialTextures::default();
                for &t in m.slots.values() {
                    let slot = match scene.textures[t].usage {
                        TextureUsage::Diffuse => &mut slots.diffuse,
                        TextureUsage::Bump => &mut slots.bump,
                        TextureUsage::Roughness => &mut slots.roughness,
                        TextureUsage::Opacity => &mut slots.opacity,
                        _ => continue,
                    };
                    slot.get_or_insert(t);
                }
                slots
            })
            .collect();
        let normal_maps = scene
            .objects
            .iter()
            .map(|object| {
                let t = scene.materials[object.material].uv_transform;
                let linear = t.linear();
                object.normal_map.map(|texture| ObjectNormalMap {
                    texture,
                    inverse: linear.inverse(),
                    offset: Vec2::from(t.offset),
                    lod_shift: -0.5 * linear.determinant().abs().log2(),
                })
            })
            .collect();
        Self {
            scene,
            geometry,
            textures,
            materials,
            normal_maps,
        }
    }

    /// Renders `camera` at `resolution` with each texture set, rows in parallel, with
    /// `sampling.rays` squared rays per pixel on a regular grid, each with its own cone (the
    /// pixel's over `rays`), their radiance averaged before the tone map: a box pixel filter. At
    /// one ray through the mips the cone's filter alone integrates the pixel, as a rasterizer
    /// does; with more rays they integrate it and the mips only filter within a ray's share;
    /// without mips every lookup is level 0, as in Cycles. Fixed grid and summation order: no
    /// randomness.
    pub fn render_sets(
        &self,
        camera: &Camera,
        resolution: Resolution,
        sampling: Sampling,
    ) -> [RgbImage; N] {
        let Resolution { width, height } = resolution;
        let n = sampling.rays.max(1);
        let forward = (camera.target - camera.eye).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        let tan_half = (camera.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        // Angle one ray's share of a pixel subtends at the centre: the cone's spread.
        let spread = 2.0 * tan_half / (height * n) as f32;
        // The image plane's steps per ray's share of a pixel: the differentials' seeds.
        let step_x = right * (2.0 * tan_half * aspect / (width * n) as f32);
        let step_y = up * (-2.0 * tan_half / (height * n) as f32);
        // Each row holds the sets' rows one after the other.
        let row_bytes = width as usize * 3;
        let mut rows = vec![0u8; N * row_bytes * height as usize];
        rows.par_chunks_mut(N * row_bytes)
            .enumerate()
            .for_each(|(y, row)| {
                for x in 0..width as usize {
                    let mut sum = [Vec3::ZERO; N];
                    for (i, j) in (0..n).flat_map(|j| (0..n).map(move |i| (i, j))) {
                        let fx = x as f32 + (i as f32 + 0.5) / n as f32;
                        let fy = y as f32 + (j as f32 + 0.5) / n as f32;
                        let sx = (2.0 * fx / width as f32 - 1.0) * tan_half * aspect;
                        let sy = (1.0 - 2.0 * fy / height as f32) * tan_half;
                        let through = forward + right * sx + up * sy;
                        // The cone through an off-centre pixel spreads by the same solid angle
                        // per distance along the ray to first order; the cos^2 factor is dropped.
                        let ray = ConeRay {
                            origin: camera.eye,
                            direction: through.normalize(),
                            width: 0.0,
                            spread,
                            differentials: Some(Differentials::camera(through, step_x, step_y)),
                        };
                        let radiance = self.radiance(ray, camera.near, 0, sampling.mips);
                        for (sum, radiance) in sum.iter_mut().zip(radiance) {
                            *sum += radiance;
                        }
                    }
                    for (set, sum) in sum.into_iter().enumerate() {
                        let at = set * row_bytes + x * 3;
                        row[at..at + 3].copy_from_slice(&tone_map(sum / (n * n) as f32));
                    }
                }
            });
        std::array::from_fn(|set| {
            let pixels = (rows.chunks_exact(N * row_bytes))
                .flat_map(|row| &row[set * row_bytes..(set + 1) * row_bytes])
                .copied()
                .collect();
            RgbImage::from_raw(width, height, pixels).expect("width x height pixels")
        })
    }

    /// The radiance along `ray` with each texture set: one trace, shaded by every set.
    fn radiance(&self, ray: ConeRay, t_min: f32, depth: u32, mips: bool) -> [Vec3; N] {
        let Some(hit) = self.geometry.intersect(ray.origin, ray.direction, t_min) else {
            return [self.scene.lights.sky(ray.direction); N];
        };
        let shading = self.geometry.shading(hit.triangle);
        let object = &self.scene.objects[shading.object as usize];
        let material = &self.scene.materials[object.material];
        let slots = self.materials[object.material];
        let position = ray.origin + ray.direction * hit.t;
        // Two-sided: shade the side the ray arrives on.
        let facing = if shading.normal.dot(ray.direction) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let geometric_normal = shading.normal * facing;
        let cosine = shading.normal.dot(ray.direction).abs().max(1e-4);
        // A cone that a concave mirror focused has passed its apex: its size is |width|.
        let width = (ray.width + hit.t * ray.spread).abs();
        let uv = hit.interpolate(shading.uvs);
        let footprint = ray
            .differentials
            .map(|d| d.at_hit(ray.direction, hit.t, shading.normal));
        // The level of a lookup on `t` through UVs `own` = `own_of_uv * uv + c`, whose cone
        // shift is `cone_shift`: the GPU's from the differentials, else the ray cone's.
        let level = |t: &MipTexture, own_of_uv: Mat2, cone_shift: f32| {
            if !mips {
                return LEVEL_ZERO;
            }
            match footprint {
                Some(hit) => {
                    let jacobian = own_of_uv * uv_jacobian(hit, shading.grad_u, shading.grad_v);
                    gpu_level(jacobian, t.width(), t.height()).max(LEVEL_ZERO)
                }
                None => {
                    shading.lod_bias
                        + cone_shift
                        + 0.5 * (t.width() as f32 * t.height() as f32).log2()
                        + (width / cosine).log2()
                }
            }
        };
        let lod_of = |t: &MipTexture| level(t, Mat2::IDENTITY, 0.0);
        let sample = |set: usize, index: Option<usize>| {
            index.map(|i| {
                let t = &self.textures[set][i];
                t.sample(uv, lod_of(t))
            })
        };
        let offset = geometric_normal * (1e-4 * (1.0 + position.abs().max_element()));
        // The shadow ray, traced when a set's normal first faces the sun, then known to all.
        let mut shadowed = None;
        let mut colours = [Vec3::ZERO; N];
        // Mirrors reflect about the interpolated normal, as the prepass traces them: a curved
        // mirror's facets do not show.
        let mut smooth_normals = [Vec3::ZERO; N];
        for (set, textures) in self.textures.iter().enumerate() {
            let albedo = sample(set, slots.diffuse).unwrap_or(DEFAULT_ALBEDO);
            let mut normal = (hit.interpolate(shading.corner_normals) * facing).normalize_or_zero();
            if let Some(map) = &self.normal_maps[shading.object as usize] {
                // A world-space normal map replaces the interpolated normal: the surface's own
                // normals, whatever the mesh's level.
                let t = &textures[map.texture];
                let own_uv = map.inverse * (uv - map.offset);
                let encoded = t.sample(own_uv, level(t, map.inverse, map.lod_shift));
                let mapped = (encoded * 2.0 - 1.0).normalize_or_zero() * facing;
                if mapped.is_finite() && mapped != Vec3::ZERO {
                    normal = mapped;
                }
            }
            if normal == Vec3::ZERO {
                normal = geometric_normal;
            }
            smooth_normals[set] = normal;
            if let Some(b) = slots.bump {
                normal = Self::bumped(normal, &shading, uv, &textures[b], lod_of(&textures[b]));
            }
            colours[set] = self.direct(position + offset, normal, albedo, &mut shadowed);
        }
        let next = |origin: Vec3, direction: Vec3| ConeRay {
            origin,
            direction,
            width,
            spread: ray.spread,
            differentials: None,
        };
        if material.reflective && depth < MAX_DEPTH {
            // The last reflected ray traced and its radiance with every set.
            let mut traced: Option<(Vec3, [Vec3; N])> = None;
            for (set, colour) in colours.iter_mut().enumerate() {
                let roughness = sample(set, slots.roughness).map_or(0.0, |r| r.x);
                let reflectance = MIRROR_REFLECTANCE * (1.0 - 0.5 * roughness);
                let smooth_normal = smooth_normals[set];
                let mirrored =
                    ray.direction - 2.0 * ray.direction.dot(smooth_normal) * smooth_normal;
                let reflected = match traced {
                    Some((direction, radiance)) if direction == mirrored => radiance,
                    _ => {
                        // Across the footprint the normal turns by curvature x width (geometric
                        // mean of the w / cos and w extents, which the mirror turns by 2 / cos
                        // and 2 cos: the angle cancels), and the reflection by twice that: the
                        // ray-cone rule for curved reflectors.
                        let cone = ConeRay {
                            spread: ray.spread + 2.0 * shading.curvature * facing * width,
                            ..next(position + offset, mirrored)
                        };
                        let radiance = self.radiance(cone, 0.0, depth + 1, mips);
                        traced = Some((mirrored, radiance));
                        radiance
                    }
                };
                *colour = colour.lerp(reflected[set], reflectance);
            }
        }
        if material.transparent && depth < MAX_DEPTH {
            let through = ConeRay {
                differentials: ray
                    .differentials
                    .zip(footprint)
                    .map(|(d, f)| d.passed_through(f)),
                ..next(position - offset, ray.direction)
            };
            let behind = self.radiance(through, 0.0, depth + 1, mips);
            for (set, colour) in colours.iter_mut().enumerate() {
                let opacity = sample(set, slots.opacity).map_or(DEFAULT_OPACITY, |o| o.x);
                *colour = behind[set].lerp(*colour, opacity);
            }
        }
        colours
    }

    /// Lambert under the sun (shadowed) and the ambient sky. `shadowed` is whether the sun is
    /// hidden from `origin`, traced when first asked.
    fn direct(
        &self,
        origin: Vec3,
        normal: Vec3,
        albedo: Vec3,
        shadowed: &mut Option<bool>,
    ) -> Vec3 {
        let lights = &self.scene.lights;
        let l = lights.sun_direction;
        let cos = normal.dot(l);
        let mut hidden = || *shadowed.get_or_insert_with(|| self.geometry.occluded(origin, l, 0.0));
        let sun = if cos > 0.0 && lights.has_sun() && !hidden() {
            lights.sun * cos
        } else {
            Vec3::ZERO
        };
        albedo * (sun + lights.ambient)
    }

    /// The normal of the surface displaced by `BUMP_HEIGHT * h(u, v)`, to first order:
    /// `n - BUMP_HEIGHT * (h_u grad u + h_v grad v)`, with h's derivatives by central differences
    /// one texel apart on the level being sampled.
    fn bumped(
        normal: Vec3,
        shading: &TriangleShading,
        uv: Vec2,
        bump: &MipTexture,
        lod: f32,
    ) -> Vec3 {
        let step = bump.texel_step(lod);
        let h = |d: Vec2| bump.sample(uv + d, lod).x;
        let h_u = (h(Vec2::new(step.x, 0.0)) - h(Vec2::new(-step.x, 0.0))) / (2.0 * step.x);
        let h_v = (h(Vec2::new(0.0, step.y)) - h(Vec2::new(0.0, -step.y))) / (2.0 * step.y);
        let perturbed = normal - BUMP_HEIGHT * (h_u * shading.grad_u + h_v * shading.grad_v);
        let n = perturbed.normalize_or_zero();
        if n.is_finite() && n != Vec3::ZERO {
            n
        } else {
            normal
        }
    }
}
