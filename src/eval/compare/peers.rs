//! The peers a plan is measured against besides uniform subdivision: what a terrain user would
//! make instead of planning. `tin`: every terrain one greedy TIN (`terrain::tin`), held to a
//! vertical tolerance whatever the view, with every texture at its reference size, at several
//! tolerances spanning the plans' own. `cycles-adaptive`: Cycles' own adaptive subdivision at
//! render time (`eval::cycles::Adaptive`, measured in `compare::cycles`).

use super::SweepPlan;
use crate::lod::Plan;
use crate::scene::{Geometry, Scene};

/// A peer series of the sweep (`compare --peers`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Peer {
    /// A greedy TIN of every terrain at several vertical tolerances (series `tin`).
    Tin,
    /// Cycles' adaptive subdivision of the terrain, displaced by its height map at render time,
    /// at several dicing rates (series `cycles-adaptive`; `--referee cycles` only).
    CyclesAdaptive,
}

/// The most automatic tolerances of the `tin` series: powers of two apart while they fit,
/// spread evenly in log over the range when it is wider.
const MAX_TOLERANCES: usize = 16;

/// The `tin` series' tolerances (world units, coarse to fine): `given`, or from the coarsest
/// tolerance any plan's region asks (a TIN held to it everywhere is coarser than every plan
/// there) down to half the finest (held to that everywhere, it is finer than every plan
/// anywhere), so the TIN's curve brackets every plan's error; rounded to three significant
/// digits, so labels read as numbers.
pub(super) fn tin_tolerances(scene: &Scene, plans: &[SweepPlan], given: &[f64]) -> Vec<f64> {
    if !given.is_empty() {
        let mut given = given.to_vec();
        given.sort_by(|a, b| b.total_cmp(a));
        given.dedup();
        return given;
    }
    let tolerances: Vec<f64> = (plans.iter())
        .filter(|(_, pe, _)| pe.is_some())
        .flat_map(|(_, _, plan)| region_tolerances(scene, plan))
        .collect();
    let (Some(finest), Some(coarsest)) = (
        tolerances.iter().copied().reduce(f64::min),
        tolerances.iter().copied().reduce(f64::max),
    ) else {
        return Vec::new();
    };
    spanning(finest, coarsest)
}

/// Tolerances from `coarsest` down to half of `finest`: powers of two apart, or
/// [`MAX_TOLERANCES`] evenly in log where that would be more.
fn spanning(finest: f64, coarsest: f64) -> Vec<f64> {
    let last = finest / 2.0;
    let steps = ((coarsest / last).log2().ceil() as usize).max(1);
    let ratio = match steps < MAX_TOLERANCES {
        true => 2.0,
        false => (coarsest / last).powf(1.0 / (MAX_TOLERANCES - 1) as f64),
    };
    (0..steps.min(MAX_TOLERANCES - 1) + 1)
        .map(|k| three_digits(coarsest / ratio.powi(k as i32)))
        .collect()
}

/// The finite tolerances `plan` asks of the regions of every terrain.
fn region_tolerances<'a>(scene: &'a Scene, plan: &'a Plan) -> impl Iterator<Item = f64> + 'a {
    let settings = &plan.prepass.subdivision;
    (scene.objects.iter().zip(&plan.objects))
        .filter(|(o, _)| matches!(o.geometry, Geometry::Terrain(_)))
        .flat_map(move |(_, planned)| planned.regions.iter().map(|r| r.tolerance(settings)))
        .filter(|t| t.is_finite())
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
    fn tolerances_span_the_plans_powers_of_two_apart_or_sixteen_in_all() {
        assert_eq!(spanning(0.01, 0.08), [0.08, 0.04, 0.02, 0.01, 0.005]);
        let wide = spanning(1e-6, 1.0);
        assert_eq!(wide.len(), MAX_TOLERANCES);
        assert_eq!((wide[0], wide[15]), (1.0, 5e-7));
        assert!(wide.windows(2).all(|w| w[0] > 2.0 * w[1]), "{wide:?}");
        assert_eq!(spanning(0.3, 0.3), [0.3, 0.15]);
    }

    #[test]
    fn three_digits_rounds_significant_digits() {
        assert_eq!(three_digits(0.012345), 0.0123);
        assert_eq!(three_digits(1234.5), 1230.0);
        assert_eq!(three_digits(2.0), 2.0);
    }
}
