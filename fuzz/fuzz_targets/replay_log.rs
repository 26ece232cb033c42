//! Any bytes as an MCAP log through the whole replay path (reader, roles, CDR, perception,
//! PP, the region filters, evaluation), on the embedded three-box map derived once: damage ends
//! the walk with an error, never a panic, and the beliefs stay finite and sum to 1.
#![cfg_attr(not(test), no_main)]

use std::sync::{Arc, OnceLock};

use libfuzzer_sys::fuzz_target;
use pqs_engine::LocalizerOptions;
use pqs_filter::Mode;
use pqs_log::LogReader;
use pqs_log::replay::{Replay, ReplayOptions};
use roc_core::{Map, QualitativeMap};

fn qmap() -> Arc<QualitativeMap> {
    static QMAP: OnceLock<Arc<QualitativeMap>> = OnceLock::new();
    QMAP.get_or_init(|| {
        let map = Map::from_toml(roc_core::THREE_BOXES_TOML).expect("embedded map");
        Arc::new(QualitativeMap::derive(map).expect("embedded map derives"))
    })
    .clone()
}

fuzz_target!(|data: &[u8]| check(data));

fn check(data: &[u8]) {
    let options = ReplayOptions {
        qmap: Some(qmap()),
        // The region filters: the particle trackers cost ~100 ms an input under ASan, which
        // starves the search (9 inputs/s); the adversarial-steps filter test (10^7 steps with
        // PQS_DEEP_TESTS) and the replay tests cover them.
        localizer: LocalizerOptions {
            modes: vec![Mode::Paper, Mode::Soft, Mode::Odometry, Mode::Recovery],
            ..LocalizerOptions::default()
        },
        ..ReplayOptions::default()
    };
    let Ok(mut replay) = Replay::new(options) else {
        return;
    };
    let mut reader = LogReader::new(data);
    let _ = reader.visit(|record, _| replay.feed(&record).is_ok());
    let _ = replay.finish();
    for k in 0..replay.modes().len() {
        if let Some(belief) = replay.belief(k) {
            let sum: f64 = belief.iter().sum();
            assert!(belief.iter().all(|p| p.is_finite() && *p >= 0.0));
            assert!((sum - 1.0).abs() < 1e-6, "belief sums to {sum}");
        }
    }
    let _ = replay.report();
}

#[cfg(test)]
mod tests {
    /// Not a log, an empty one, and an MCAP header followed by garbage: errors, not panics.
    #[test]
    fn damaged_logs_end_without_a_panic() {
        const MAGIC: &[u8] = b"\x89MCAP0\r\n";
        super::check(&[]);
        super::check(b"not a log");
        super::check(MAGIC);
        let mut garbage = MAGIC.to_vec();
        garbage.extend((0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8));
        super::check(&garbage);
    }
}
