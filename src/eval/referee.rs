//! Referees: the renderer that judges a sweep. A plan is right only for the renderer family it
//! is made for ([`RenderTarget`]), so a sweep names the renderer whose verdict it reports, and
//! a plan for one family is judged by that family's referee.

use super::render::Sampling;
use crate::scene::RenderTarget;
use serde::{Deserialize, Serialize};

/// Rays per pixel per axis of the supersampled referee unless told otherwise: at the
/// supersampled target's 2 texels per pixel, 4 rays per axis sample every texel twice per
/// axis (the texel grid's Nyquist rate), with a quarter of the Cycles referee's 64 samples.
pub const SUPERSAMPLED_RAYS: u32 = 4;

/// Which renderer judges a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Referee {
    /// lodplan's renderer through the mips: one ray per pixel, trilinear lookups at its cone's
    /// level (a rasterizer's view; more rays with `--supersample`).
    #[default]
    MipFiltered,
    /// lodplan's renderer as Cycles samples textures: `--supersample` squared rays per pixel
    /// (default [`SUPERSAMPLED_RAYS`] per axis), each a bilinear lookup on level 0.
    Supersampled,
    /// Blender Cycles itself, on the bake's glTF through Blender's importer.
    Cycles,
}

impl Referee {
    /// The referee of plans made for `target`: its own family in lodplan's renderer.
    pub fn of_target(target: RenderTarget) -> Self {
        match target {
            RenderTarget::MipFiltered => Self::MipFiltered,
            RenderTarget::Supersampled => Self::Supersampled,
        }
    }

    /// How lodplan's renderer samples for this referee with `rays` per axis (its default when
    /// `None`); `None` for Cycles, which lodplan does not render.
    pub fn sampling(self, rays: Option<u32>) -> Option<Sampling> {
        match self {
            Self::MipFiltered => Some(Sampling {
                rays: rays.unwrap_or(1),
                mips: true,
            }),
            Self::Supersampled => Some(Sampling {
                rays: rays.unwrap_or(SUPERSAMPLED_RAYS),
                mips: false,
            }),
            Self::Cycles => None,
        }
    }

    /// The name `compare.json` and the command line use.
    pub fn name(self) -> &'static str {
        match self {
            Self::MipFiltered => "mip-filtered",
            Self::Supersampled => "supersampled",
            Self::Cycles => "cycles",
        }
    }
}
