//! Per-texture resolution requirement: the paper's eq. 1-6, made isotropic and per axis.
//!
//! For a pixel with UV Jacobian (per rendered pixel) `J = [[du/dx, du/dy], [dv/dx, dv/dy]]`, a
//! `W x H` texture is sampled with the Vulkan/OpenGL isotropic scale factor
//! `rho = max(|(du/dx W, dv/dx H)|, |(du/dy W, dv/dy H)|)`, the pixel footprint in texels. A plan
//! with `rho >= 1` at every pixel never magnifies (every pixel has at least a texel of detail),
//! and one with `rho == 1` at some pixel wastes nothing there. lodplan picks the aspect from the
//! per-axis requirements (`W_axis = max 1 / max(|du/dx|, |du/dy|)`, likewise for v), then scales
//! it so that the most demanding pixel has `rho` exactly 1. For a square, unrotated mapping this
//! is eq. 6; rotated UVs give the same size as unrotated ones; stretched UVs give a stretched
//! texture (the paper's Fig. 4).
//!
//! Pixels whose footprint is exactly zero along an axis (degenerate UVs: the triangle samples
//! one texel, or one line of texels) impose nothing on that axis. Non-finite derivatives (helper
//! pixels extrapolated past the horizon) are skipped.

use crate::prepass::Frame;
use crate::scene::{Formula, Scene};
use rayon::prelude::*;

/// The continuous requirement of one texture, before bias, rounding and clamping.
/// `f64::INFINITY` means "finer than anything" (the paper formula on a 90-degree rotated UV).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Requirement {
    pub width: f64,
    pub height: f64,
    /// Pixels (over all views) where a material using the texture is visible.
    pub pixels: u64,
}

/// Per texture (scene order), its requirement over every frame and every material slot it
/// fills; `None` when no pixel shows it.
///
/// Two parallel passes over the pixels: the first gathers per-material statistics (pixel count
/// and per-axis requirement), from which each texture's aspect follows; the second finds, per
/// texture, the scale at which its most demanding pixel has `rho == 1`. Maxima are exact in any
/// order, so the result does not depend on scheduling.
pub fn texture_requirements(
    scene: &Scene,
    frames: &[Frame],
    formula: Formula,
) -> Vec<Option<Requirement>> {
    let pixels = VisiblePixels::new(scene, frames);
    let textures_of: Vec<Vec<usize>> = scene
        .materials
        .iter()
        .map(|m| {
            let mut t: Vec<usize> = m.slots.values().copied().collect();
            t.sort_unstable();
            t.dedup();
            t
        })
        .collect();
    let materials = pixels.fold(
        || vec![MaterialStats::default(); scene.materials.len()],
        |acc, m, d| acc[m].add(d),
        |mut a, b| {
            a.iter_mut().zip(b).for_each(|(x, y)| x.merge(&y));
            a
        },
    );
    let mut per_texture = vec![MaterialStats::default(); scene.textures.len()];
    for (m, stats) in materials.iter().enumerate() {
        for &t in &textures_of[m] {
            per_texture[t].merge(stats);
        }
    }
    let scale = match formula {
        Formula::Paper => Vec::new(),
        Formula::Isotropic => pixels.fold(
            || vec![0.0f64; scene.textures.len()],
            |acc, m, d| {
                if let Some(d) = finite(d) {
                    for &t in &textures_of[m] {
                        let rho = footprint_in_texels(d, per_texture[t].axis);
                        if rho > 0.0 {
                            acc[t] = acc[t].max(1.0 / rho);
                        }
                    }
                }
            },
            |a, b| a.into_iter().zip(b).map(|(x, y)| x.max(y)).collect(),
        ),
    };
    per_texture
        .iter()
        .enumerate()
        .map(|(t, stats)| {
            (stats.count > 0).then(|| {
                let [width, height] = match formula {
                    Formula::Paper => [stats.paper; 2],
                    Formula::Isotropic => stats.axis.map(|a| a * scale[t]),
                };
                Requirement {
                    width,
                    height,
                    pixels: stats.count,
                }
            })
        })
        .collect()
}

/// `rho` of a pixel for a texture of size `size`: its footprint in texels along the longer of
/// the two screen axes (squared lengths in f64 cannot overflow on f32 derivatives).
fn footprint_in_texels([dudx, dvdx, dudy, dvdy]: [f64; 4], [w, h]: [f64; 2]) -> f64 {
    let x = (dudx * w).powi(2) + (dvdx * h).powi(2);
    let y = (dudy * w).powi(2) + (dvdy * h).powi(2);
    x.max(y).sqrt()
}

fn finite(d: &[f32; 4]) -> Option<[f64; 4]> {
    d.iter().all(|v| v.is_finite()).then(|| d.map(f64::from))
}

/// What the first pass keeps per material (and, merged, per texture).
#[derive(Debug, Clone, Copy, Default)]
struct MaterialStats {
    count: u64,
    /// Per-axis requirement `max 1 / max(|du/dx|, |du/dy|)`, likewise for v.
    axis: [f64; 2],
    /// The paper's `max 1 / max(|du/dx|, |dv/dy|)` (infinite where both vanish).
    paper: f64,
}

impl MaterialStats {
    fn add(&mut self, d: &[f32; 4]) {
        self.count += 1;
        let Some([dudx, dvdx, dudy, dvdy]) = finite(d) else {
            return;
        };
        for (axis, m) in self
            .axis
            .iter_mut()
            .zip([dudx.abs().max(dudy.abs()), dvdx.abs().max(dvdy.abs())])
        {
            if m > 0.0 {
                *axis = axis.max(1.0 / m);
            }
        }
        self.paper = self.paper.max(1.0 / dudx.abs().max(dvdy.abs()));
    }

    fn merge(&mut self, other: &Self) {
        self.count += other.count;
        self.axis = [0, 1].map(|k| self.axis[k].max(other.axis[k]));
        self.paper = self.paper.max(other.paper);
    }
}

/// The pixels of all frames that show an object, with that object's material.
struct VisiblePixels<'a> {
    frames: &'a [Frame],
    /// Indexed by the id target's value: object index + 1, 0 for background.
    material_of: Vec<Option<usize>>,
}

/// Pixels per parallel work item.
const CHUNK: usize = 1 << 14;

impl<'a> VisiblePixels<'a> {
    fn new(scene: &Scene, frames: &'a [Frame]) -> Self {
        let material_of = std::iter::once(None)
            .chain(scene.objects.iter().map(|o| Some(o.material)))
            .collect();
        Self {
            frames,
            material_of,
        }
    }

    /// Folds `step(acc, material, derivatives)` over every visible pixel, in parallel chunks.
    fn fold<A: Send>(
        &self,
        init: impl Fn() -> A + Sync + Send,
        step: impl Fn(&mut A, usize, &[f32; 4]) + Sync + Send,
        merge: impl Fn(A, A) -> A + Sync + Send,
    ) -> A {
        self.frames
            .par_iter()
            .flat_map(|f| {
                f.ids
                    .par_chunks(CHUNK)
                    .zip(f.uv_derivatives.par_chunks(CHUNK))
            })
            .fold(&init, |mut acc, (ids, derivatives)| {
                for (id, d) in ids.iter().zip(derivatives) {
                    if let Some(&Some(m)) = self.material_of.get(id[0] as usize) {
                        step(&mut acc, m, d);
                    }
                }
                acc
            })
            .reduce(&init, &merge)
    }
}
