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
//!
//! This runs per view, over every footprint of the view (direct, through glass, reflected); the
//! plan is the element-wise maximum over views ([`Requirement::max`]).

use crate::prepass::{Footprints, Source};
use crate::scene::{Formula, Scene};
use rayon::prelude::*;

/// The continuous requirement of one texture, before bias, rounding and clamping.
/// `f64::INFINITY` means "finer than anything" (the paper formula on a 90-degree rotated UV).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Requirement {
    /// Texels across u (`f64::INFINITY`: finer than anything).
    pub width: f64,
    /// Texels across v.
    pub height: f64,
    /// Footprints (pixels, and rays seen in mirrors) where a material using the texture shows.
    pub pixels: u64,
    /// Where the most demanding footprint was observed.
    pub source: Source,
}

impl Requirement {
    /// The element-wise maximum of two views' requirements; the source is the one of the
    /// larger (by area) requirement.
    pub fn max(a: Option<Self>, b: Option<Self>) -> Option<Self> {
        match (a, b) {
            (Some(a), Some(b)) => {
                let area = |r: &Self| r.width * r.height;
                let source = if area(&b) > area(&a) {
                    b.source
                } else {
                    a.source
                };
                Some(Self {
                    width: a.width.max(b.width),
                    height: a.height.max(b.height),
                    pixels: a.pixels + b.pixels,
                    source,
                })
            }
            (a, b) => a.or(b),
        }
    }
}

/// The larger of two `(value, source)` pairs; on a tie the earlier source (direct first), so
/// that the answer does not depend on the order of a parallel reduction.
fn larger(a: (f64, Source), b: (f64, Source)) -> (f64, Source) {
    if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// Per texture (scene order), its requirement over the footprints of one view and every
/// material slot it fills; `None` when no footprint shows it.
///
/// Two parallel passes over the pixels: the first gathers per-material statistics (pixel count
/// and per-axis requirement), from which each texture's aspect follows; the second finds, per
/// texture, the scale at which its most demanding pixel has `rho == 1`. Maxima are exact in any
/// order, so the result does not depend on scheduling.
pub fn texture_requirements(
    scene: &Scene,
    view: &[Footprints],
    formula: Formula,
) -> Vec<Option<Requirement>> {
    let pixels = VisiblePixels::new(view);
    let usages = Usages::of(scene);
    let per_usage = pixels.fold(
        || vec![UsageStats::default(); usages.list.len()],
        |acc, object, d, source| {
            for &u in usages.of_object(object) {
                acc[u].add(&usages.list[u].map(d), source);
            }
        },
        |mut a, b| {
            a.iter_mut().zip(b).for_each(|(x, y)| x.merge(&y));
            a
        },
    );
    let mut per_texture = vec![UsageStats::default(); scene.textures.len()];
    for (usage, stats) in usages.list.iter().zip(&per_usage) {
        per_texture[usage.texture].merge(stats);
    }
    let scale = match formula {
        Formula::Paper => Vec::new(),
        Formula::Isotropic => pixels.fold(
            || vec![(0.0f64, Source::Unseen); scene.textures.len()],
            |acc, object, d, source| {
                for &u in usages.of_object(object) {
                    let usage = &usages.list[u];
                    if let Some(d) = finite(&usage.map(d)) {
                        let t = usage.texture;
                        let rho = footprint_in_texels(d, per_texture[t].axis);
                        if rho > 0.0 {
                            acc[t] = larger(acc[t], (1.0 / rho, source));
                        }
                    }
                }
            },
            |a, b| a.into_iter().zip(b).map(|(x, y)| larger(x, y)).collect(),
        ),
    };
    per_texture
        .iter()
        .enumerate()
        .map(|(t, stats)| {
            (stats.count > 0).then(|| {
                let ([width, height], source) = match formula {
                    Formula::Paper => ([stats.paper.0; 2], stats.paper.1),
                    Formula::Isotropic => (stats.axis.map(|a| a * scale[t].0), scale[t].1),
                };
                Requirement {
                    width,
                    height,
                    pixels: stats.count,
                    // A texture seen only where it imposes nothing (zero footprint) still
                    // counts as seen where it was.
                    source: if source == Source::Unseen {
                        stats.first_source
                    } else {
                        source
                    },
                }
            })
        })
        .collect()
}

/// One way a texture is looked up on an object: through its material's slots, on the
/// material-transformed UVs the prepass measured, or (a terrain's normal map) on the object's
/// own UVs, whose derivatives are the measured ones mapped back through the inverse of the
/// material's linear UV transform (exact: the transform is affine).
#[derive(Debug, Clone, Copy)]
pub(super) struct Usage {
    pub(super) texture: usize,
    /// `[a, b, c, d]` of the row-major 2x2 map applied to `(du, dv)`; `None` is the identity.
    untransform: Option<[f32; 4]>,
}

impl Usage {
    /// The footprint's derivatives `[du/dx, dv/dx, du/dy, dv/dy]` in this usage's UVs.
    pub(super) fn map(&self, d: &[f32; 4]) -> [f32; 4] {
        match self.untransform {
            None => *d,
            Some([a, b, c, e]) => [
                a * d[0] + b * d[1],
                c * d[0] + e * d[1],
                a * d[2] + b * d[3],
                c * d[2] + e * d[3],
            ],
        }
    }
}

/// Every usage of every object, flat, with each object's list.
pub(super) struct Usages {
    list: Vec<Usage>,
    /// Per object (scene order), indices into `list`.
    by_object: Vec<Vec<usize>>,
}

impl Usages {
    pub(super) fn of(scene: &Scene) -> Self {
        let mut list = Vec::new();
        let by_object = scene
            .objects
            .iter()
            .map(|object| {
                let material = &scene.materials[object.material];
                let mut textures: Vec<usize> = material.slots.values().copied().collect();
                textures.sort_unstable();
                textures.dedup();
                let mut mine: Vec<Usage> = textures
                    .into_iter()
                    .map(|texture| Usage {
                        texture,
                        untransform: None,
                    })
                    .collect();
                if let Some(texture) = object.normal_map {
                    let inverse = material.uv_transform.linear().inverse();
                    mine.push(Usage {
                        texture,
                        untransform: Some(inverse.transpose().to_cols_array()),
                    });
                }
                mine.into_iter()
                    .map(|u| {
                        list.push(u);
                        list.len() - 1
                    })
                    .collect()
            })
            .collect();
        Self { list, by_object }
    }

    pub(super) fn of_object(&self, object: usize) -> &[usize] {
        self.by_object.get(object).map_or(&[], Vec::as_slice)
    }

    pub(super) fn usage(&self, index: usize) -> &Usage {
        &self.list[index]
    }
}

/// `rho` of a pixel for a texture of size `size`: its footprint in texels along the longer of
/// the two screen axes (squared lengths in f64 cannot overflow on f32 derivatives).
pub(super) fn footprint_in_texels([dudx, dvdx, dudy, dvdy]: [f64; 4], [w, h]: [f64; 2]) -> f64 {
    let x = (dudx * w).powi(2) + (dvdx * h).powi(2);
    let y = (dudy * w).powi(2) + (dvdy * h).powi(2);
    x.max(y).sqrt()
}

pub(super) fn finite(d: &[f32; 4]) -> Option<[f64; 4]> {
    d.iter().all(|v| v.is_finite()).then(|| d.map(f64::from))
}

/// What the first pass keeps per usage (and, merged, per texture).
#[derive(Debug, Clone, Copy)]
struct UsageStats {
    count: u64,
    /// The earliest source with any footprint.
    first_source: Source,
    /// Per-axis requirement `max 1 / max(|du/dx|, |du/dy|)`, likewise for v.
    axis: [f64; 2],
    /// The paper's `max 1 / max(|du/dx|, |dv/dy|)` (infinite where both vanish), and its source.
    paper: (f64, Source),
}

impl Default for UsageStats {
    fn default() -> Self {
        Self {
            count: 0,
            first_source: Source::Unseen,
            axis: [0.0; 2],
            paper: (0.0, Source::Unseen),
        }
    }
}

impl UsageStats {
    fn add(&mut self, d: &[f32; 4], source: Source) {
        self.count += 1;
        self.first_source = self.first_source.min(source);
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
        self.paper = larger(self.paper, (1.0 / dudx.abs().max(dvdy.abs()), source));
    }

    fn merge(&mut self, other: &Self) {
        self.count += other.count;
        self.first_source = self.first_source.min(other.first_source);
        self.axis = [0, 1].map(|k| self.axis[k].max(other.axis[k]));
        self.paper = larger(self.paper, other.paper);
    }
}

/// The footprints of one view that show an object.
struct VisiblePixels<'a> {
    view: &'a [Footprints],
}

/// Footprints per parallel work item.
const CHUNK: usize = 1 << 14;

impl<'a> VisiblePixels<'a> {
    fn new(view: &'a [Footprints]) -> Self {
        Self { view }
    }

    /// Folds `step(acc, object, derivatives, source)` over every footprint that shows an
    /// object's surface (scene order; not a shadow caster's or hidden ground's, whose texture
    /// no pixel shows), in parallel chunks.
    fn fold<A: Send>(
        &self,
        init: impl Fn() -> A + Sync + Send,
        step: impl Fn(&mut A, usize, &[f32; 4], Source) + Sync + Send,
        merge: impl Fn(A, A) -> A + Sync + Send,
    ) -> A {
        self.view
            .par_iter()
            .filter(|f| f.source.shows_surface())
            .flat_map(|f| {
                f.ids
                    .par_chunks(CHUNK)
                    .zip(f.uv_derivatives.par_chunks(CHUNK))
                    .map(move |chunk| (chunk, f.source))
            })
            .fold(&init, |mut acc, ((ids, derivatives), source)| {
                for (id, d) in ids.iter().zip(derivatives) {
                    // The id target holds object index + 1, 0 for background.
                    if let Some(object) = (id[0] as usize).checked_sub(1) {
                        step(&mut acc, object, d, source);
                    }
                }
                acc
            })
            .reduce(&init, &merge)
    }
}
