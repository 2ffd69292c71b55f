use super::*;

/// Two parallel bars under a common elongation `factor * 5`: stiffness 2 and 1, limits
/// (elongation) 1 and 3; the load is the force they carry.
struct TwoBars {
    limits: [f64; 2],
}

impl Specimen for TwoBars {
    fn solve(&mut self, _step: usize, factor: f64, broken: &Broken) -> Result<Response, Error> {
        let d = 5.0 * factor;
        let k = [2.0, 1.0];
        let live = |i: usize| !broken.contains(&i);
        let ratio: Vec<f64> = (0..2)
            .map(|i| {
                if live(i) {
                    d / self.limits[i]
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect();
        Ok(Response {
            demands: Demands::of(&ratio),
            load: (0..2).filter(|&i| live(i)).map(|i| k[i] * d).sum(),
            iterations: 1,
            fragments: vec![],
        })
    }
}

fn settings(strategy: Strategy, steps: usize) -> Settings {
    Settings {
        strategy,
        steps,
        deflection: 5.0,
    }
}

fn close(a: &[(f64, f64)], b: &[(f64, f64)]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| (p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12)
}

#[test]
fn event_gives_the_hand_computed_saw_tooth() {
    // Bar 0 fails at elongation 1 carrying 3 (2 + 1), the load drops to bar 1's 1;
    // bar 1 fails at 3 carrying 3, and nothing is left.
    let mut s = TwoBars { limits: [1.0, 3.0] };
    let st = advance(&mut s, &settings(Strategy::Event, 1), State::default()).unwrap();
    let expect = [(0.0, 0.0), (1.0, 3.0), (1.0, 1.0), (3.0, 3.0), (3.0, 0.0)];
    assert!(close(&st.curve, &expect), "{:?}", st.curve);
    assert_eq!(st.order, vec![0, 1]);
    assert_eq!(st.breakings, vec![1, 2]);
    assert_eq!(st.peak(), (3.0, 1.0));
    assert_eq!(st.solves, 3);
    // The last log line is the drop at 3 of the full 5: its solve (at 5) scaled by 0.6.
    let shown = st.shown_factor.unwrap();
    assert!((shown * 5.0 - st.log.last().unwrap().deflection).abs() < 1e-12);
    assert!((shown - 0.6).abs() < 1e-12, "{shown}");
}

#[test]
fn all_steps_and_breaks_past_the_limit() {
    // Steps of 0.5: bar 0 breaks at step 3 (1.5 > 1), bar 1 at step 7 (3.5 > 3).
    let mut s = TwoBars { limits: [1.0, 3.0] };
    let st = advance(&mut s, &settings(Strategy::All, 10), State::default()).unwrap();
    let expect = [
        (0.0, 0.0),
        (0.5, 1.5),
        (1.0, 3.0),
        (1.5, 1.5),
        (2.0, 2.0),
        (2.5, 2.5),
        (3.0, 3.0),
        (3.5, 0.0),
    ];
    assert!(close(&st.curve, &expect), "{:?}", st.curve);
    assert_eq!(st.order, vec![0, 1]);
    assert_eq!(st.log[2].resolves, 1);
    assert_eq!(st.log.last().unwrap().broken, 2);
    assert!(
        st.done && st.steps_done == 7,
        "stops once nothing is carried"
    );
    assert_eq!(st.shown_factor, None, "each step's solve is its point");
}

#[test]
fn all_breaks_together_and_critical_one_at_a_time() {
    // Equal limits: both over at the first step; `all` breaks both in one pass,
    // `critical` the stiffer-demand one first (a tie: the lower number) and re-solves.
    // The breakings (what the solves saw): one of both, or one each.
    for (strategy, resolves, breakings) in [
        (Strategy::All, 1, vec![2]),
        (Strategy::Critical, 2, vec![1, 2]),
    ] {
        let mut s = TwoBars { limits: [1.0, 1.0] };
        let st = advance(&mut s, &settings(strategy, 2), State::default()).unwrap();
        assert_eq!(st.order, vec![0, 1], "{strategy:?}");
        assert_eq!(st.log[0].resolves, resolves, "{strategy:?}");
        assert_eq!(st.breakings, breakings, "{strategy:?}");
        assert!(st.breakings_fit());
    }
}

#[test]
fn breakings_must_count_up_to_the_broken_units() {
    let state = |order: Vec<usize>, breakings: Vec<usize>| State {
        order,
        breakings,
        ..State::default()
    };
    assert!(state(vec![], vec![]).breakings_fit());
    assert!(state(vec![4, 1, 7], vec![1, 3]).breakings_fit());
    for bad in [
        vec![],
        vec![1],
        vec![0, 3],
        vec![2, 2, 3],
        vec![3, 1, 3],
        vec![1, 4],
    ] {
        assert!(
            !state(vec![4, 1, 7], bad.clone()).breakings_fit(),
            "{bad:?}"
        );
    }
    // An event's pending breaking needs a breaking.
    let pending = |order: Vec<usize>, breakings: Vec<usize>| State {
        last_factor: Some(0.5),
        ..state(order, breakings)
    };
    assert!(pending(vec![4], vec![1]).breakings_fit());
    assert!(!pending(vec![], vec![]).breakings_fit());
}

#[test]
fn ties_go_to_the_lowest_unit() {
    assert_eq!(most_critical(&[1.0, 1.0 + 1e-9, 0.5]), Some(0));
    assert_eq!(most_critical(&[1.0, 1.1, 0.5]), Some(1));
    assert_eq!(most_critical(&[-1.0, f64::NEG_INFINITY]), None);
}

#[test]
fn a_state_continued_equals_one_run_through() {
    // Stop after 2 steps (events) keeping the state, as a checkpoint does; continue.
    struct Stop(TwoBars, Option<State>);
    impl Specimen for Stop {
        fn solve(&mut self, step: usize, f: f64, b: &Broken) -> Result<Response, Error> {
            self.0.solve(step, f, b)
        }
        fn step_done(&mut self, state: &State) -> Result<(), Error> {
            if state.steps_done == 2 {
                self.1 = Some(state.clone());
                return Err(Error::Solve("killed".into()));
            }
            Ok(())
        }
    }
    let bars = || TwoBars { limits: [1.0, 3.0] };
    for strategy in [Strategy::All, Strategy::Event] {
        let s = settings(strategy, 10);
        let full = advance(&mut bars(), &s, State::default()).unwrap();
        let mut stop = Stop(bars(), None);
        assert!(
            advance(&mut stop, &s, State::default()).is_err(),
            "{strategy:?} stops"
        );
        let resumed = advance(&mut bars(), &s, stop.1.unwrap()).unwrap();
        assert_eq!(resumed, full, "{strategy:?}");
    }
}

#[test]
fn a_saved_state_that_does_not_fit_is_named() {
    let bars = || TwoBars { limits: [1.0, 3.0] };
    for (strategy, steps) in [(Strategy::All, Some(10)), (Strategy::Event, None)] {
        let s = settings(strategy, 10);
        let st = advance(&mut bars(), &s, State::default()).unwrap();
        assert_eq!(st.defect(steps), None, "{strategy:?}: a real state fits");
        let broken = |f: &dyn Fn(&mut State)| {
            let mut t = st.clone();
            f(&mut t);
            t.defect(steps)
        };
        let name = |w: &str| Some(w.to_string());
        assert_eq!(
            broken(&|t| t.breakings.clear()),
            name("breakings (they count up to the broken units)")
        );
        assert_eq!(
            broken(&|t| t.log.pop().map(drop).unwrap_or(())),
            name("log (one line per step)")
        );
        assert_eq!(broken(&|t| t.solves = 0), name("solves"));
        // Re-signed edits the checksums cannot see (a hostile pass's): a count that
        // would wrap, a step renumbered, a curve point moved or added.
        assert_eq!(broken(&|t| t.solves = usize::MAX), name("solves"));
        assert_eq!(
            broken(&|t| t.log.last_mut().unwrap().broken = 99),
            name("log (its broken counts)")
        );
        assert_eq!(
            broken(&|t| t.log[0].fragments = 7),
            name("log (its fragment counts)")
        );
        assert_eq!(
            broken(&|t| t.log[0].resolves += 1),
            name("log (its re-solves)")
        );
        assert_eq!(broken(&|t| t.solves += 1), name("solves"));
        assert_eq!(
            broken(&|t| t.log[1].step = 77),
            name("log (its steps 1, 2, ...)")
        );
        let moved = name("curve (its points the log's)");
        assert_eq!(broken(&|t| t.curve[1].0 = 9.0), moved);
        assert_eq!(broken(&|t| t.curve[0] = (0.0, 1.0)), moved);
        if steps.is_some() {
            assert_eq!(broken(&|t| t.curve.push((0.0, 0.0))), moved);
        }
        assert_eq!(broken(&|t| t.curve.clear()), name("curve"));
        assert_eq!(broken(&|t| t.curve[1].1 = f64::NAN), name("curve"));
        for f in [0.0, -1.0, 1.5, f64::INFINITY] {
            assert_eq!(
                broken(&|t| t.last_factor = Some(f)),
                name("last_factor"),
                "{f}"
            );
            assert_eq!(
                broken(&|t| t.shown_factor = Some(f)),
                name("shown_factor"),
                "{f}"
            );
        }
        // A fragment from a later step, or from none (the log counting it).
        for step in [st.steps_done + 1, 0] {
            let fragment = Fragment {
                step,
                particles: 1,
                at: [0.0, 0.0],
            };
            let pushed = broken(&|t| {
                t.fragments.push(fragment.clone());
                t.log.last_mut().unwrap().fragments += 1;
            });
            assert_eq!(pushed, name("fragments"), "step {step}");
        }
        assert_eq!(
            broken(&|t| t.fragments.push(Fragment {
                step: 1,
                particles: 1,
                at: [0.0, 0.0]
            })),
            name("log (its fragment counts)")
        );
    }
    // A step run past its last step, unless it is done there.
    let mut st = advance(&mut bars(), &settings(Strategy::All, 10), State::default()).unwrap();
    st.done = false;
    assert_eq!(st.defect(Some(st.steps_done)), Some("steps_done".into()));
    assert_eq!(st.defect(Some(st.steps_done + 1)), None);
}

/// Bars under a common elongation, each at its limit at half the final load but for a
/// rounding of about 1e-12, up or down: a uniform field whose load steps hit the strength.
struct EqualBars {
    rounding: Vec<f64>,
}

impl Specimen for EqualBars {
    fn solve(&mut self, _step: usize, factor: f64, broken: &Broken) -> Result<Response, Error> {
        let ratio: Vec<f64> = self
            .rounding
            .iter()
            .enumerate()
            .map(|(u, e)| {
                if broken.contains(&u) {
                    f64::NEG_INFINITY
                } else {
                    2.0 * factor * (1.0 + e)
                }
            })
            .collect();
        let live = self.rounding.len() - broken.len();
        Ok(Response {
            demands: Demands::of(&ratio),
            load: live as f64 * factor,
            iterations: 1,
            fragments: vec![],
        })
    }
}

#[test]
fn a_demand_at_its_limit_to_rounding_breaks_nothing_whatever_the_last_digits() {
    for rounding in [vec![1e-12, -1e-12, 3e-13], vec![-2e-12, 2e-12, 0.0]] {
        for strategy in [Strategy::All, Strategy::Critical] {
            let mut s = EqualBars {
                rounding: rounding.clone(),
            };
            let st = advance(&mut s, &settings(strategy, 4), State::default()).unwrap();
            // Step 2 (factor 0.5) is the limit: nothing breaks; step 3 breaks all three.
            assert_eq!(st.log[1].broken, 0, "{strategy:?} {rounding:?}");
            assert_eq!(st.log[2].broken, 3, "{strategy:?} {rounding:?}");
            assert_eq!(st.order, vec![0, 1, 2], "{strategy:?} {rounding:?}");
        }
    }
    // Past the limit by more than the tie, a unit breaks.
    assert!(over_limit(1.0 + 2.0 * TIE) && !over_limit(1.0 + TIE / 2.0));
}
