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
pub fn texture_requirements(
    scene: &Scene,
    frames: &[Frame],
    formula: Formula,
) -> Vec<Option<Requirement>> {
    (0..scene.textures.len())
        .map(|t| {
            let materials = scene.materials_using(t);
            // Indexed by the id target's value: object index + 1, 0 for background.
            let mut shows = vec![false; scene.objects.len() + 1];
            for (o, object) in scene.objects.iter().enumerate() {
                shows[o + 1] = materials.contains(&object.material);
            }
            let pixels = || {
                frames.iter().flat_map(|f| {
                    f.ids
                        .iter()
                        .zip(&f.uv_derivatives)
                        .filter(|(id, _)| shows.get(id[0] as usize).copied().unwrap_or(false))
                        .map(|(_, d)| d.map(f64::from))
                })
            };
            requirement(pixels, formula)
        })
        .collect()
}

fn requirement<I>(pixels: impl Fn() -> I, formula: Formula) -> Option<Requirement>
where
    I: Iterator<Item = [f64; 4]>,
{
    let count = pixels().count() as u64;
    if count == 0 {
        return None;
    }
    let finite = || pixels().filter(|d| d.iter().all(|v| v.is_finite()));
    let (width, height) = match formula {
        Formula::Paper => {
            let r = finite()
                .map(|[dudx, _, _, dvdy]| 1.0 / dudx.abs().max(dvdy.abs()))
                .fold(0.0, f64::max);
            (r, r)
        }
        Formula::Isotropic => {
            let axis = |a: usize, b: usize| {
                finite()
                    .map(|d| d[a].abs().max(d[b].abs()))
                    .filter(|&m| m > 0.0)
                    .map(|m| 1.0 / m)
                    .fold(0.0, f64::max)
            };
            let (aw, ah) = (axis(0, 2), axis(1, 3));
            let scale = finite()
                .map(|[dudx, dvdx, dudy, dvdy]| {
                    let x = (dudx * aw).hypot(dvdx * ah);
                    let y = (dudy * aw).hypot(dvdy * ah);
                    x.max(y)
                })
                .filter(|&rho| rho > 0.0)
                .map(|rho| 1.0 / rho)
                .fold(0.0, f64::max);
            (scale * aw, scale * ah)
        }
    };
    Some(Requirement {
        width,
        height,
        pixels: count,
    })
}
