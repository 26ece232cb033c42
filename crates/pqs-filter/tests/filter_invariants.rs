//! The belief stays finite and sums to 1 whatever the inputs.

use pqs_filter::{Filter, Mode, Observation, PairObservation, RegionGraph};
use proptest::prelude::*;
use roc_core::{Depth, Occlusion, QualitativeMap, Side, synthetic::random_boxes_map};

#[derive(Debug, Clone)]
enum Input {
    Likelihood(Vec<f64>),
    Predict(Option<f64>),
    Observe(Vec<Option<(u8, u8, u8)>>),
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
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
                        };
                        f.update(&obs);
                    }
                    Input::Reset => f.reset(),
                }
                check(f.belief())?;
            }
            Ok::<(), TestCaseError>(())
        })?;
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
