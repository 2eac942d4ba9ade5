//! Footprints: what every planning decision is made from. One footprint is one observation of a
//! surface point: which object and region, the screen-space derivatives of its UV and the world
//! length one rendered pixel spans there. Raster pixels are footprints; so are the hit points of
//! rays traced through mirrors, so that both feed the same per-texture and per-region maxima.

use super::Frame;
use serde::{Deserialize, Serialize};

/// Where the footprint that decided something was observed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
/// Where a footprint was observed.
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// Seen by a camera, with nothing transparent in front.
    Direct,
    /// Seen by a camera through a transparent surface.
    Transparent,
    /// Seen in a mirror: traced, or given by a reflection heuristic.
    Reflection,
    /// Casts the sun's shadow onto something a camera sees: its silhouette moves that shadow.
    /// Plans subdivision only (a shadow shows no texture).
    Shadow,
    /// A terrain's outline against the sky or farther ground: its position error moves an edge
    /// of full contrast. Plans subdivision only.
    Silhouette,
    /// Terrain in the view that nearer ground covers: planned as if seen, because a coarser
    /// mesh would rise into view. Plans subdivision only.
    Hidden,
    /// Not seen at all (only plans report this; no footprint has it).
    #[default]
    Unseen,
}

impl Source {
    /// Whether a pixel of this source shows the surface itself (and so its textures).
    pub fn shows_surface(self) -> bool {
        matches!(
            self,
            Source::Direct | Source::Transparent | Source::Reflection
        )
    }
}

/// Footprints of one source, as parallel arrays (the layout the prepass targets read back in).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Footprints {
    /// Where every footprint of the set was observed.
    pub source: Source,
    /// `[object index + 1, region]`; object 0 is background and is skipped by every consumer.
    pub ids: Vec<[u32; 2]>,
    /// `[du/dx, dv/dx, du/dy, dv/dy]` per rendered pixel, of the material-transformed UV.
    pub uv_derivatives: Vec<[f32; 4]>,
    /// `[min, max]` world length per rendered pixel (see [`Frame::world_footprint`]).
    pub world_footprint: Vec<[f32; 2]>,
}

impl Footprints {
    /// An empty set of `source`.
    pub fn new(source: Source) -> Self {
        Self {
            source,
            ..Self::default()
        }
    }

    /// One set of `source` from per-chunk sets and their ray counts (a parallel trace's
    /// results), in chunk order, and the rays summed.
    pub fn gather(source: Source, chunks: Vec<(Footprints, u64)>) -> (Footprints, u64) {
        let mut all = Footprints::new(source);
        let mut rays = 0;
        for (mut part, n) in chunks {
            debug_assert_eq!(part.source, source);
            all.ids.append(&mut part.ids);
            all.uv_derivatives.append(&mut part.uv_derivatives);
            all.world_footprint.append(&mut part.world_footprint);
            rays += n;
        }
        (all, rays)
    }

    /// Appends one footprint.
    pub fn push(&mut self, ids: [u32; 2], uv_derivatives: [f32; 4], world_footprint: [f32; 2]) {
        self.ids.push(ids);
        self.uv_derivatives.push(uv_derivatives);
        self.world_footprint.push(world_footprint);
    }

    /// A synthetic footprint of `object` (scene index) and `region`: one rendered pixel spans
    /// `sigma` world units in every direction, on a surface of `uv_density` UV units per world
    /// unit (what the heuristics and the sub-pixel check know of an unrasterized surface).
    pub fn push_isotropic(
        &mut self,
        object: usize,
        region: u32,
        uv_density: glam::Vec2,
        sigma: f32,
    ) {
        let d = uv_density * sigma;
        self.push(
            [object as u32 + 1, region],
            [d.x, 0.0, 0.0, d.y],
            [sigma, sigma],
        );
    }

    /// Footprints in the set.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the set has none.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}

/// The footprints of one view's two raster passes. The transparent pass's pixels are the panes
/// themselves, seen directly; opaque pixels with a pane in front are seen through glass, their
/// footprints widened by `refraction_blur` (1: clear glass); the rest are direct.
pub fn split_by_glass(
    opaque: &Frame,
    transparent: Option<&Frame>,
    refraction_blur: f32,
) -> [Footprints; 2] {
    let mut direct = Footprints::new(Source::Direct);
    let mut behind = Footprints::new(Source::Transparent);
    for i in 0..opaque.ids.len() {
        if opaque.ids[i][0] == 0 {
            continue;
        }
        let covered = transparent.is_some_and(|t| t.ids[i][0] != 0);
        let (set, widen) = if covered {
            (&mut behind, refraction_blur)
        } else {
            (&mut direct, 1.0)
        };
        set.push(
            opaque.ids[i],
            opaque.uv_derivatives[i].map(|d| d * widen),
            opaque.world_footprint[i].map(|w| w * widen),
        );
    }
    if let Some(t) = transparent {
        for i in 0..t.ids.len() {
            if t.ids[i][0] != 0 {
                direct.push(t.ids[i], t.uv_derivatives[i], t.world_footprint[i]);
            }
        }
    }
    [direct, behind]
}
