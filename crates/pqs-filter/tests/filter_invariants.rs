//! The belief stays finite and sums to 1 whatever the inputs.

use pqs_filter::{Filter, Mode, Observation, PairObservation, RegionGraph};
use proptest::prelude::*;
use roc_core::{Depth, Occlusion, QualitativeMap, Side, synthetic::random_boxes_map};

#[derive(Debug, Clone)]
enum Input {
    Likelihood(Vec<f64>),
    Predict(Option<f64>),
    Observe(Vec<Option<(u8, u8, u8)>>),
    /// A fused step with PP's evidence (a tie set of region indices, maybe out of range).
    Step(Option<f64>, Vec<usize>),
    Reset,
}

fn weird() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-1.0),
        Just(1e308),
        Just(1e-320),
        0.0f64..1.0
    ]
}

fn input(n: usize, pairs: usize) -> impl Strategy<Value = Input> {
    prop_oneof![
        prop::collection::vec(weird(), n).prop_map(Input::Likelihood),
        prop::option::of(weird()).prop_map(Input::Predict),
        prop::collection::vec(prop::option::of((0u8..14, 0u8..3, 0u8..3)), pairs)
            .prop_map(Input::Observe),
        (
            prop::option::of(weird()),
            prop::collection::vec(0..n + 2, 0..3)
        )
            .prop_map(|(d, e)| Input::Step(d, e)),
        Just(Input::Reset),
    ]
}

fn check(belief: &[f64]) -> Result<(), TestCaseError> {
    prop_assert!(
        belief.iter().all(|b| b.is_finite() && *b >= 0.0),
        "{:?}",
        belief
    );
    prop_assert!((belief.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    Ok(())
}

/// Cases of a property test: `fast` by default (what CI runs), ten times as many with
/// `PQS_DEEP_TESTS=1` (the deep run).
fn cases(fast: u32) -> u32 {
    // Set to anything but empty or `0`: `PQS_DEEP_TESTS=0` is a fast run, as a user reads it.
    if std::env::var("PQS_DEEP_TESTS").is_ok_and(|v| !v.is_empty() && v != "0") {
        fast * 10
    } else {
        fast
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(64), ..ProptestConfig::default() })]
    #[test]
    fn belief_is_finite_and_sums_to_one(mode_index in 0usize..5, inputs in prop::collection::vec(input(25, 3), 1..200)) {
        thread_local! {
            static Q: QualitativeMap = QualitativeMap::derive(random_boxes_map(3, 1)).expect("derive");
        }
        Q.with(|q| {
            let mode = Mode::ALL[mode_index];
            let mut f = Filter::new(q, mode.options());
            let n = f.belief().len();
            for inp in &inputs {
                match inp {
                    Input::Likelihood(l) => { let mut l = l.clone(); l.resize(n, 0.0); f.update_likelihood(&l); }
                    Input::Predict(d) => f.predict(*d),
                    Input::Observe(pairs) => {
                        let obs = Observation {
                            pairs: pairs.iter().map(|p| p.map(|(o, s, d)| PairObservation {
                                occlusion: Occlusion::from_code(o),
                                side: Some([Side::Left, Side::Right, Side::NonLeftRight][s as usize]),
                                depth: Some([Depth::Closer, Depth::Further, Depth::NonCloserFurther][d as usize]),
                            })).collect(),
                            landmarks_seen: 2,
                            seen_mask: 0,
                            views: Vec::new(),
                        };
                        f.update(&obs);
                    }
                    Input::Step(d, e) => { f.step_evidence(*d, e); }
                    Input::Reset => f.reset(),
                }
                check(f.belief())?;
            }
            Ok::<(), TestCaseError>(())
        })?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(64), ..ProptestConfig::default() })]
    /// The fused step (one pass) gives what predict then update give (two passes), up to
    /// rounding, in every mode and for any evidence, including ties and none.
    #[test]
    fn fused_step_equals_predict_then_update(
        mode_index in 0usize..5,
        steps in prop::collection::vec(
            (prop::option::of(0.0f64..2.0), prop::collection::vec(0usize..25, 0..3)),
            1..100,
        ),
    ) {
        thread_local! {
            static Q: QualitativeMap = QualitativeMap::derive(random_boxes_map(3, 1)).expect("derive");
        }
        Q.with(|q| {
            let mode = Mode::ALL[mode_index];
            let mut fused = Filter::new(q, mode.options());
            let mut two_pass = Filter::new(q, mode.options());
            let n = fused.belief().len();
            for (d, e) in &steps {
                let e: Vec<usize> = e.iter().map(|i| i % n).collect();
                let a = fused.step_evidence(*d, &e);
                two_pass.predict(*d);
                let b = two_pass.update_evidence(&e);
                prop_assert_eq!(a, b);
                for (x, y) in fused.belief().iter().zip(two_pass.belief()) {
                    prop_assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-300), "{} vs {}", x, y);
                }
            }
            Ok::<(), TestCaseError>(())
        })?;
    }
}

/// Over 256 regions the prediction is the sparse two-ring one, fused with the update as the
/// dense one is on small maps: the same beliefs as predict then update, up to rounding.
#[test]
fn the_sparse_fused_step_equals_predict_then_update() {
    let g = RegionGraph::lattice(20, 1.0, 7);
    let mut fused = Filter::with_graph(&g, Vec::new(), Mode::Paper.options());
    let mut two_pass = Filter::with_graph(&g, Vec::new(), Mode::Paper.options());
    let n = fused.belief().len();
    assert!(n > 256, "{n} regions take the sparse prediction");
    for k in 0..300 {
        // One region mostly (the fused path), sometimes a tie or none (the two-pass path).
        let e: Vec<usize> = match k % 7 {
            0 => Vec::new(),
            1 => vec![(k * 13) % n, (k * 29) % n],
            _ => vec![(k * 37 + k / 5) % n],
        };
        let a = fused.step_evidence(None, &e);
        two_pass.predict(None);
        let b = two_pass.update_evidence(&e);
        assert_eq!(a, b, "step {k}");
        for (x, y) in fused.belief().iter().zip(two_pass.belief()) {
            assert!(
                (x - y).abs() <= 1e-12 * x.abs().max(1e-300),
                "step {k}: {x} vs {y}"
            );
        }
        assert_eq!(fused.best(), two_pass.best(), "step {k}");
    }
}

/// A step without evidence on the sparse prediction is bit for bit what predict, then the
/// update with nothing observed, give (the prediction normalised straight from its scratch).
#[test]
fn a_step_without_evidence_equals_predict_then_the_mix_bit_for_bit() {
    let g = RegionGraph::lattice(20, 1.0, 7);
    for mode in Mode::ALL {
        let mut one_pass = Filter::with_graph(&g, Vec::new(), mode.options());
        let mut two_pass = Filter::with_graph(&g, Vec::new(), mode.options());
        let n = one_pass.belief().len();
        let nothing = Observation::default();
        for k in 0..120 {
            // Evidence now and then, so the belief is far from uniform; odometry steps of
            // changing length, and a few the prediction cannot use.
            let distance = match k % 9 {
                0 => None,
                1 => Some(f64::NAN),
                _ => Some(0.05 * (k % 11) as f64),
            };
            if k % 5 == 0 {
                let e = vec![(k * 37 + k / 3) % n];
                assert_eq!(
                    one_pass.step_evidence(distance, &e),
                    two_pass.step_evidence(distance, &e)
                );
                continue;
            }
            let a = one_pass.step(distance, &nothing, None);
            two_pass.predict(distance);
            let b = two_pass.update_with_evidence(&nothing, None);
            assert_eq!(a, b, "{mode:?} step {k}");
            let (x, y) = (one_pass.belief(), two_pass.belief());
            assert!(
                x.iter().zip(y).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{mode:?} step {k}"
            );
        }
    }
}

#[test]
fn a_step_on_a_large_graph_stays_normalised() {
    let g = RegionGraph::lattice(100, 1.0, 7);
    let mut f = Filter::with_graph(&g, Vec::new(), Mode::Recovery.options());
    let mut l = vec![1e-3; g.len()];
    l[5050] = 1.0;
    for _ in 0..100 {
        f.predict(Some(0.3));
        assert!(f.update_likelihood(&l));
    }
    assert_eq!(f.best(), 5050);
    assert!((f.belief().iter().sum::<f64>() - 1.0).abs() < 1e-9);
}

/// xorshift64*: a fast, seeded source for the long adversarial run below.
struct Xorshift(u64);

impl Xorshift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn weird(&mut self) -> f64 {
        const SPECIAL: [f64; 8] = [
            0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -1.0,
            1e308,
            1e-320,
            f64::MIN_POSITIVE,
        ];
        let r = self.next();
        if r.is_multiple_of(4) {
            SPECIAL[(r >> 8) as usize % SPECIAL.len()]
        } else {
            (r >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}

/// Ten million steps in the deep run (`PQS_DEEP_TESTS`), one million by default.
#[test]
fn adversarial_steps_keep_the_belief_finite_and_normalised() {
    let steps: u64 = cases(1_000_000).into();
    let q = QualitativeMap::derive(random_boxes_map(3, 1)).expect("derive");
    // The region filters (the metric modes are particle trackers, fuzzed through replay).
    let modes: Vec<Mode> = Mode::ALL.into_iter().filter(|m| !m.is_metric()).collect();
    let mut filters: Vec<Filter> = modes.iter().map(|m| Filter::new(&q, m.options())).collect();
    let n = filters[0].belief().len();
    let mut rng = Xorshift(0x9e37_79b9_7f4a_7c15);
    let mut likelihood = vec![0.0; n];
    let (sides, depths) = (
        [Side::Left, Side::Right, Side::NonLeftRight],
        [Depth::Closer, Depth::Further, Depth::NonCloserFurther],
    );
    for step in 0..steps {
        let f = &mut filters[(step % modes.len() as u64) as usize];
        let r = rng.next();
        match r % 16 {
            0..=4 => {
                // Mostly sane likelihoods with the odd NaN, ∞, negative or all-zero vector.
                let zero = rng.next().is_multiple_of(50);
                for l in &mut likelihood {
                    *l = if zero { 0.0 } else { rng.weird() };
                }
                f.update_likelihood(&likelihood);
            }
            5..=9 => {
                let d = (r >> 8) % 3;
                f.predict(if d == 0 {
                    None
                } else {
                    Some(rng.weird() * 3.0)
                });
            }
            10..=14 => {
                let pairs = (0..3)
                    .map(|_| {
                        let c = rng.next();
                        (!c.is_multiple_of(5)).then(|| PairObservation {
                            occlusion: Occlusion::from_code(((c >> 8) % 14) as u8),
                            side: Some(sides[((c >> 16) % 3) as usize]),
                            depth: Some(depths[((c >> 24) % 3) as usize]),
                        })
                    })
                    .collect();
                let obs = Observation {
                    pairs,
                    landmarks_seen: ((r >> 8) % 4) as usize,
                    seen_mask: (r >> 16) % 8,
                    views: Vec::new(),
                };
                f.update(&obs);
            }
            _ => {
                if (r >> 8).is_multiple_of(4096) {
                    f.reset();
                } else {
                    f.predict(Some(0.01));
                }
            }
        }
        let belief = f.belief();
        let mut sum = 0.0;
        for &b in belief {
            assert!(b.is_finite() && b >= 0.0, "step {step}: {belief:?}");
            sum += b;
        }
        assert!((sum - 1.0).abs() < 1e-9, "step {step}: sums to {sum}");
    }
}
