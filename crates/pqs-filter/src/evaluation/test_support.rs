//! A tiny hand-made run shared by the evaluation tests.
//!
//! Regions R1 – R2 – R3 in a chain; methods "pp" and "pqs"; ten frames, one with an unknown
//! true region and one with an out-of-range output. Expected (over the 9 evaluated frames):
//! pp 3/9, pp-n 6/9, pqs 5/9, pqs-n 8/9; landmarks per frame 1/3/3/2.

use super::{Evaluation, RegionSet, Report};

/// One frame: true region, (pp, pqs) outputs, landmarks detected.
pub type Frame = (Option<usize>, [Option<usize>; 2], u8);

/// The chain R1 ~ R2 ~ R3.
pub fn sample_regions() -> RegionSet {
    RegionSet {
        ids: vec!["R1".into(), "R2".into(), "R3".into()],
        neighbours: vec![vec![1], vec![0, 2], vec![1]],
    }
}

/// The ten frames.
pub fn sample() -> Vec<Frame> {
    vec![
        (Some(0), [Some(0), Some(0)], 2),
        (Some(0), [None, Some(0)], 1),
        (Some(0), [Some(1), Some(1)], 0),
        (Some(1), [Some(1), Some(1)], 3),
        (Some(1), [Some(2), Some(1)], 2),
        (Some(1), [Some(0), Some(2)], 5),
        (Some(2), [Some(2), Some(2)], 2),
        (Some(2), [Some(0), Some(1)], 1),
        (None, [Some(0), Some(0)], 2),
        (Some(1), [Some(7), None], 1),
    ]
}

/// The report of [`sample`].
pub fn sample_report() -> Report {
    let mut e = Evaluation::new(sample_regions(), &["pp", "pqs"]);
    for (truth, outputs, objects) in sample() {
        e.record(truth, &outputs, objects);
    }
    e.report()
}
