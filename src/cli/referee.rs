//! The options that choose the renderer judging an image, shared by `render` and `compare`.

use crate::eval::{Referee, Sampling};
use crate::scene::Scene;
use anyhow::{bail, Result};

/// The most rays per pixel per axis lodplan's referees take (256 rays a pixel).
pub const MAX_RAYS: u32 = 16;

/// The most seeds the Cycles referee renders each point at (`--seeds`): each is a whole render.
pub const MAX_SEEDS: u32 = 8;

/// Which renderer judges, and how finely it samples.
#[derive(Debug, Clone, clap::Args)]
pub struct RefereeOptions {
    /// The renderer that judges: lodplan's through the mips (`mip-filtered`), lodplan's with
    /// level-0 lookups and many rays as Cycles samples (`supersampled`), or Blender Cycles
    /// (`cycles`, compare only). Default: the referee of the plan's `plan.target`.
    #[arg(long, value_enum)]
    pub referee: Option<Referee>,
    /// Rays per pixel per axis of lodplan's referees (default 1 for `mip-filtered`, 4 for
    /// `supersampled`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_RAYS as i64))]
    pub supersample: Option<u32>,
    /// Samples per pixel of the Cycles referee.
    #[arg(long, default_value_t = crate::eval::cycles::CYCLES_SAMPLES)]
    pub samples: u32,
    /// Cycles referee only: render every point and the reference at this many seeds and
    /// report the converged error estimated from them (the noise where a point's samples and
    /// the reference's part ways cancels; see Evaluation). 1: the seed-0 pair's error alone.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=MAX_SEEDS as i64))]
    pub seeds: u32,
    /// Cycles referee only: shade every normal-mapped terrain with the normals of its own
    /// triangles and its normal map in object space, as Cycles' adaptive subdivision is shaded
    /// (the bake's flat vertex normals give slopes less of Cycles' sky light than the surface).
    #[arg(long)]
    pub true_normals: bool,
}

impl RefereeOptions {
    /// The referee for `scene`: the one asked for, else its target's.
    pub fn referee(&self, scene: &Scene) -> Referee {
        (self.referee).unwrap_or(Referee::of_target(scene.plan.target))
    }

    /// How lodplan's renderer samples for `scene`; refused for Cycles, which `what` cannot draw.
    pub fn sampling(&self, scene: &Scene, what: &str) -> Result<Sampling> {
        let referee = self.referee(scene);
        if self.true_normals {
            bail!("--true-normals shades terrains in Cycles; {what} draws with lodplan's renderer");
        }
        if self.seeds != 1 {
            bail!("--seeds renders Cycles at several seeds; {what} draws with lodplan's renderer, which has none");
        }
        match referee.sampling(self.supersample) {
            Some(sampling) => Ok(sampling),
            None => bail!(
                "{what} draws with lodplan's renderer; the {} referee renders bakes through \
                 `lodplan compare --referee cycles`",
                referee.name()
            ),
        }
    }
}
