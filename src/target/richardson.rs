//! Richardson extrapolation of a sequence of lattice levels, with the checks that say
//! whether the sequence is in its asymptotic range. Pure: values in, verdicts out.
//!
//! A level is its mean bond length `h` and the probe's values there (one for a point
//! probe, the samples for a line). Model: `v(h) = v* + C h^p`. Three levels fix `p`
//! (the observed order) from the ratio of successive differences,
//! `|v1 - v0| / |v2 - v1| = (h0^p - h1^p) / (h1^p - h2^p)`, which holds for any ratio
//! between the sizes, and then `v* = v2 + (v2 - v1) h2^p / (h1^p - h2^p)`.

/// The largest observed order the fit looks for; a larger one is reported as this.
pub const MAX_ORDER: f64 = 20.0;

/// Below this observed order the differences do not shrink: no convergence.
pub const MIN_ORDER: f64 = 0.25;

/// One lattice level: mean bond length and the probe's values.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Mean bond length.
    pub h: f64,
    /// Values (one per probe sample).
    pub values: Vec<f64>,
}

/// Why a sequence gives no error estimate.
#[derive(Clone, Debug, PartialEq)]
pub enum Diagnosis {
    /// The last two differences point opposite ways.
    Oscillating,
    /// The differences do not shrink (observed order below [`MIN_ORDER`]).
    NotConverging {
        /// Observed order (`None`: the differences grow).
        order: Option<f64>,
    },
    /// The observed order is outside `[expected / 2, 2 expected]`.
    UnexpectedOrder {
        /// Observed.
        order: f64,
        /// The method's.
        expected: f64,
    },
    /// The last two levels agree exactly: nothing to extrapolate from.
    NoChange,
    /// The last three levels agree within the solver's resolution, which is above the
    /// target: the target asks for more than the solves resolve.
    BelowResolution {
        /// The levels' largest relative difference.
        spread: f64,
        /// The target error.
        target: f64,
    },
    /// The extrapolated value is small against the levels' values (below
    /// [`ZERO_LIMIT`] of the largest): a relative error means nothing there.
    ZeroLimit,
    /// The bond lengths of the last three levels do not fall.
    SizesNotFalling,
    /// The order differs from the one before by more than half the expected order.
    UnsteadyOrder {
        /// This window's.
        order: f64,
        /// The window before.
        before: f64,
    },
}

/// Below this fraction of the largest level value the extrapolated value counts as zero.
pub const ZERO_LIMIT: f64 = 0.2;

/// Levels whose values differ by less than this many times the solves' relative
/// residual agree within what the solver resolves.
pub const RESOLUTION_FACTOR: f64 = 100.0;

/// The relative change between levels that the solver resolves, from the largest relative
/// tolerance or true residual of the solves: [`RESOLUTION_FACTOR`] times it, between 1e-14
/// and 1e-6 (a looser solver does not make a converging sequence look resolved).
pub fn resolution(residual: f64) -> f64 {
    if residual.is_nan() {
        return 1e-14;
    }
    (RESOLUTION_FACTOR * residual).clamp(1e-14, 1e-6)
}

impl std::fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Diagnosis::Oscillating => write!(
                f,
                "the sequence oscillates (the last two differences change sign): it is not in its asymptotic range"
            ),
            Diagnosis::NotConverging { order: Some(p) } => write!(
                f,
                "the quantity does not converge: the differences between levels hardly shrink (observed order {p:.2})"
            ),
            Diagnosis::NotConverging { order: None } => write!(
                f,
                "the quantity does not converge: the differences between levels grow"
            ),
            Diagnosis::UnexpectedOrder { order, expected } => write!(
                f,
                "the observed order {order:.2} is far from the method's {expected} (outside [{:.2}, {:.2}]): the sequence is not in its asymptotic range",
                expected / 2.0,
                2.0 * expected
            ),
            Diagnosis::NoChange => write!(
                f,
                "the last two levels give the same values: no difference to extrapolate from"
            ),
            Diagnosis::BelowResolution { spread, target } => write!(
                f,
                "the last three levels agree to {spread:.1e} (within the solver's tolerance: the quantity does not change with the lattice), which is above the target {target:.1e}: lower -ksp_rtol"
            ),
            Diagnosis::ZeroLimit => write!(
                f,
                "the quantity extrapolates to about zero against its values on the lattices: a relative error is not meaningful (target a quantity away from zero)"
            ),
            Diagnosis::SizesNotFalling => write!(
                f,
                "the mean bond lengths of the last three levels do not fall"
            ),
            Diagnosis::UnsteadyOrder { order, before } => write!(
                f,
                "the observed order moved from {before:.2} to {order:.2}: the sequence is not yet in its asymptotic range"
            ),
        }
    }
}

/// What three levels say about the newest one.
#[derive(Clone, Debug, PartialEq)]
pub struct Assessment {
    /// Observed order (when the differences shrink).
    pub order: Option<f64>,
    /// The extrapolated values (when the order is known).
    pub extrapolated: Option<Vec<f64>>,
    /// Estimated relative error of each level given, against `extrapolated`.
    pub errors: Vec<Option<f64>>,
    /// Why the estimate is not to be trusted, if it is not.
    pub diagnosis: Option<Diagnosis>,
    /// The last three levels agree within the solver's resolution (a quantity the
    /// method reproduces on every lattice): the errors are their largest difference.
    pub resolved: bool,
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// `(a^p - b^p) / (b^p - 1)` for `a > b > 1`, and its limit `ln a / ln b - 1` at p = 0.
fn ratio_at(a: f64, b: f64, p: f64) -> f64 {
    if p < 1e-12 {
        return a.ln() / b.ln() - 1.0;
    }
    (a.powf(p) - b.powf(p)) / (b.powf(p) - 1.0)
}

/// The order `p` at which three sizes `h0 > h1 > h2` give the difference ratio `rho =
/// |v1 - v0| / |v2 - v1|`; `None` when even p = 0 gives a larger ratio (the
/// differences do not shrink as the sizes do). Capped at [`MAX_ORDER`].
pub fn observed_order(h: [f64; 3], rho: f64) -> Option<f64> {
    let (a, b) = (h[0] / h[2], h[1] / h[2]);
    if !(rho.is_finite() && rho > ratio_at(a, b, 0.0)) {
        return None;
    }
    if rho >= ratio_at(a, b, MAX_ORDER) {
        return Some(MAX_ORDER);
    }
    // The ratio grows with p: bisect.
    let (mut lo, mut hi) = (0.0, MAX_ORDER);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ratio_at(a, b, mid) < rho {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// `v*` from the last two levels and the order `p`.
pub fn extrapolate(l1: &Level, l2: &Level, p: f64) -> Vec<f64> {
    let b = (l1.h / l2.h).powf(p);
    l2.values
        .iter()
        .zip(&l1.values)
        .map(|(v2, v1)| v2 + (v2 - v1) / (b - 1.0))
        .collect()
}

/// Relative error of `v` against `reference`: `|v - r| / |r|`.
pub fn relative_error(v: &[f64], reference: &[f64]) -> f64 {
    norm(&diff(v, reference)) / norm(reference)
}

/// The largest difference between two of the last three levels, relative to the newest
/// (infinite where the newest is zero).
pub fn spread(levels: &[Level]) -> f64 {
    let last = &levels[levels.len().saturating_sub(3)..];
    let newest = norm(&last[last.len() - 1].values);
    let mut largest: f64 = 0.0;
    for (i, a) in last.iter().enumerate() {
        for b in &last[i + 1..] {
            largest = largest.max(norm(&diff(&a.values, &b.values)));
        }
    }
    if newest > 0.0 {
        largest / newest
    } else {
        f64::INFINITY
    }
}

/// Assesses `levels` (coarsest first, at least three, all with the same number of
/// values) with the method's expected order: the order from the last three, the
/// extrapolated value, every level's estimated error, and any reason to distrust it.
/// Where the last three differ by at most `resolution` (relative, see [`resolution`])
/// the sequence is resolved: no order, the newest level's values as the limit, and each
/// level's error its difference from them or the spread, whichever is larger.
pub fn assess(levels: &[Level], expected: f64, resolution: f64) -> Assessment {
    assert!(levels.len() >= 3, "three levels give an order");
    let n = levels.len();
    let [l0, l1, l2] = [&levels[n - 3], &levels[n - 2], &levels[n - 1]];
    assert!(
        levels.iter().all(|l| l.values.len() == l2.values.len()),
        "every level has the same samples"
    );
    let (d1, d2) = (diff(&l1.values, &l0.values), diff(&l2.values, &l1.values));
    let dot: f64 = d1.iter().zip(&d2).map(|(a, b)| a * b).sum();
    let (n1, n2) = (norm(&d1), norm(&d2));
    let none = |diagnosis| Assessment {
        order: None,
        extrapolated: None,
        errors: vec![None; n],
        diagnosis: Some(diagnosis),
        resolved: false,
    };
    if !(l0.h > l1.h && l1.h > l2.h) {
        return none(Diagnosis::SizesNotFalling);
    }
    let spread = spread(levels);
    if spread <= resolution {
        return Assessment {
            order: None,
            extrapolated: Some(l2.values.clone()),
            errors: levels
                .iter()
                .map(|l| Some(relative_error(&l.values, &l2.values).max(spread)))
                .collect(),
            diagnosis: None,
            resolved: true,
        };
    }
    if n2 == 0.0 {
        return none(Diagnosis::NoChange);
    }
    if dot < 0.0 {
        return none(Diagnosis::Oscillating);
    }
    let Some(order) = observed_order([l0.h, l1.h, l2.h], n1 / n2) else {
        return none(Diagnosis::NotConverging { order: None });
    };
    let extrapolated = extrapolate(l1, l2, order);
    let largest = [l0, l1, l2]
        .iter()
        .map(|l| norm(&l.values))
        .fold(0.0, f64::max);
    let size = norm(&extrapolated);
    if size.is_nan() || size <= ZERO_LIMIT * largest {
        return Assessment {
            order: Some(order),
            ..none(Diagnosis::ZeroLimit)
        };
    }
    let errors = levels
        .iter()
        .map(|l| Some(relative_error(&l.values, &extrapolated)))
        .collect();
    let diagnosis = if order < MIN_ORDER {
        Some(Diagnosis::NotConverging { order: Some(order) })
    } else if order < expected / 2.0 || order > 2.0 * expected {
        Some(Diagnosis::UnexpectedOrder { order, expected })
    } else {
        None
    };
    Assessment {
        order: Some(order),
        extrapolated: Some(extrapolated),
        errors,
        diagnosis,
        resolved: false,
    }
}

/// The error a level reaches from two levels and an assumed order `p` (the two-level
/// Richardson estimate of the finer one), for choosing a method before three exist;
/// `None` where it is not a finite number (a quantity that is zero).
pub fn two_level_error(l1: &Level, l2: &Level, p: f64) -> Option<f64> {
    Some(relative_error(&l2.values, &extrapolate(l1, l2, p))).filter(|e| e.is_finite())
}

/// Whether the order of this window agrees with the one before: both known and within
/// half the expected order of each other (`None`: it does, or there is none before).
pub fn unsteady(order: f64, before: Option<f64>, expected: f64) -> Option<Diagnosis> {
    match before {
        Some(b) if (order - b).abs() > 0.5 * expected => {
            Some(Diagnosis::UnsteadyOrder { order, before: b })
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manufactured(v_inf: f64, c: f64, p: f64, hs: &[f64]) -> Vec<Level> {
        hs.iter()
            .map(|&h| Level {
                h,
                values: vec![v_inf + c * h.powf(p)],
            })
            .collect()
    }

    #[test]
    fn a_manufactured_sequence_is_extrapolated_exactly() {
        // Uneven ratios, as lattices that snap to the body give.
        let hs = [1.0, 0.69, 0.52, 0.35];
        for (p, c) in [(2.0, 3.0), (1.0, -0.4), (0.9, 2.5), (3.5, 1.0)] {
            let levels = manufactured(7.0, c, p, &hs);
            let a = assess(&levels, p, 0.0);
            assert!((a.order.unwrap() - p).abs() < 1e-9, "p {p}: {:?}", a.order);
            assert!((a.extrapolated.as_ref().unwrap()[0] - 7.0).abs() < 1e-12);
            assert_eq!(a.diagnosis, None);
            for (l, e) in levels.iter().zip(&a.errors) {
                let truth = (l.values[0] - 7.0).abs() / 7.0;
                assert!((e.unwrap() - truth).abs() < 1e-12, "{e:?} {truth}");
            }
        }
    }

    #[test]
    fn the_order_for_an_even_ratio_is_the_closed_form() {
        let r = 2f64.sqrt();
        let rho = 3.0;
        let p = observed_order([r * r, r, 1.0], rho).unwrap();
        assert!((p - rho.ln() / r.ln()).abs() < 1e-10);
    }

    #[test]
    fn oscillation_drift_and_odd_orders_are_diagnosed() {
        let lv = |h: f64, v: f64| Level { h, values: vec![v] };
        let osc = [lv(1.0, 1.0), lv(0.7, 1.1), lv(0.5, 1.05)];
        assert_eq!(
            assess(&osc, 2.0, 0.0).diagnosis,
            Some(Diagnosis::Oscillating)
        );
        // A log(1/h) drift: equal differences for equal size ratios.
        let r = 2f64.sqrt();
        let drift: Vec<Level> = (0..3)
            .map(|k| {
                let h = r.powi(-k);
                lv(h, 5.0 - 0.1 * h.ln())
            })
            .collect();
        assert!(matches!(
            assess(&drift, 2.0, 0.0).diagnosis,
            Some(Diagnosis::NotConverging { .. })
        ));
        let growing = [lv(1.0, 1.0), lv(0.7, 1.01), lv(0.5, 1.05)];
        assert_eq!(
            assess(&growing, 2.0, 0.0).diagnosis,
            Some(Diagnosis::NotConverging { order: None })
        );
        let first = manufactured(1.0, 1.0, 0.7, &[1.0, 0.7, 0.5]);
        let a = assess(&first, 2.0, 0.0);
        assert!((a.order.unwrap() - 0.7).abs() < 1e-9);
        assert!(matches!(
            a.diagnosis,
            Some(Diagnosis::UnexpectedOrder { expected, .. }) if expected == 2.0
        ));
        assert_eq!(assess(&first, 1.0, 0.0).diagnosis, None);
        let slow = manufactured(1.0, 1.0, 0.2, &[1.0, 0.7, 0.5]);
        assert!(matches!(
            assess(&slow, 1.0, 0.0).diagnosis,
            Some(Diagnosis::NotConverging { order: Some(p) }) if (p - 0.2).abs() < 1e-9
        ));
        let same = [lv(1.0, 1.0), lv(0.7, 2.0), lv(0.5, 2.0)];
        assert_eq!(assess(&same, 2.0, 0.0).diagnosis, Some(Diagnosis::NoChange));
        // A sign flip that also grows is an oscillation, not growth.
        let flip = [lv(1.0, 1.0), lv(0.7, 1.01), lv(0.5, 0.9)];
        assert_eq!(
            assess(&flip, 2.0, 0.0).diagnosis,
            Some(Diagnosis::Oscillating)
        );
        // Noise about zero: the limit is no scale for a relative error.
        let near_zero = manufactured(1e-9, 1.0, 1.0, &[1.0, 0.7, 0.5]);
        assert_eq!(
            assess(&near_zero, 1.0, 0.0).diagnosis,
            Some(Diagnosis::ZeroLimit)
        );
        let coarser = [lv(0.5, 1.0), lv(0.7, 1.1), lv(0.4, 1.15)];
        assert_eq!(
            assess(&coarser, 2.0, 0.0).diagnosis,
            Some(Diagnosis::SizesNotFalling)
        );
        assert_eq!(unsteady(2.1, Some(1.9), 2.0), None);
        assert!(unsteady(3.0, Some(0.8), 1.0).is_some());
        assert_eq!(unsteady(3.0, None, 1.0), None);
    }

    #[test]
    fn levels_within_the_resolution_are_resolved_whatever_the_signs() {
        let lv = |h: f64, v: f64| Level { h, values: vec![v] };
        // A quantity every lattice reproduces, to round-off of either sign.
        let exact = [
            lv(1.0, 0.1 * (1.0 + 2e-10)),
            lv(0.7, 0.1),
            lv(0.5, 0.1 * (1.0 + 1e-10)),
        ];
        assert_eq!(
            assess(&exact, 2.0, 0.0).diagnosis,
            Some(Diagnosis::Oscillating)
        );
        let a = assess(&exact, 2.0, 1e-8);
        assert!(a.resolved);
        assert_eq!((a.order, a.diagnosis), (None, None));
        assert_eq!(a.extrapolated, Some(vec![exact[2].values[0]]));
        // The spread is the largest difference of the three (the first two's), and every
        // level's error at least that.
        let spread = 2e-10 / (1.0 + 1e-10);
        let e: Vec<f64> = a.errors.iter().map(|e| e.unwrap()).collect();
        assert!(
            (e[2] - spread).abs() < 1e-16 && (e[1] - spread).abs() < 1e-16,
            "{e:?}"
        );
        assert!((e[0] - spread).abs() < 1e-16);
        // The spread counts the first level too: two agreeing levels are not enough.
        let two = [lv(1.0, 0.2), lv(0.7, 0.1), lv(0.5, 0.1)];
        assert!(!assess(&two, 2.0, 1e-8).resolved);
        // A converging sequence whose differences are above the resolution is not.
        let converging = manufactured(1.0, 1e-6, 2.0, &[1.0, 0.7, 0.5]);
        let a = assess(&converging, 2.0, 1e-8);
        assert!(!a.resolved && (a.order.unwrap() - 2.0).abs() < 1e-3);
        assert_eq!(resolution(1e-10), 1e-8);
        assert_eq!(resolution(1e-3), 1e-6);
        assert_eq!(resolution(0.0), 1e-14);
        assert_eq!(resolution(f64::NAN), 1e-14);
    }

    #[test]
    fn vectors_use_the_norm_of_the_differences() {
        let hs = [0.8, 0.55, 0.4];
        let levels: Vec<Level> = hs
            .iter()
            .map(|&h: &f64| Level {
                h,
                values: vec![1.0 + h * h, -2.0 + 3.0 * h * h, 0.5],
            })
            .collect();
        let a = assess(&levels, 2.0, 0.0);
        assert!((a.order.unwrap() - 2.0).abs() < 1e-9);
        let x = a.extrapolated.unwrap();
        for (got, want) in x.iter().zip([1.0, -2.0, 0.5]) {
            assert!((got - want).abs() < 1e-12);
        }
    }

    #[test]
    fn two_levels_with_the_right_order_estimate_exactly() {
        let l = manufactured(2.0, 0.3, 2.0, &[1.0, 0.6]);
        let e = two_level_error(&l[0], &l[1], 2.0).unwrap();
        assert!((e - 0.3 * 0.36 / 2.0).abs() < 1e-12);
        let zero = manufactured(0.0, 0.0, 2.0, &[1.0, 0.6]);
        assert_eq!(two_level_error(&zero[0], &zero[1], 2.0), None);
    }
}
