//! Evaluation of localisation runs: the paper's tables (Santos et al. 2016, §7, Tables 1–3).
//!
//! Feed an [`Evaluation`] one frame at a time (the true region, each method's answer and the
//! number of landmarks detected), then compute a [`Report`]. The report gives its data as JSON
//! ([`Report::to_json`]); the crate `pqs-report` lays it out as the paper's text tables, CSV
//! and an SVG heat map of a confusion matrix.
//!
//! ## Definitions
//!
//! - A frame is *evaluated* when its true region is known (`Some` index of a region of the
//!   [`RegionSet`]). Frames in a negligible or unknown region (`None`, or an index out of range)
//!   are counted in [`Report::frames`] but excluded from every accuracy and share. (The
//!   localiser of `pqs replay` and `pqs experiment` gives a true pose in a negligible region
//!   the nearest mapped region, where the robot's body mostly is, before it gets here.)
//! - **Accuracy** is the share of evaluated frames whose output equals the true region. No
//!   answer (`None`) and an output index out of range are wrong.
//! - **Accuracy-n** also accepts an output that is a direct neighbour of the true region, i.e.
//!   listed in [`RegionSet::neighbours`] of the true region. Unlike the paper, which accepted
//!   only the neighbour in the robot's direction of motion, we do not know that direction and
//!   accept any neighbour; accuracy-n is therefore an upper bound of the paper's figure.
//! - Landmark counts are bucketed 0, 1, 2 and 3, the last meaning "3 or more".
//! - Accuracies are fractions in \[0, 1\]; a bucket with no frames has accuracy `None`
//!   (JSON `null`, text `-`, CSV empty), never NaN.
//! - Every accuracy carries a 95 % interval from a bootstrap over blocks of
//!   [`interval::BLOCK_FRAMES`] consecutive frames ([`interval::block_bootstrap`]): frames
//!   are correlated, so intervals over single frames would be too narrow. A block never spans
//!   two runs ([`Evaluation::start_run`]).

pub mod interval;
mod json;
mod seeds;

pub use interval::{Interval, SeedStats};
pub use seeds::{SeedSummary, SeedsReport};

// A tiny hand-made report for the tests here and in `pqs-report`.
#[doc(hidden)]
pub mod test_support;

/// Number of landmark-count buckets: 0, 1, 2 and "3 or more".
pub const OBJECT_BUCKETS: usize = 4;

/// Label of the confusion matrix's last column: frames with no (valid) answer.
pub const NONE_LABEL: &str = "none";

/// The regions being evaluated: their ids and, per region, its neighbours (indices into `ids`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RegionSet {
    /// Region ids, e.g. `"R1"`..`"RN"`; the index of an id is the region's index.
    pub ids: Vec<String>,
    /// Per region, the indices of its direct neighbours (missing entries mean no neighbours;
    /// out-of-range indices are ignored).
    pub neighbours: Vec<Vec<usize>>,
}

impl RegionSet {
    /// The mapped regions of a qualitative map, with their neighbours (through negligible
    /// regions included, as [`crate::RegionGraph`] has them).
    pub fn from_map(qmap: &roc_core::QualitativeMap) -> RegionSet {
        RegionSet {
            ids: qmap.mapped_regions().iter().map(|r| r.id.clone()).collect(),
            neighbours: crate::RegionGraph::from_map(qmap).adjacency(),
        }
    }

    /// Number of regions.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are no regions.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Whether `output` is listed as a direct neighbour of `region`.
    pub fn is_neighbour(&self, region: usize, output: usize) -> bool {
        self.neighbours
            .get(region)
            .is_some_and(|n| n.contains(&output))
    }
}

/// Counts of frames and of right answers over one bucket (all frames, one region, one
/// landmark count).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Score {
    /// Evaluated frames in the bucket.
    pub frames: u64,
    /// Frames whose output is the true region.
    pub correct: u64,
    /// Frames whose output is the true region or one of its neighbours.
    pub correct_n: u64,
}

impl Score {
    /// Share of frames answered with the true region; `None` when there are no frames.
    pub fn accuracy(&self) -> Option<f64> {
        share(self.correct, self.frames)
    }

    /// Share of frames answered with the true region or a neighbour; `None` when empty.
    pub fn accuracy_n(&self) -> Option<f64> {
        share(self.correct_n, self.frames)
    }

    fn add(&mut self, correct: bool, correct_n: bool) {
        self.frames += 1;
        self.correct += u64::from(correct);
        self.correct_n += u64::from(correct_n);
    }

    fn merge(&mut self, other: &Score) {
        self.frames += other.frames;
        self.correct += other.correct;
        self.correct_n += other.correct_n;
    }

    fn counts(&self) -> interval::BlockCounts {
        (self.frames, self.correct, self.correct_n)
    }
}

/// How many regions a perceptual procedure's answers tie over, per landmark-count bucket.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TieSets {
    /// Frames it answered (had evidence).
    pub answered: u64,
    /// Frames with no evidence.
    pub unanswered: u64,
    /// Sum over answered frames of the tie set's size.
    pub regions: u64,
}

impl TieSets {
    /// Mean regions per answer; `None` without answers.
    pub fn mean(&self) -> Option<f64> {
        share(self.regions, self.answered)
    }

    fn merge(&mut self, other: &TieSets) {
        self.answered += other.answered;
        self.unanswered += other.unanswered;
        self.regions += other.regions;
    }
}

/// 95 % intervals of a [`Score`]'s accuracy and accuracy-n (block bootstrap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreInterval {
    /// Interval of the accuracy.
    pub accuracy: Interval,
    /// Interval of the accuracy-n.
    pub accuracy_n: Interval,
}

impl ScoreInterval {
    /// The bootstrap interval over the blocks' scores; `None` when no block has a frame.
    fn of(blocks: impl Iterator<Item = Score>) -> Option<ScoreInterval> {
        let counts: Vec<interval::BlockCounts> = blocks.map(|b| b.counts()).collect();
        interval::block_bootstrap(&counts).map(|(accuracy, accuracy_n)| ScoreInterval {
            accuracy,
            accuracy_n,
        })
    }
}

/// A method's score over the frames with one landmark-count bucket (a row of Table 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectsScore {
    /// The bucket: 0, 1, 2, or 3 meaning "3 or more".
    pub objects: u8,
    /// Frames and right answers in the bucket.
    pub score: Score,
    /// 95 % intervals of its accuracies; `None` without frames.
    pub ci: Option<ScoreInterval>,
}

/// A method's score over the frames in one true region (a row of Table 2).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionScore {
    /// The region's id.
    pub region: String,
    /// Evaluated frames in the region per landmark-count bucket (0, 1, 2, ≥3).
    pub objects: [u64; OBJECT_BUCKETS],
    /// Frames and right answers in the region.
    pub score: Score,
    /// 95 % intervals of its accuracies; `None` without frames.
    pub ci: Option<ScoreInterval>,
}

impl RegionScore {
    /// Whether the region has fewer than [`interval::FEW_FRAMES`] evaluated frames (but
    /// some): its accuracy rests on about a second of driving.
    pub fn few_frames(&self) -> bool {
        (1..interval::FEW_FRAMES).contains(&self.score.frames)
    }
}

/// A confusion matrix: rows are true regions, columns the output regions plus [`NONE_LABEL`].
#[derive(Debug, Clone, PartialEq)]
pub struct Confusion {
    /// Row labels: the region ids.
    pub row_labels: Vec<String>,
    /// Column labels: the region ids, then [`NONE_LABEL`].
    pub labels: Vec<String>,
    /// Raw frame counts, `counts[true][output]`; the last column counts no (valid) answer.
    pub counts: Vec<Vec<u64>>,
    /// Row-normalised counts; a row with no frames is all zeros.
    pub rows: Vec<Vec<f64>>,
}

/// Everything computed for one method.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodReport {
    /// The method's name, as given to [`Evaluation::new`].
    pub name: String,
    /// Score over all evaluated frames.
    pub overall: Score,
    /// 95 % intervals of the overall accuracies; `None` without frames.
    pub overall_ci: Option<ScoreInterval>,
    /// Scores per landmark-count bucket 0, 1, 2, ≥3 (Table 3).
    pub by_objects: [ObjectsScore; OBJECT_BUCKETS],
    /// Scores per true region, in [`RegionSet`] order (Table 2).
    pub by_region: Vec<RegionScore>,
    /// The confusion matrix (Table 1).
    pub confusion: Confusion,
    /// Median distance from the true position to the centroid of the answer's region, m,
    /// over frames with a known position and an answer ([`Evaluation::record_at`]); `None`
    /// without them. The resolution that goes with the accuracy.
    pub median_distance: Option<f64>,
    /// Tie-set sizes per landmark-count bucket, for perceptual procedures whose tie sets
    /// were recorded ([`Evaluation::record_tie_set`]); `None` for the others.
    pub tie_sets: Option<[TieSets; OBJECT_BUCKETS]>,
}

impl MethodReport {
    /// Tie-set sizes over all evaluated frames, when recorded.
    pub fn tie_sets_overall(&self) -> Option<TieSets> {
        self.tie_sets.map(|b| {
            let mut t = TieSets::default();
            b.iter().for_each(|x| t.merge(x));
            t
        })
    }
}

/// The evaluation of a run: frame counts, landmark statistics and per-method results.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// All recorded frames.
    pub frames: u64,
    /// Frames whose true region is known.
    pub frames_evaluated: u64,
    /// Shares of evaluated frames with 0, 1, 2, ≥3 landmarks; all 0 when none was evaluated.
    pub objects_per_frame: [f64; OBJECT_BUCKETS],
    /// Region ids, in [`RegionSet`] order.
    pub regions: Vec<String>,
    /// Per region (in [`RegionSet`] order), evaluated frames per landmark-count bucket.
    pub objects_by_region: Vec<[u64; OBJECT_BUCKETS]>,
    /// Per method, in the order given to [`Evaluation::new`].
    pub methods: Vec<MethodReport>,
}

impl Report {
    /// The results of the method called `name` (the first, if names repeat).
    pub fn method(&self, name: &str) -> Option<&MethodReport> {
        self.methods.iter().find(|m| m.name == name)
    }

    /// Evaluated frames per landmark-count bucket (0, 1, 2, ≥3) over all regions.
    pub fn objects_total(&self) -> [u64; OBJECT_BUCKETS] {
        bucket_totals(&self.objects_by_region)
    }
}

/// Column sums of per-region bucket counts.
fn bucket_totals(rows: &[[u64; OBJECT_BUCKETS]]) -> [u64; OBJECT_BUCKETS] {
    let mut totals = [0u64; OBJECT_BUCKETS];
    for counts in rows {
        for (total, c) in totals.iter_mut().zip(counts) {
            *total += c;
        }
    }
    totals
}

/// Per-method accumulators.
#[derive(Debug, Clone)]
struct MethodTally {
    name: String,
    /// `confusion[true][output]`, last column = no (valid) answer.
    confusion: Vec<Vec<u64>>,
    /// `by_cell[true][bucket]`.
    by_cell: Vec<[Score; OBJECT_BUCKETS]>,
    /// Distances from the true position to the answer's centroid, m.
    distances: Vec<f32>,
    /// Per block of consecutive frames, its scores (for the bootstrap intervals).
    blocks: Vec<BlockTally>,
    /// Tie-set sizes, when recorded.
    tie_sets: Option<[TieSets; OBJECT_BUCKETS]>,
}

/// One block's scores: per landmark-count bucket, and per true region (sparse: a block of
/// a few seconds visits few regions).
#[derive(Debug, Clone, Default)]
struct BlockTally {
    buckets: [Score; OBJECT_BUCKETS],
    regions: Vec<(usize, Score)>,
}

impl BlockTally {
    fn add(&mut self, truth: usize, bucket: usize, correct: bool, correct_n: bool) {
        self.buckets[bucket].add(correct, correct_n);
        match self.regions.iter_mut().find(|(r, _)| *r == truth) {
            Some((_, s)) => s.add(correct, correct_n),
            None => {
                let mut s = Score::default();
                s.add(correct, correct_n);
                self.regions.push((truth, s));
            }
        }
    }

    fn overall(&self) -> Score {
        let mut s = Score::default();
        self.buckets.iter().for_each(|b| s.merge(b));
        s
    }
}

/// Accumulates frames for several named methods; [`Evaluation::report`] computes the tables.
#[derive(Debug, Clone)]
pub struct Evaluation {
    regions: RegionSet,
    frames: u64,
    /// Evaluated frames per true region and landmark-count bucket.
    region_objects: Vec<[u64; OBJECT_BUCKETS]>,
    methods: Vec<MethodTally>,
    /// Per region, its centroid `[x, y]` in m (empty: no distances).
    centroids: Vec<[f64; 2]>,
    /// Frames recorded into the current block; 0 when the next frame opens a new one.
    block_frames: u64,
}

impl Evaluation {
    /// An empty evaluation of `methods` (names should be distinct) over `regions`.
    pub fn new(regions: RegionSet, methods: &[&str]) -> Self {
        let n = regions.len();
        let methods = methods
            .iter()
            .map(|name| MethodTally {
                name: (*name).to_owned(),
                confusion: vec![vec![0; n + 1]; n],
                by_cell: vec![[Score::default(); OBJECT_BUCKETS]; n],
                distances: Vec::new(),
                blocks: Vec::new(),
                tie_sets: None,
            })
            .collect();
        Self {
            regions,
            frames: 0,
            region_objects: vec![[0; OBJECT_BUCKETS]; n],
            methods,
            centroids: Vec::new(),
            block_frames: 0,
        }
    }

    /// Records the size of method `method`'s tie set on the last frame recorded (`None`: no
    /// evidence), for perceptual procedures; frames of unknown truth are not counted.
    pub fn record_tie_set(
        &mut self,
        method: usize,
        true_region: Option<usize>,
        size: Option<usize>,
        objects: u8,
    ) {
        if true_region.is_none_or(|t| t >= self.regions.len()) {
            return;
        }
        let Some(tally) = self.methods.get_mut(method) else {
            return;
        };
        let bucket = usize::from(objects).min(OBJECT_BUCKETS - 1);
        let t = &mut tally.tie_sets.get_or_insert_with(Default::default)[bucket];
        match size {
            Some(n) => {
                t.answered += 1;
                t.regions += n as u64;
            }
            None => t.unanswered += 1,
        }
    }

    /// Marks the start of a new run: the bootstrap blocks of consecutive frames never span
    /// the gap between two runs.
    pub fn start_run(&mut self) {
        self.block_frames = 0;
    }

    /// Gives the regions' centroids (`[x, y]`, m, in [`RegionSet`] order), so
    /// [`Evaluation::record_at`] can measure how far each answer is from the truth.
    pub fn with_centroids(mut self, centroids: Vec<[f64; 2]>) -> Self {
        self.centroids = centroids;
        self
    }

    /// [`Evaluation::record`], with the true position (m) when known: each answer's
    /// distance from it to the answer's centroid is kept for the median.
    pub fn record_at(
        &mut self,
        true_region: Option<usize>,
        position: Option<[f64; 2]>,
        outputs: &[Option<usize>],
        objects: u8,
    ) {
        self.record(true_region, outputs, objects);
        let n = self.regions.len();
        let (Some(p), true) = (position, true_region.is_some_and(|t| t < n)) else {
            return;
        };
        for (k, tally) in self.methods.iter_mut().enumerate() {
            let output = outputs.get(k).copied().flatten();
            if let Some(c) = output.and_then(|o| self.centroids.get(o)) {
                tally
                    .distances
                    .push(((c[0] - p[0]).hypot(c[1] - p[1])) as f32);
            }
        }
    }

    /// Records one frame; `outputs[k]` is method k's answer.
    ///
    /// Never panics: a true region out of range counts as unknown (not evaluated), an output
    /// out of range counts as no answer, missing outputs count as no answer and extra outputs
    /// are ignored. `objects` ≥ 3 falls in the last bucket.
    pub fn record(&mut self, true_region: Option<usize>, outputs: &[Option<usize>], objects: u8) {
        self.frames += 1;
        // Blocks are consecutive frames in time, evaluated or not.
        let new_block = self.block_frames == 0;
        self.block_frames = (self.block_frames + 1) % interval::BLOCK_FRAMES;
        if new_block {
            self.methods
                .iter_mut()
                .for_each(|m| m.blocks.push(BlockTally::default()));
        }
        let n = self.regions.len();
        let Some(truth) = true_region.filter(|&t| t < n) else {
            return;
        };
        let bucket = usize::from(objects).min(OBJECT_BUCKETS - 1);
        self.region_objects[truth][bucket] += 1;
        for (k, tally) in self.methods.iter_mut().enumerate() {
            let output = outputs.get(k).copied().flatten().filter(|&o| o < n);
            let correct = output == Some(truth);
            let correct_n = correct || output.is_some_and(|o| self.regions.is_neighbour(truth, o));
            tally.confusion[truth][output.unwrap_or(n)] += 1;
            tally.by_cell[truth][bucket].add(correct, correct_n);
            if let Some(block) = tally.blocks.last_mut() {
                block.add(truth, bucket, correct, correct_n);
            }
        }
    }

    /// Computes the report over the frames recorded so far.
    pub fn report(&self) -> Report {
        let bucket_frames = bucket_totals(&self.region_objects);
        let frames_evaluated: u64 = bucket_frames.iter().sum();
        let objects_per_frame = bucket_frames.map(|c| share(c, frames_evaluated).unwrap_or(0.0));
        let methods = self.methods.iter().map(|m| self.method_report(m)).collect();
        Report {
            frames: self.frames,
            frames_evaluated,
            objects_per_frame,
            regions: self.regions.ids.clone(),
            objects_by_region: self.region_objects.clone(),
            methods,
        }
    }

    fn method_report(&self, tally: &MethodTally) -> MethodReport {
        let mut overall = Score::default();
        let mut by_bucket = [Score::default(); OBJECT_BUCKETS];
        let mut by_region = Vec::with_capacity(self.regions.len());
        // Each region's blocks: those that visited it, in order.
        let mut region_blocks: Vec<Vec<Score>> = vec![Vec::new(); self.regions.len()];
        for block in &tally.blocks {
            for &(r, s) in &block.regions {
                region_blocks[r].push(s);
            }
        }
        for (((id, cells), objects), blocks) in self
            .regions
            .ids
            .iter()
            .zip(&tally.by_cell)
            .zip(&self.region_objects)
            .zip(&region_blocks)
        {
            let mut region = Score::default();
            for (bucket, cell) in by_bucket.iter_mut().zip(cells) {
                bucket.merge(cell);
                region.merge(cell);
            }
            overall.merge(&region);
            by_region.push(RegionScore {
                region: id.clone(),
                objects: *objects,
                score: region,
                ci: ScoreInterval::of(blocks.iter().copied()),
            });
        }
        let by_objects = std::array::from_fn(|b| ObjectsScore {
            objects: u8::try_from(b).expect("bucket index < 4"),
            score: by_bucket[b],
            ci: ScoreInterval::of(tally.blocks.iter().map(|k| k.buckets[b])),
        });
        MethodReport {
            name: tally.name.clone(),
            overall,
            overall_ci: ScoreInterval::of(tally.blocks.iter().map(BlockTally::overall)),
            by_objects,
            by_region,
            confusion: self.confusion(&tally.confusion),
            median_distance: median(&tally.distances),
            tie_sets: tally.tie_sets,
        }
    }

    fn confusion(&self, counts: &[Vec<u64>]) -> Confusion {
        let mut labels = self.regions.ids.clone();
        labels.push(NONE_LABEL.to_owned());
        let rows = counts
            .iter()
            .map(|row| {
                let total: u64 = row.iter().sum();
                row.iter()
                    .map(|&c| share(c, total).unwrap_or(0.0))
                    .collect()
            })
            .collect();
        Confusion {
            row_labels: self.regions.ids.clone(),
            labels,
            counts: counts.to_vec(),
            rows,
        }
    }
}

/// The median (the lower middle value for an even count), `None` when empty.
fn median(values: &[f32]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    let mid = (v.len() - 1) / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    Some(f64::from(*m))
}

/// `part / whole`, or `None` when `whole` is 0.
fn share(part: u64, whole: u64) -> Option<f64> {
    (whole > 0).then(|| part as f64 / whole as f64)
}

#[cfg(test)]
mod tests {
    use super::test_support::{sample_regions, sample_report};
    use super::*;
    use proptest::prelude::*;

    const EPS: f64 = 1e-12;

    fn close(a: Option<f64>, b: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() < EPS)
    }

    #[test]
    fn intervals_come_from_blocks_of_consecutive_frames_within_a_run() {
        let mut e = Evaluation::new(sample_regions(), &["m"]);
        // One block right, one wrong: the bootstrap spans [0, 1] around 0.5.
        let block = interval::BLOCK_FRAMES as usize;
        for k in 0..2 * block {
            e.record(Some(0), &[Some(if k < block { 0 } else { 2 })], 2);
        }
        let m = &e.report().methods[0];
        let ci = m.overall_ci.expect("frames");
        assert_eq!((ci.accuracy.lo, ci.accuracy.hi), (0.0, 1.0));
        assert!(close(m.overall.accuracy(), 0.5));
        // A new run closes the block: 10 more right frames make a third block, so a
        // resample can now miss both long blocks and the interval still spans [0, 1].
        e.start_run();
        for _ in 0..10 {
            e.record(Some(0), &[Some(0)], 2);
        }
        let r = e.report();
        assert_eq!(r.methods[0].by_region[0].ci, r.methods[0].overall_ci);
        assert!(r.methods[0].by_region[1].ci.is_none(), "no frames in R2");
    }

    #[test]
    fn tie_sets_are_recorded_per_bucket_for_procedures_only() {
        let mut e = Evaluation::new(sample_regions(), &["pp", "pqs"]);
        for (size, objects) in [(Some(3), 2), (Some(1), 2), (None, 1), (Some(2), 3)] {
            e.record(Some(0), &[Some(0), Some(0)], objects);
            e.record_tie_set(0, Some(0), size, objects);
        }
        e.record_tie_set(0, None, Some(9), 2); // unknown truth: not counted
        let r = e.report();
        let t = r.methods[0].tie_sets.expect("recorded");
        assert_eq!(t[2].mean(), Some(2.0));
        assert_eq!((t[1].answered, t[1].unanswered), (0, 1));
        assert_eq!(
            r.methods[0].tie_sets_overall().and_then(|t| t.mean()),
            Some(2.0)
        );
        assert!(r.methods[1].tie_sets.is_none());
        let v = r.to_json();
        assert_eq!(v["modes"]["pp"]["overall"]["tie_set_mean"], 2.0);
        assert_eq!(v["modes"]["pp"]["overall"]["unanswered"], 1);
        assert!(v["modes"]["pqs"]["overall"].get("tie_set_mean").is_none());
    }

    #[test]
    fn counts_frames_and_excludes_unknown_truth() {
        let r = sample_report();
        assert_eq!(r.frames, 10);
        assert_eq!(r.frames_evaluated, 9);
        assert_eq!(r.regions, ["R1", "R2", "R3"]);
        assert_eq!(
            r.objects_by_region,
            [[1, 1, 1, 0], [0, 1, 1, 2], [0, 1, 1, 0]]
        );
        assert_eq!(r.objects_total(), [1, 3, 3, 2]);
        for m in &r.methods {
            assert_eq!(m.overall.frames, 9);
        }
    }

    #[test]
    fn objects_per_frame_shares() {
        let r = sample_report();
        let expected = [1.0 / 9.0, 3.0 / 9.0, 3.0 / 9.0, 2.0 / 9.0];
        for (got, want) in r.objects_per_frame.iter().zip(expected) {
            assert!((got - want).abs() < EPS, "{got} vs {want}");
        }
    }

    #[test]
    fn overall_accuracies() {
        let r = sample_report();
        let pp = r.method("pp").expect("pp");
        let pqs = r.method("pqs").expect("pqs");
        assert!(close(pp.overall.accuracy(), 3.0 / 9.0));
        assert!(close(pp.overall.accuracy_n(), 6.0 / 9.0));
        assert!(close(pqs.overall.accuracy(), 5.0 / 9.0));
        assert!(close(pqs.overall.accuracy_n(), 8.0 / 9.0));
        assert!(r.method("nope").is_none());
    }

    #[test]
    fn by_objects() {
        let r = sample_report();
        let frames: Vec<u64> = r.methods[0]
            .by_objects
            .iter()
            .map(|o| o.score.frames)
            .collect();
        assert_eq!(frames, [1, 3, 3, 2]);
        let pp: Vec<(u8, u64, u64)> = r.methods[0]
            .by_objects
            .iter()
            .map(|o| (o.objects, o.score.correct, o.score.correct_n))
            .collect();
        assert_eq!(pp, [(0, 0, 1), (1, 0, 0), (2, 2, 3), (3, 1, 2)]);
        let pqs: Vec<(u64, u64)> = r.methods[1]
            .by_objects
            .iter()
            .map(|o| (o.score.correct, o.score.correct_n))
            .collect();
        assert_eq!(pqs, [(0, 1), (1, 2), (3, 3), (1, 2)]);
        assert!(close(
            r.methods[1].by_objects[1].score.accuracy(),
            1.0 / 3.0
        ));
    }

    #[test]
    fn by_region() {
        let r = sample_report();
        let pp = &r.methods[0].by_region;
        assert_eq!(pp.len(), 3);
        assert_eq!(pp[0].region, "R1");
        assert_eq!(pp[0].objects, [1, 1, 1, 0]);
        assert_eq!(pp[1].objects, [0, 1, 1, 2]);
        assert_eq!(pp[2].objects, [0, 1, 1, 0]);
        let pp_counts: Vec<(u64, u64, u64)> = pp
            .iter()
            .map(|g| (g.score.frames, g.score.correct, g.score.correct_n))
            .collect();
        assert_eq!(pp_counts, [(3, 1, 2), (4, 1, 3), (2, 1, 1)]);
        let pqs_counts: Vec<(u64, u64, u64)> = r.methods[1]
            .by_region
            .iter()
            .map(|g| (g.score.frames, g.score.correct, g.score.correct_n))
            .collect();
        assert_eq!(pqs_counts, [(3, 2, 3), (4, 2, 3), (2, 1, 2)]);
        assert!(close(pp[1].score.accuracy_n(), 0.75));
    }

    #[test]
    fn confusion_counts_and_rows() {
        let r = sample_report();
        let pp = &r.methods[0].confusion;
        assert_eq!(pp.labels, ["R1", "R2", "R3", "none"]);
        assert_eq!(pp.row_labels, ["R1", "R2", "R3"]);
        // The out-of-range output 7 of frame 10 lands in the "none" column.
        assert_eq!(
            pp.counts,
            [vec![1, 1, 0, 1], vec![1, 1, 1, 1], vec![1, 0, 1, 0]]
        );
        assert_eq!(pp.rows[1], [0.25; 4]);
        let pqs = &r.methods[1].confusion;
        assert_eq!(
            pqs.counts,
            [vec![2, 1, 0, 0], vec![0, 2, 1, 1], vec![0, 1, 1, 0]]
        );
        assert!((pqs.rows[0][0] - 2.0 / 3.0).abs() < EPS);
    }

    #[test]
    fn empty_buckets_are_none() {
        let regions = RegionSet {
            ids: vec!["A".into(), "B".into()],
            neighbours: vec![],
        };
        let mut e = Evaluation::new(regions, &["m"]);
        let r = e.report();
        assert_eq!(r.frames_evaluated, 0);
        assert_eq!(r.objects_per_frame, [0.0; 4]);
        assert_eq!(r.methods[0].overall.accuracy(), None);
        e.record(Some(0), &[Some(0)], 2);
        e.record(None, &[Some(1)], 0);
        let r = e.report();
        let m = &r.methods[0];
        assert_eq!(m.overall.accuracy(), Some(1.0));
        assert_eq!(m.by_objects[0].score.accuracy(), None);
        assert_eq!(m.by_objects[2].score.accuracy(), Some(1.0));
        assert_eq!(m.by_region[1].score.accuracy_n(), None);
        assert_eq!(m.confusion.rows[1], [0.0; 3]);
    }

    #[test]
    fn out_of_range_never_panics() {
        let regions = RegionSet {
            ids: vec!["A".into()],
            neighbours: vec![vec![5, 0]],
        };
        let mut e = Evaluation::new(regions, &["a", "b"]);
        e.record(Some(3), &[Some(0), Some(0)], 1); // unknown truth
        e.record(Some(0), &[Some(9)], 255); // bad output, missing output
        e.record(Some(0), &[Some(0), Some(0), Some(0)], 0); // extra output
        let r = e.report();
        assert_eq!((r.frames, r.frames_evaluated), (3, 2));
        assert_eq!(r.methods[0].overall.correct, 1);
        assert_eq!(r.methods[1].overall.correct, 1);
        assert_eq!(r.methods[0].confusion.counts, [vec![1, 1]]);
        assert_eq!(r.methods[0].by_objects[3].score.frames, 1);

        let mut empty = Evaluation::new(RegionSet::default(), &[]);
        empty.record(Some(0), &[Some(0)], 1);
        let r = empty.report();
        assert_eq!((r.frames, r.frames_evaluated), (1, 0));

        let mut no_method = Evaluation::new(sample_regions(), &[]);
        no_method.record(Some(0), &[], 1);
        assert_eq!(no_method.report().frames_evaluated, 1);
    }

    /// A random frame: true region, outputs, landmarks.
    type RandomFrame = (Option<usize>, Vec<Option<usize>>, u8);
    /// Regions, neighbour lists, methods and frames.
    type RandomRun = (usize, Vec<Vec<usize>>, usize, Vec<RandomFrame>);

    /// Runs over up to `max_regions` regions with indices (truth, outputs, neighbours) that
    /// may be out of range, and landmark counts over all of `u8`.
    fn records(max_regions: usize) -> impl Strategy<Value = RandomRun> {
        (1..=max_regions, 1usize..=3).prop_flat_map(|(n, m)| {
            let neighbours = prop::collection::vec(prop::collection::vec(0..n + 2, 0..4), 0..=n);
            let frame = (
                prop::option::of(0..n + 2),
                prop::collection::vec(prop::option::of(0..n + 2), 0..=m + 1),
                any::<u8>(),
            );
            (
                Just(n),
                neighbours,
                Just(m),
                prop::collection::vec(frame, 0..60),
            )
        })
    }

    proptest! {
        #[test]
        fn invariants((n, neighbours, m, frames) in records(6)) {
            let regions = RegionSet {
                ids: (1..=n).map(|i| format!("R{i}")).collect(),
                neighbours,
            };
            let names: Vec<String> = (0..m).map(|k| format!("m{k}")).collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let mut e = Evaluation::new(regions, &names);
            for (truth, outputs, objects) in &frames {
                e.record(*truth, outputs, *objects);
            }
            let r = e.report();
            prop_assert_eq!(r.frames, frames.len() as u64);
            prop_assert!(r.frames_evaluated <= r.frames);
            let total: f64 = r.objects_per_frame.iter().sum();
            if r.frames_evaluated > 0 {
                prop_assert!((total - 1.0).abs() < 1e-9);
            } else {
                prop_assert_eq!(total, 0.0);
            }
            for method in &r.methods {
                let scores = std::iter::once(&method.overall)
                    .chain(method.by_objects.iter().map(|o| &o.score))
                    .chain(method.by_region.iter().map(|g| &g.score));
                for s in scores {
                    if let (Some(a), Some(an)) = (s.accuracy(), s.accuracy_n()) {
                        prop_assert!((0.0..=1.0).contains(&a));
                        prop_assert!((0.0..=1.0).contains(&an));
                        prop_assert!(an >= a);
                    } else {
                        prop_assert_eq!(s.frames, 0);
                        prop_assert!(s.accuracy().is_none() && s.accuracy_n().is_none());
                    }
                }
                for row in &method.confusion.rows {
                    prop_assert_eq!(row.len(), n + 1);
                    let sum: f64 = row.iter().sum();
                    prop_assert!(sum == 0.0 || (sum - 1.0).abs() < 1e-9, "row sum {}", sum);
                }
                prop_assert_eq!(method.overall.frames, r.frames_evaluated);
            }
        }
    }
}
