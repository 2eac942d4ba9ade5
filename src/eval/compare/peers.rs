//! The peers a plan is measured against besides uniform subdivision: what a terrain user would
//! make instead of planning. `tin`: every terrain one greedy TIN (`terrain::tin`), held to a
//! vertical tolerance whatever the view, with every texture at its reference size, at several
//! tolerances spanning the plans' own.

use super::SweepPlan;
use crate::lod::Plan;
use crate::scene::{Geometry, Scene};

/// A peer series of the sweep (`compare --peers`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Peer {
    /// A greedy TIN of every terrain at several vertical tolerances (series `tin`).
    Tin,
}

/// Tolerances of the `tin` series without `--tin-tolerances`: powers of two from four times the
/// coarsest plan's finest region tolerance down to half the finest plan's, so the TIN's curve
/// brackets every plan's error (a TIN held to a plan's finest tolerance everywhere is at least as
/// accurate as the plan); rounded to three significant digits, so labels read as numbers.
const COARSEST_FACTOR: f64 = 4.0;
const FINEST_FACTOR: f64 = 0.5;
/// The most automatic tolerances (the plans' targets span 4 to 0.25 px: 16x, and the factors
/// add 8x).
const MAX_TOLERANCES: usize = 12;

/// The `tin` series' tolerances (world units, coarse to fine): `given`, or spanning the plans'.
pub(super) fn tin_tolerances(scene: &Scene, plans: &[SweepPlan], given: &[f64]) -> Vec<f64> {
    if !given.is_empty() {
        let mut given = given.to_vec();
        given.sort_by(|a, b| b.total_cmp(a));
        given.dedup();
        return given;
    }
    let finest: Vec<f64> = (plans.iter())
        .filter(|(_, pe, _)| pe.is_some())
        .filter_map(|(_, _, plan)| finest_tolerance(scene, plan))
        .collect();
    let (Some(low), Some(high)) = (
        finest.iter().copied().reduce(f64::min),
        finest.iter().copied().reduce(f64::max),
    ) else {
        return Vec::new();
    };
    let (coarsest, last) = (high * COARSEST_FACTOR, low * FINEST_FACTOR);
    (0..MAX_TOLERANCES)
        .map(|k| coarsest / 2f64.powi(k as i32))
        .take_while(|&t| t >= last * (1.0 - 1e-9))
        .map(three_digits)
        .collect()
}

/// The finest tolerance `plan` asks of any terrain: the vertical tolerance a TIN needs to meet
/// every pixel's bound everywhere. `None` without a seen terrain.
fn finest_tolerance(scene: &Scene, plan: &Plan) -> Option<f64> {
    (scene.objects.iter().enumerate())
        .filter(|(_, o)| matches!(o.geometry, Geometry::Terrain(_)))
        .map(|(i, _)| plan.finest_tolerance(i))
        .filter(|t| t.is_finite())
        .reduce(f64::min)
}

/// `x` rounded to three significant digits.
fn three_digits(x: f64) -> f64 {
    let scale = 10f64.powi(2 - x.log10().floor() as i32);
    (x * scale).round() / scale
}

/// The TIN point's plan: `base` with reference-size textures (`sizes`) and every terrain a TIN
/// held to `tolerance`.
pub(super) fn tin_plan(base: &Plan, scene: &Scene, sizes: &[[u32; 2]], tolerance: f64) -> Plan {
    base.with_content(scene, sizes, None).with_tin(tolerance)
}

/// The point label of the TIN at `tolerance`.
pub(super) fn tin_label(tolerance: f64) -> String {
    format!("tin-{tolerance}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_digits_rounds_significant_digits() {
        assert_eq!(three_digits(0.012345), 0.0123);
        assert_eq!(three_digits(1234.5), 1230.0);
        assert_eq!(three_digits(2.0), 2.0);
    }
}
