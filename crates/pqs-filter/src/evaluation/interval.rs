//! 95 % intervals for accuracies: a block bootstrap over frames, and Student's t over seeds.
//!
//! Frames at 30 Hz are far from independent: a filter that is wrong stays wrong for seconds,
//! so an interval that treats frames as independent trials (Wilson, normal) is several times
//! too narrow. The bootstrap here resamples whole blocks of consecutive frames (10 s by
//! default, never across a run boundary), which keeps the correlation inside a block.

use roc_core::synthetic::SplitMix64;
use serde::Serialize;

/// Frames per bootstrap block: 10 s at 30 Hz. A filter's errors persist for a few seconds;
/// blocks several times longer than that make the blocks close to independent.
pub const BLOCK_FRAMES: u64 = 300;

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 2000;

/// A region row of Table 2 with fewer evaluated frames than this is flagged: its accuracy
/// rests on about a second of driving.
pub const FEW_FRAMES: u64 = 30;

/// A closed interval of fractions in \[0, 1\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// Whether `x` lies in the interval (ends included).
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// Frames and right answers in one block: `(frames, correct, correct_n)`.
pub type BlockCounts = (u64, u64, u64);

/// The 95 % percentile intervals of accuracy and accuracy-n from a bootstrap over `blocks`
/// (each block's frames, right answers and right-or-neighbour answers): [`RESAMPLES`]
/// resamples of as many blocks, drawn with replacement, each giving Σ right / Σ frames. A
/// resample with no frames is skipped. `None` when fewer than two blocks have frames: one
/// block resamples only to itself, a zero-width interval where the uncertainty is largest.
/// Deterministic: the draws come from a fixed seed, so a report is reproducible.
pub fn block_bootstrap(blocks: &[BlockCounts]) -> Option<(Interval, Interval)> {
    let blocks: Vec<BlockCounts> = blocks.iter().copied().filter(|b| b.0 > 0).collect();
    let k = blocks.len();
    if k < 2 {
        return None;
    }
    let mut rng = SplitMix64::new(0x0b00_7579_a9c1);
    let (mut acc, mut acc_n) = (Vec::with_capacity(RESAMPLES), Vec::with_capacity(RESAMPLES));
    for _ in 0..RESAMPLES {
        let (mut f, mut c, mut n) = (0u64, 0u64, 0u64);
        for _ in 0..k {
            // Lemire's multiply-shift: uniform in 0..k, bias below 2⁻⁵⁰ for k < 2¹⁴.
            let b = blocks[((u128::from(rng.next_u64()) * k as u128) >> 64) as usize];
            f += b.0;
            c += b.1;
            n += b.2;
        }
        if f > 0 {
            acc.push(c as f64 / f as f64);
            acc_n.push(n as f64 / f as f64);
        }
    }
    Some((
        percentile_interval(&mut acc)?,
        percentile_interval(&mut acc_n)?,
    ))
}

/// The 2.5th and 97.5th percentiles (nearest rank) of `values`; `None` when empty.
fn percentile_interval(values: &mut [f64]) -> Option<Interval> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let rank = (q * values.len() as f64).ceil() as usize;
        values[rank.clamp(1, values.len()) - 1]
    };
    Some(Interval {
        lo: at(0.025),
        hi: at(0.975),
    })
}

/// Mean, sample standard deviation, minimum, maximum and the 95 % Student-t interval of the
/// mean of independent per-seed values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedStats {
    /// Number of seeds with a value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator); 0 for one seed.
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// mean ± t(0.975, n − 1) · sd / √n, clamped to \[0, 1\]; `None` for a single seed.
    pub ci95: Option<Interval>,
}

impl SeedStats {
    /// The statistics of `values` (seeds whose bucket had no frame are left out by the
    /// caller); `None` when empty.
    pub fn of(values: &[f64]) -> Option<SeedStats> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let ci95 = (n > 1).then(|| {
            let half = t_975(n - 1) * sd / (n as f64).sqrt();
            Interval {
                lo: (mean - half).max(0.0),
                hi: (mean + half).min(1.0),
            }
        });
        Some(SeedStats {
            n,
            mean,
            sd,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ci95,
        })
    }
}

/// The 97.5th percentile of Student's t with `df` degrees of freedom (table to 30, then the
/// normal's 1.96 as the limit is approached).
fn t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[df - 1],
        31..=60 => 2.000,
        61..=120 => 1.980,
        _ => 1.960,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_blocks_give_a_point_interval() {
        let (a, n) = block_bootstrap(&[(300, 240, 297); 12]).expect("frames");
        assert_eq!((a.lo, a.hi), (0.8, 0.8));
        assert_eq!((n.lo, n.hi), (0.99, 0.99));
    }

    #[test]
    fn one_right_and_one_wrong_block_span_everything() {
        // Two equal blocks, all right and all wrong: a resample holds 0, 1 or 2 right blocks
        // with probability 1/4, 1/2, 1/4, so the 2.5th and 97.5th percentiles are 0 and 1.
        let (a, _) = block_bootstrap(&[(100, 100, 100), (100, 0, 0)]).expect("frames");
        assert_eq!((a.lo, a.hi), (0.0, 1.0));
    }

    #[test]
    fn independent_blocks_match_the_normal_interval() {
        // 400 blocks of one frame each, 300 right: the bootstrap of a proportion of
        // independent trials is close to p ± 1.96 √(p(1 − p)/n) = 0.75 ± 0.0424.
        let mut blocks = vec![(1, 1, 1); 300];
        blocks.extend(vec![(1, 0, 0); 100]);
        let (a, _) = block_bootstrap(&blocks).expect("frames");
        assert!((a.lo - 0.7076).abs() < 0.01, "{a:?}");
        assert!((a.hi - 0.7924).abs() < 0.01, "{a:?}");
    }

    #[test]
    fn no_frames_no_interval() {
        assert!(block_bootstrap(&[]).is_none());
        assert!(block_bootstrap(&[(0, 0, 0)]).is_none());
    }

    #[test]
    fn one_block_gives_no_interval_not_a_point() {
        // Regression: a 300-frame log (one 10-s block) printed "98.3–98.3".
        assert!(block_bootstrap(&[(300, 295, 300)]).is_none());
        assert!(block_bootstrap(&[(300, 295, 300), (0, 0, 0)]).is_none());
        assert!(block_bootstrap(&[(300, 295, 300), (10, 5, 10)]).is_some());
    }

    #[test]
    fn seed_stats_by_hand() {
        let s = SeedStats::of(&[0.8, 0.9, 1.0]).expect("values");
        assert!((s.mean - 0.9).abs() < 1e-12);
        assert!((s.sd - 0.1).abs() < 1e-12);
        assert_eq!((s.min, s.max), (0.8, 1.0));
        // 0.9 ± 4.303 · 0.1 / √3 = 0.9 ± 0.2484, clamped to [0, 1].
        let ci = s.ci95.expect("two or more seeds");
        assert!((ci.lo - 0.6516).abs() < 1e-3, "{ci:?}");
        assert_eq!(ci.hi, 1.0);
        assert!(SeedStats::of(&[0.5]).expect("one").ci95.is_none());
        assert!(SeedStats::of(&[]).is_none());
    }
}
