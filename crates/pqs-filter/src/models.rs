//! The filter's models: the image model P(E|S) of the paper (a discretised Gaussian over
//! graph distance), the sparse transition model P(S'|S), and the relation-confusion model
//! of soft evidence.

use roc_core::neighbourhood::occlusion_distance;
use roc_core::{Depth, PairRelation, Side};

use crate::graph::RegionGraph;
use crate::observation::{Observation, PairObservation};

/// P(E = e | S = i) = g(d(i, e)) / Z, g(d) = exp(−d² / 2σ²) with d in hops, cut at ⌈3σ⌉ hops
/// (beyond it the value of the first hop past the cut), and one constant Z for the whole
/// matrix: the largest row sum Σ_e g(d(i, e)). Every region names itself with the same
/// probability 1 / Z. The model serves only as a likelihood over states for the evidence PP
/// gives, so Z cancels in the update and the rest of a row's mass is left unmodelled.
///
/// The paper asks for "a N × N matrix that shows high probability values on the main diagonal
/// and a fast decrease in value the further the matrix entry is from the main diagonal", and
/// says of the transition matrix alone that its "entries … are normalised by rows" (both §6.2).
/// Normalising each row of the image model to 1 as well divides region i's likelihoods by the
/// size of its neighbourhood, so "PP says R" becomes likelier in the neighbours of a region
/// with many than in R itself, and PQS answers a neighbour where PP is right: on the three
/// boxes under observable relations it put paper-mode PQS 5 points below PP with two landmarks
/// in view (16.8 against 21.9 %, seeds 1–10 of the paper's loops; the README's "Paper mode's
/// image model" has the measurement and the options tried).
#[derive(Debug, Clone)]
pub struct ImageModel {
    /// Per evidence region e: `(state i, g(d(i, e)) − floor)` for i within the cut.
    balls: Vec<Vec<(u32, f64)>>,
    /// g beyond the cut.
    floor: f64,
    /// 1 / Z.
    scale: f64,
    /// For small maps, every evidence's likelihood vector precomputed: `dense[e·N + i]`.
    dense: Option<Vec<f64>>,
}

/// Maps up to this many regions keep the image model as a dense N × N table.
const DENSE_IMAGE_MODEL_MAX: usize = 1024;

impl ImageModel {
    /// Builds the model for σ (hops, > 0).
    pub fn new(graph: &RegionGraph, sigma: f64) -> ImageModel {
        let sigma = if sigma.is_finite() && sigma > 0.0 {
            sigma
        } else {
            1.0
        };
        let cut = (3.0 * sigma).ceil() as u32;
        let g = |d: u32| (-((d * d) as f64) / (2.0 * sigma * sigma)).exp();
        let floor = g(cut + 1);
        let n = graph.len();
        let balls: Vec<Vec<(u32, f64)>> = (0..n)
            .map(|e| {
                graph
                    .ball(e, cut)
                    .into_iter()
                    .map(|(i, d)| (i as u32, g(d) - floor))
                    .collect()
            })
            .collect();
        // The graph is undirected, so d(i, e) = d(e, i): row sums from the same balls.
        let mut row = vec![floor * n as f64; n];
        for ball in &balls {
            for &(i, w) in ball {
                row[i as usize] += w;
            }
        }
        let z = row.into_iter().fold(0.0, f64::max);
        let mut model = ImageModel {
            balls,
            floor,
            scale: if z > 0.0 { 1.0 / z } else { 1.0 },
            dense: None,
        };
        if n <= DENSE_IMAGE_MODEL_MAX {
            let mut dense = vec![0.0; n * n];
            for e in 0..n {
                model.likelihood(&[e], &mut dense[e * n..(e + 1) * n]);
            }
            model.dense = Some(dense);
        }
        model
    }

    /// The likelihood vector of a single evidence region, when the model is dense.
    pub fn dense_likelihood(&self, evidence: usize) -> Option<&[f64]> {
        // One ball per region.
        let n = self.balls.len();
        self.dense
            .as_ref()
            .and_then(|d| d.get(evidence * n..(evidence + 1) * n))
    }

    /// Writes P(E | S = i) for every state i into `out`, for evidence = the tie set `evidence`
    /// (the mean of the likelihoods of its members).
    pub fn likelihood(&self, evidence: &[usize], out: &mut [f64]) {
        let m = evidence.len().max(1) as f64;
        out.fill(self.floor * self.scale);
        let w_scale = self.scale / m;
        for &e in evidence {
            if let Some(ball) = self.balls.get(e) {
                for &(i, w) in ball {
                    out[i as usize] += w * w_scale;
                }
            }
        }
    }
}

/// P(S' | S) from the map: a region is left at a rate proportional to its perimeter over its
/// area per metre travelled (the larger the region, the likelier to stay); leaving mass goes
/// to neighbours in proportion to the shared boundary, and a share `second_ring` of it on to
/// their neighbours (graceful decay to farther regions), never straight back. Rows sum to 1 by
/// construction. A step costs O(N · degree): the second ring is passed on through the first
/// ring, not summed over its O(N · degree²) entries.
#[derive(Debug, Clone)]
pub struct TransitionModel {
    /// Per region: leaving rate per metre travelled, 1/m.
    rate: Vec<f64>,
    /// CSR rows: where the leaving mass of region i goes (shares sum to 1 per row).
    row_start: Vec<u32>,
    cols: Vec<u32>,
    shares: Vec<f64>,
    /// The same step factored through the first ring, for [`TransitionModel::predict_with`].
    rings: TwoRings,
}

impl TransitionModel {
    /// Builds the model; `second_ring` in `[0, 1)` is the share of leaving mass passed one
    /// region further.
    pub fn new(graph: &RegionGraph, second_ring: f64) -> TransitionModel {
        let n = graph.len();
        let second_ring = second_ring.clamp(0.0, 0.99);
        let rate = (0..n)
            .map(|i| {
                let a = graph.areas[i].max(1e-6);
                graph.perimeter(i) / (std::f64::consts::PI * a)
            })
            .collect();
        let (mut row_start, mut cols, mut shares) = (vec![0u32], Vec::new(), Vec::new());
        let mut acc: std::collections::BTreeMap<usize, f64> = std::collections::BTreeMap::new();
        for i in 0..n {
            acc.clear();
            let first = &graph.neighbours[i];
            let total: f64 = first.iter().map(|(_, l)| l).sum();
            if total > 0.0 {
                for &(j, l) in first {
                    let p = l / total;
                    *acc.entry(j).or_default() += (1.0 - second_ring) * p;
                    let t2 = onward_boundary(graph, j, i);
                    if t2 > 0.0 {
                        for &(k, l2) in graph.neighbours[j].iter().filter(|(k, _)| *k != i) {
                            *acc.entry(k).or_default() += second_ring * p * l2 / t2;
                        }
                    } else {
                        *acc.entry(j).or_default() += second_ring * p;
                    }
                }
            }
            for (&j, &p) in &acc {
                cols.push(j as u32);
                shares.push(p);
            }
            row_start.push(cols.len() as u32);
        }
        TransitionModel {
            rate,
            row_start,
            cols,
            shares,
            rings: TwoRings::new(graph, second_ring),
        }
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.rate.len()
    }

    /// True when there are no states.
    pub fn is_empty(&self) -> bool {
        self.rate.is_empty()
    }

    /// The probability of leaving region i while travelling `distance` m.
    pub fn leave_probability(&self, i: usize, distance: f64) -> f64 {
        1.0 - (-self.rate[i] * distance.max(0.0)).exp()
    }

    /// The factors of a step of `distance` m for [`TransitionModel::predict_with`]: per region
    /// the probability of leaving it (0 for isolated regions), then per region the probability
    /// of staying (1 − leaving), then a 0 (2N + 1 values).
    pub fn step_factors(&self, distance: f64, out: &mut Vec<f64>) {
        let d = distance.max(0.0);
        let n = self.rate.len();
        out.clear();
        out.extend((0..n).map(|i| {
            if self.row_start[i] == self.row_start[i + 1] {
                0.0
            } else {
                1.0 - (-self.rate[i] * d).exp()
            }
        }));
        out.extend_from_within(..n);
        out[n..].iter_mut().for_each(|l| *l = 1.0 - *l);
        out.push(0.0);
    }

    /// Prediction: `out = Tᵀ · belief` for a step of `distance` metres (tests and one-off
    /// use: it allocates its scratch, 2¹⁶ values on maps that take 16-bit indices; a filter
    /// keeps its own through [`TransitionModel::predict_with`]).
    pub fn predict(&self, belief: &[f64], distance: f64, out: &mut [f64]) {
        let mut factors = Vec::new();
        self.step_factors(distance, &mut factors);
        self.predict_with(belief, &factors, &mut Vec::new(), out);
    }

    /// Prediction with the factors of [`TransitionModel::step_factors`] (cached by the filter
    /// while the step length does not change); `masses` is scratch space reused between calls.
    /// Equal to [`TransitionModel::row`]'s rows scattered, up to rounding (the second ring's
    /// mass is summed per first-ring region, then passed on).
    pub fn predict_with(
        &self,
        belief: &[f64],
        factors: &[f64],
        masses: &mut Vec<f64>,
        out: &mut [f64],
    ) {
        self.rings.predict(belief, factors, masses, out);
    }

    /// Row `i` of the transition matrix for the factors of [`TransitionModel::step_factors`],
    /// written into `row` (N entries): exactly the staying probability and leaving probability
    /// × share of the CSR entries (small maps keep these rows as a dense matrix).
    pub fn row(&self, i: usize, factors: &[f64], row: &mut [f64]) {
        let n = self.rate.len();
        row.fill(0.0);
        row[i] = factors[n + i];
        let (s, e) = (self.row_start[i] as usize, self.row_start[i + 1] as usize);
        for k in s..e {
            row[self.cols[k] as usize] = factors[i] * self.shares[k];
        }
    }

    /// The non-zero entries `(from, to, probability)` for a step of `distance` m (benchmarks).
    pub fn triplets(&self, distance: f64) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::with_capacity(self.rate.len() + self.cols.len());
        for i in 0..self.rate.len() {
            let (s, e) = (self.row_start[i] as usize, self.row_start[i + 1] as usize);
            let leave = if s == e {
                0.0
            } else {
                self.leave_probability(i, distance)
            };
            out.push((i, i, 1.0 - leave));
            out.extend((s..e).map(|k| (i, self.cols[k] as usize, leave * self.shares[k])));
        }
        out
    }

    /// The transition matrix as dense rows (tests, the learned model's prior and the NumPy
    /// benchmark).
    pub fn dense(&self, distance: f64) -> Vec<Vec<f64>> {
        let n = self.len();
        let mut factors = Vec::new();
        self.step_factors(distance, &mut factors);
        (0..n)
            .map(|i| {
                let mut row = vec![0.0; n];
                self.row(i, &factors, &mut row);
                row
            })
            .collect()
    }
}

/// The shared boundary of region `k` with its neighbours other than `from`, m: where the
/// second ring spreads what reached `k` from `from`.
fn onward_boundary(graph: &RegionGraph, k: usize, from: usize) -> f64 {
    graph.neighbours[k]
        .iter()
        .filter(|(j, _)| *j != from)
        .map(|(_, l)| l)
        .sum()
}

/// The prediction in two gathers over the first ring. With `m_i` region i's moving mass,
/// `L_i` its boundary, `l_ik` a shared boundary, `σ` the second-ring share and
/// `q_ik = σ·l_ik / (L_i · Σ_{j≠i} l_kj)`:
/// - `A_k = Σ_i m_i·q_ik`, the second-ring mass reaching k (the forward gather);
/// - `C_k = (1 − σ)·m_k / L_k + A_k`, what k passes on per metre of boundary;
/// - `out_j = (s_j − λ_j·Σ_k l_kj·q_jk)·b_j + Σ_k l_kj·C_k` (the spread gather; `s_j`, `λ_j`
///   the probabilities of staying and leaving), the subtracted term the mass that would come
///   straight back; where k has no neighbour but i, the second-ring share stays in k, an entry
///   of its own.
///
/// About 2·E gathered entries (E directed edges; each region's staying mass starts its sum
/// instead) where the transition matrix has E + N + ring-two entries: 4,240 instead of 7,300
/// on `warehouse_24`.
#[derive(Debug, Clone, Default)]
struct TwoRings {
    /// `(1 − σ) / L_k` per region (0 for isolated regions).
    direct: Vec<f64>,
    /// `Σ_k l_kj·q_jk` per region j: the share of its moving mass that would come back.
    back: Vec<f64>,
    /// The two gathers, with the narrowest indices that hold every mass index.
    gathers: Gathers,
}

/// The prediction's gathers: `forward`, by destination k, `(i, q_ik)` over moving masses;
/// `spread`, by destination j, over `[moving | 0 | staying | C | unused]`: any second ring
/// staying in j, its staying mass `N + 1 + j` and `(2N + 1 + k, l_kj)`.
#[derive(Debug, Clone)]
enum Gathers {
    /// Every index below 2¹⁶ (N ≤ 21,845): 16-bit indices into a 2¹⁶-entry buffer, where
    /// no index needs a bounds check or a mask (4 of the 21 instructions per four entries).
    Narrow {
        forward: Gather<u16>,
        spread: Gather<u16>,
    },
    /// Larger maps: 32-bit indices masked to a power of two.
    Wide {
        forward: Gather<u32>,
        spread: Gather<u32>,
    },
}

impl Default for Gathers {
    fn default() -> Gathers {
        Gathers::Wide {
            forward: Gather::default(),
            spread: Gather::default(),
        }
    }
}

/// Entries of the narrow gathers' mass buffer: every `u16` indexes it.
const NARROW_MASSES: usize = 1 << 16;

impl TwoRings {
    fn new(graph: &RegionGraph, second_ring: f64) -> TwoRings {
        TwoRings::with_indices(graph, second_ring, 3 * graph.len() < NARROW_MASSES)
    }

    /// With 16-bit indices when `narrow` (every mass index must fit), else 32-bit.
    fn with_indices(graph: &RegionGraph, second_ring: f64, narrow: bool) -> TwoRings {
        let n = graph.len();
        debug_assert!(
            !narrow || 3 * n < NARROW_MASSES,
            "{n} regions need 32-bit indices"
        );
        let boundary: Vec<f64> = (0..n).map(|i| graph.perimeter(i)).collect();
        let mut forward: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        let mut spread: Vec<Vec<(u32, f64)>> =
            (0..n).map(|j| vec![((n + 1 + j) as u32, 1.0)]).collect();
        let mut back = vec![0.0; n];
        for i in 0..n {
            if boundary[i] <= 0.0 {
                continue;
            }
            for &(k, l) in &graph.neighbours[i] {
                let p = l / boundary[i];
                // i's first-ring and passed-on mass reach k's neighbours through C_i.
                spread[k].push(((2 * n + 1 + i) as u32, l));
                let t2 = onward_boundary(graph, k, i);
                if t2 > 0.0 {
                    let q = second_ring * p / t2;
                    forward[k].push((i as u32, q));
                    back[i] += l * q;
                } else {
                    spread[k].push((i as u32, second_ring * p));
                }
            }
        }
        spread.iter_mut().for_each(|e| e.sort_by_key(|&(m, _)| m));
        forward.iter_mut().for_each(|e| e.sort_by_key(|&(m, _)| m));
        let direct = boundary
            .iter()
            .map(|&b| {
                if b > 0.0 {
                    (1.0 - second_ring) / b
                } else {
                    0.0
                }
            })
            .collect();
        let gathers = if narrow {
            let narrow = |inflow: &[Vec<(u32, f64)>]| {
                let inflow: Vec<Vec<(u16, f64)>> = inflow
                    .iter()
                    .map(|e| e.iter().map(|&(m, w)| (m as u16, w)).collect())
                    .collect();
                Gather::new(&inflow, n as u16)
            };
            Gathers::Narrow {
                forward: narrow(&forward),
                spread: narrow(&spread),
            }
        } else {
            Gathers::Wide {
                forward: Gather::new(&forward, n as u32),
                spread: Gather::new(&spread, n as u32),
            }
        };
        TwoRings {
            direct,
            back,
            gathers,
        }
    }

    /// The masses the gathers read, `[moving | 0 | staying]`, into `masses[..2N + 1]`.
    fn moving_and_staying(&self, belief: &[f64], factors: &[f64], masses: &mut [f64]) {
        let n = self.direct.len();
        let (moving, staying) = masses[..2 * n + 1].split_at_mut(n);
        for ((m, l), b) in moving.iter_mut().zip(&factors[..n]).zip(belief) {
            *m = l * b;
        }
        staying[0] = 0.0;
        // Staying, less what the second ring would bring straight back.
        let stay = factors[n..2 * n].iter().zip(&factors[..n]).zip(&self.back);
        for (o, (((s, l), c), b)) in staying[1..].iter_mut().zip(stay.zip(belief)) {
            *o = (s - c * l) * b;
        }
    }

    /// [`TransitionModel::predict_with`] (`factors` as [`TransitionModel::step_factors`]
    /// writes them).
    ///
    /// Compiled for the baseline instruction set: built for AVX2 or AVX-512 (through `pulp`),
    /// the gathers became the CPU's gather instructions, and a replay of `warehouse_24` took
    /// 47-50 ms instead of 43-44 (2026-12-25).
    fn predict(&self, belief: &[f64], factors: &[f64], masses: &mut Vec<f64>, out: &mut [f64]) {
        let n = self.direct.len();
        // The back-flow j → k → j the second ring never takes was added, then taken off the
        // staying mass: never below 0, whatever the rounding (a NaN stays one, for the
        // filter's reset).
        let clamp = |_, a: f64| if a < 0.0 { 0.0 } else { a };
        match &self.gathers {
            Gathers::Narrow { forward, spread } => {
                // [moving | 0 | staying | C | unused] then C's scratch. What lies past 3N is
                // never read and the buffer is only grown, never cleared.
                if masses.len() < NARROW_MASSES + n {
                    masses.resize(NARROW_MASSES + n, 0.0);
                }
                let (buffer, onward) = masses.split_at_mut(NARROW_MASSES);
                let onward = &mut onward[..n];
                self.moving_and_staying(belief, factors, buffer);
                let all: &[f64; NARROW_MASSES] = (&*buffer).try_into().expect("2^16 masses");
                // A_k, the second-ring mass region k passes on, then C_k adds k's own
                // first-ring mass per metre of boundary.
                forward.gather_into(
                    |i| all[usize::from(i)],
                    onward,
                    |k, a| a + all[k] * self.direct[k],
                );
                buffer[2 * n + 1..3 * n + 1].copy_from_slice(onward);
                let all: &[f64; NARROW_MASSES] = (&*buffer).try_into().expect("2^16 masses");
                spread.gather_into(|i| all[usize::from(i)], out, clamp);
            }
            Gathers::Wide { forward, spread } => {
                // [moving m | 0 | staying | C, filled by the forward gather | unused]. Every
                // index the gathers take is at most 3N, so what lies past it is never read
                // and the buffer is only grown, never cleared.
                let size = (3 * n + 2).next_power_of_two();
                if masses.len() < size {
                    masses.resize(size, 0.0);
                }
                let masses = &mut masses[..size];
                self.moving_and_staying(belief, factors, masses);
                let (moving_staying, rest) = masses.split_at_mut(2 * n + 1);
                let onward = &mut rest[..n];
                // The forward gather's indices are at most N, and the next power of two above
                // N is at most 2N + 1.
                let moving = &moving_staying[..(n + 1).next_power_of_two()];
                let mask = moving.len() - 1;
                forward.gather_into(
                    |i| moving[i as usize & mask],
                    onward,
                    |k, a| a + moving[k] * self.direct[k],
                );
                let mask = masses.len() - 1;
                spread.gather_into(|i| masses[i as usize & mask], out, clamp);
            }
        }
    }
}

/// Regions summed together by [`Gather::gather_into`].
const LANES: usize = 4;

/// Weighted sums by destination, in groups of [`LANES`] destinations of similar entry count,
/// padded to the longest: entry k of a group holds, per lane, the index of the mass it takes
/// (padding: an index holding 0) and its weight.
#[derive(Debug, Clone, Default)]
struct Gather<I> {
    /// Per group, the destination of each lane (`u32::MAX` for an empty lane).
    destinations: Vec<[u32; LANES]>,
    /// Per group, per lane, a mass the sum starts from: a first entry of weight 1 (a staying
    /// mass), taken without its multiplication, or the padding.
    firsts: Vec<[I; LANES]>,
    /// Group g's entries are `starts[g]..starts[g + 1]`.
    starts: Vec<u32>,
    sources: Vec<[I; LANES]>,
    weights: Vec<[f64; LANES]>,
}

impl<I: Copy + Default> Gather<I> {
    /// From per-destination `(mass index, weight)` lists, summed in their order; `padding` is
    /// the index of a mass that is always 0.
    fn new(inflow: &[Vec<(I, f64)>], padding: I) -> Gather<I> {
        // 0 + m·1 is 0 + m, bit for bit: a leading weight of 1 starts the sum instead.
        let split = |e: &[(I, f64)]| match e {
            [(m, w), rest @ ..] if *w == 1.0 => (*m, rest.to_vec()),
            _ => (padding, e.to_vec()),
        };
        let inflow: Vec<(I, Vec<(I, f64)>)> = inflow.iter().map(|e| split(e)).collect();
        let mut order: Vec<usize> = (0..inflow.len()).collect();
        order.sort_by_key(|&j| std::cmp::Reverse(inflow[j].1.len()));
        let mut g = Gather {
            starts: vec![0],
            ..Gather::default()
        };
        for chunk in order.chunks(LANES) {
            let lane = |l: usize| chunk.get(l).map(|&j| &inflow[j]);
            g.destinations.push(std::array::from_fn(|l| {
                chunk.get(l).map_or(u32::MAX, |&j| j as u32)
            }));
            g.firsts
                .push(std::array::from_fn(|l| lane(l).map_or(padding, |e| e.0)));
            let longest = chunk.iter().map(|&j| inflow[j].1.len()).max().unwrap_or(0);
            for k in 0..longest {
                let entry = |l: usize| {
                    lane(l)
                        .and_then(|e| e.1.get(k))
                        .copied()
                        .unwrap_or((padding, 0.0))
                };
                let e: [(I, f64); LANES] = std::array::from_fn(entry);
                g.sources.push(e.map(|x| x.0));
                g.weights.push(e.map(|x| x.1));
            }
            g.starts.push(g.sources.len() as u32);
        }
        g
    }

    /// `out[j] = finish(j, Σ mass(index) · weight)` over destination j's entries; four
    /// destinations at once, so their additions overlap. `mass` should need no bounds check
    /// (an index masked to a power of two, or a `u16` into 2¹⁶ entries): a check is a fifth
    /// of the loop's instructions.
    #[inline(always)]
    fn gather_into(
        &self,
        mass: impl Fn(I) -> f64,
        out: &mut [f64],
        finish: impl Fn(usize, f64) -> f64,
    ) {
        let groups = self.destinations.iter().zip(&self.firsts);
        for ((lanes, firsts), range) in groups.zip(self.starts.windows(2)) {
            let mut acc = firsts.map(|f| 0.0 + mass(f));
            let (s, e) = (range[0] as usize, range[1] as usize);
            for (from, w) in self.sources[s..e].iter().zip(&self.weights[s..e]) {
                for l in 0..LANES {
                    acc[l] += mass(from[l]) * w[l];
                }
            }
            for (&j, a) in lanes.iter().zip(acc) {
                if let Some(o) = out.get_mut(j as usize) {
                    *o = finish(j as usize, a);
                }
            }
        }
    }
}

/// P(observed relation | true relation) for soft evidence: each part of a pair's relation is
/// seen as its true value with probability `p_correct`, and otherwise spread over the other
/// values in proportion to `decay^(steps in the ROC neighbourhood)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ConfusionModel {
    /// log P(observed occlusion code | true occlusion code), 14 × 14.
    pub occlusion: Vec<[f64; 14]>,
    /// log P(observed side | true side), 3 × 3 (Left, Right, NonLeftRight).
    pub side: [[f64; 3]; 3],
    /// log P(observed depth | true depth), 3 × 3 (Closer, Further, NonCloserFurther).
    pub depth: [[f64; 3]; 3],
}

impl ConfusionModel {
    /// The model from the neighbourhood: `p_correct` in (0, 1), `decay` in (0, 1).
    pub fn from_neighbourhood(p_correct: f64, decay: f64) -> ConfusionModel {
        let occ: Vec<roc_core::Occlusion> = roc_core::Occlusion::all().collect();
        let occlusion = occ
            .iter()
            .map(|&t| {
                let w: Vec<f64> = occ
                    .iter()
                    .map(|&o| {
                        if o == t {
                            0.0
                        } else {
                            decay.powi(occlusion_distance(t, o) as i32)
                        }
                    })
                    .collect();
                let total: f64 = w.iter().sum();
                let mut row = [0.0; 14];
                for (k, &o) in occ.iter().enumerate() {
                    let p = if o == t {
                        p_correct
                    } else {
                        (1.0 - p_correct) * w[k] / total
                    };
                    row[k] = p.max(1e-300).ln();
                }
                row
            })
            .collect();
        let three = |mid: usize| {
            let mut m = [[0.0; 3]; 3];
            for (t, row) in m.iter_mut().enumerate() {
                for (o, v) in row.iter_mut().enumerate() {
                    let steps = if t == o {
                        0
                    } else if t == mid || o == mid {
                        1
                    } else {
                        2
                    };
                    let others: f64 = (0..3)
                        .filter(|&k| k != t)
                        .map(|k| decay.powi(if t == mid || k == mid { 1 } else { 2 }))
                        .sum();
                    let p = if steps == 0 {
                        p_correct
                    } else {
                        (1.0 - p_correct) * decay.powi(steps) / others
                    };
                    *v = p.ln();
                }
            }
            m
        };
        ConfusionModel {
            occlusion,
            side: three(2),
            depth: three(2),
        }
    }

    /// log P(observation | region with this signature): a sum over what was observed.
    pub fn log_likelihood(&self, signature: &[PairRelation], observation: &Observation) -> f64 {
        let mut ll = 0.0;
        for (t, o) in signature.iter().zip(&observation.pairs) {
            if let Some(o) = o {
                ll += self.pair_log_likelihood(t, o);
            }
        }
        ll
    }

    /// log P(what was observed of one pair | its true relation `t`).
    pub fn pair_log_likelihood(&self, t: &PairRelation, o: &PairObservation) -> f64 {
        let mut ll = 0.0;
        if let Some(occ) = o.occlusion {
            ll += self.occlusion[t.occlusion.code() as usize][occ.code() as usize];
        }
        if t.occlusion.name().is_total() {
            // The hidden body's bearing and depth are not observed in these regions.
            return ll;
        }
        if let Some(s) = o.side {
            ll += self.side[side_index(t.side)][side_index(s)];
        }
        if let Some(d) = o.depth {
            ll += self.depth[depth_index(t.depth)][depth_index(d)];
        }
        ll
    }
}

fn side_index(s: Side) -> usize {
    match s {
        Side::Left => 0,
        Side::Right => 1,
        Side::NonLeftRight => 2,
    }
}

fn depth_index(d: Depth) -> usize {
    match d {
        Depth::Closer => 0,
        Depth::Further => 1,
        Depth::NonCloserFurther => 2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::chain;

    /// The prediction as it was first written: row by row, scattering into `out`.
    fn scattered(t: &TransitionModel, belief: &[f64], leave: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; belief.len()];
        for i in 0..t.len() {
            let (s, e) = (t.row_start[i] as usize, t.row_start[i + 1] as usize);
            out[i] += (1.0 - leave[i]) * belief[i];
            for k in s..e {
                out[t.cols[k] as usize] += leave[i] * belief[i] * t.shares[k];
            }
        }
        out
    }

    /// Uneven beliefs with exact zeros, as after evidence updates.
    fn uneven(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                if i % 7 == 3 {
                    0.0
                } else {
                    ((i * 37 % 101) as f64 + 0.5) / 5e3
                }
            })
            .collect()
    }

    #[test]
    fn two_ring_prediction_equals_the_row_scatter() {
        // A lattice, and a chain, whose end regions pass no second ring on.
        for (graph, second_ring) in [
            (RegionGraph::lattice(12, 0.7, 3), 0.1),
            (RegionGraph::lattice(5, 1.3, 11), 0.6),
            (chain(), 0.2),
            (chain(), 0.0),
        ] {
            let t = TransitionModel::new(&graph, second_ring);
            let n = t.len();
            let belief = uneven(n);
            for step in [0.01, 0.37, 4.0] {
                let mut factors = Vec::new();
                t.step_factors(step, &mut factors);
                let mut out = vec![f64::NAN; n];
                t.predict_with(&belief, &factors, &mut Vec::new(), &mut out);
                let want = scattered(&t, &belief, &factors[..n]);
                for (j, (o, w)) in out.iter().zip(&want).enumerate() {
                    assert!(
                        (o - w).abs() <= 1e-14 * w.abs().max(1e-3),
                        "region {j} of {n}, step {step}: {o} against {w}"
                    );
                }
            }
        }
    }

    /// A graph of `n` regions from `(a, b, boundary)` links (self-links and repeats dropped).
    fn graph_of(n: usize, links: &[(usize, usize, f64)]) -> RegionGraph {
        let mut neighbours = vec![Vec::<(usize, f64)>::new(); n];
        for &(a, b, l) in links {
            let (a, b) = (a % n, b % n);
            if a != b && !neighbours[a].iter().any(|&(k, _)| k == b) {
                neighbours[a].push((b, l));
                neighbours[b].push((a, l));
            }
        }
        RegionGraph {
            areas: (0..n).map(|i| 0.5 + i as f64 % 3.0).collect(),
            neighbours,
        }
    }

    proptest::proptest! {
        /// On any graph (leaves, isolated regions, boundaries 10⁴ apart, where passing the
        /// second ring on subtracts large back-flows) the two gathers give the matrix's
        /// product and keep the mass.
        #[test]
        fn two_rings_give_the_matrix_product_on_any_graph(
            n in 1usize..30,
            links in proptest::collection::vec((0usize..30, 0usize..30, 1e-3f64..10.0), 0..80),
            second_ring in 0.0f64..0.99,
            step in 0.0f64..20.0,
            raw in proptest::collection::vec(0.0f64..1.0, 30),
        ) {
            let t = TransitionModel::new(&graph_of(n, &links), second_ring);
            let belief: Vec<f64> = raw[..n].iter().map(|&b| if b < 0.2 { 0.0 } else { b }).collect();
            let mut factors = Vec::new();
            t.step_factors(step, &mut factors);
            let mut out = vec![f64::NAN; n];
            t.predict_with(&belief, &factors, &mut Vec::new(), &mut out);
            let want = scattered(&t, &belief, &factors[..n]);
            let mass: f64 = belief.iter().sum();
            for (o, w) in out.iter().zip(&want) {
                proptest::prop_assert!(*o >= 0.0 && (o - w).abs() <= 1e-10 * mass.max(1e-300));
            }
            proptest::prop_assert!((out.iter().sum::<f64>() - mass).abs() <= 1e-10 * mass);
        }
    }

    #[test]
    fn narrow_and_wide_gathers_give_the_same_bits() {
        for (graph, second_ring) in [
            (RegionGraph::lattice(12, 0.7, 3), 0.1),
            (
                graph_of(9, &[(0, 1, 2.0), (1, 2, 1e-3), (2, 3, 40.0), (5, 6, 1.0)]),
                0.6,
            ),
            (chain(), 0.0),
        ] {
            let narrow = TwoRings::with_indices(&graph, second_ring, true);
            let wide = TwoRings::with_indices(&graph, second_ring, false);
            assert!(matches!(narrow.gathers, Gathers::Narrow { .. }));
            assert!(matches!(wide.gathers, Gathers::Wide { .. }));
            let t = TransitionModel::new(&graph, second_ring);
            let n = t.len();
            let belief = uneven(n);
            let (mut scratch_narrow, mut scratch_wide) = (Vec::new(), Vec::new());
            for step in [0.0, 0.37, 4.0] {
                let mut factors = Vec::new();
                t.step_factors(step, &mut factors);
                let (mut a, mut b) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                narrow.predict(&belief, &factors, &mut scratch_narrow, &mut a);
                wide.predict(&belief, &factors, &mut scratch_wide, &mut b);
                let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "step {step}");
            }
        }
    }

    #[test]
    fn a_nan_in_the_belief_reaches_the_prediction_for_the_filter_to_reset() {
        let t = TransitionModel::new(&chain(), 0.2);
        let mut out = [0.0; 3];
        t.predict(&[f64::NAN, 0.5, 0.5], 0.5, &mut out);
        assert!(out.iter().any(|o| o.is_nan()), "{out:?}");
    }

    #[test]
    fn dense_rows_are_the_csr_entries_bit_for_bit() {
        let t = TransitionModel::new(&RegionGraph::lattice(6, 0.7, 3), 0.1);
        let n = t.len();
        let mut want = vec![vec![0.0; n]; n];
        for (i, j, p) in t.triplets(0.37) {
            want[i][j] = p;
        }
        let bits = |m: &[Vec<f64>]| {
            m.iter()
                .flat_map(|r| r.iter().map(|x| x.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&t.dense(0.37)), bits(&want));
    }

    #[test]
    fn transition_step_by_hand() {
        let t = TransitionModel::new(&chain(), 0.0);
        // Rates: A 1/π, B 2/(4π), C 1/π per metre. Over 0.5 m: leave A = 1 − e^(−0.5/π).
        let la = 1.0 - (-0.5 / std::f64::consts::PI).exp();
        let lb = 1.0 - (-0.5 * 2.0 / (4.0 * std::f64::consts::PI)).exp();
        let mut out = [0.0; 3];
        t.predict(&[1.0, 0.0, 0.0], 0.5, &mut out);
        assert!(
            (out[0] - (1.0 - la)).abs() < 1e-12 && (out[1] - la).abs() < 1e-12 && out[2] == 0.0
        );
        t.predict(&[0.0, 1.0, 0.0], 0.5, &mut out);
        assert!((out[1] - (1.0 - lb)).abs() < 1e-12);
        assert!((out[0] - lb / 2.0).abs() < 1e-12 && (out[2] - lb / 2.0).abs() < 1e-12);
        // Larger regions are left less often.
        assert!(lb < la);
        for row in t.dense(0.5) {
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn second_ring_reaches_two_hops() {
        let t = TransitionModel::new(&chain(), 0.2);
        let mut out = [0.0; 3];
        t.predict(&[1.0, 0.0, 0.0], 0.5, &mut out);
        assert!(out[2] > 0.0);
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn image_model_by_hand() {
        let m = ImageModel::new(&chain(), 1.0);
        let mut l = [0.0; 3];
        m.likelihood(&[0], &mut l);
        // Cut at 3 hops covers the chain: P(e=A|S=i) = g(d(i,A)) / Z, Z the largest row sum
        // (B's, the middle region's).
        let g = |d: f64| (-(d * d) / 2.0).exp();
        let z = g(1.0) + g(0.0) + g(1.0);
        assert!((l[0] - 1.0 / z).abs() < 1e-12);
        assert!((l[1] - g(1.0) / z).abs() < 1e-12);
        assert!((l[2] - g(2.0) / z).abs() < 1e-12);
        // A tie set's likelihood is the mean of its members'.
        let mut tie = [0.0; 3];
        m.likelihood(&[0, 2], &mut tie);
        assert!((tie[1] - g(1.0) / z).abs() < 1e-12);
        assert!((tie[0] - (1.0 + g(2.0)) / (2.0 * z)).abs() < 1e-12);
        // Rows sum to at most 1, the largest (B's) to exactly 1.
        let rows: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|e| likelihood_of(&m, e, 3)[i]).sum())
            .collect();
        assert!(rows.iter().all(|&r| r <= 1.0 + 1e-12), "{rows:?}");
        assert!((rows[1] - 1.0).abs() < 1e-12, "{rows:?}");
        // The dense table is the same model.
        for e in 0..3 {
            assert_eq!(m.dense_likelihood(e), Some(&likelihood_of(&m, e, 3)[..]));
        }
    }

    /// P(E = e | S = i) over the `n` states i.
    fn likelihood_of(m: &ImageModel, e: usize, n: usize) -> Vec<f64> {
        let mut l = vec![0.0; n];
        m.likelihood(&[e], &mut l);
        l
    }

    /// The paper-mode regression of the three boxes' R35 (nine neighbours): with rows normalised
    /// one by one, "PP says the hub" was likelier in each of its leaves than in the hub.
    #[test]
    fn pp_naming_a_hub_region_is_likeliest_in_the_hub_itself() {
        let links: Vec<(usize, usize, f64)> = (1..10).map(|leaf| (0, leaf, 1.0)).collect();
        let star = graph_of(10, &links);
        for sigma in [0.25, 0.75, 1.0, 2.0] {
            let m = ImageModel::new(&star, sigma);
            let hub = likelihood_of(&m, 0, 10);
            assert!(
                hub[1..].iter().all(|&leaf| leaf < hub[0]),
                "σ {sigma}: {hub:?}"
            );
        }
    }

    #[test]
    fn confusion_rows_are_distributions() {
        let c = ConfusionModel::from_neighbourhood(0.8, 0.3);
        for row in &c.occlusion {
            assert!((row.iter().map(|v| v.exp()).sum::<f64>() - 1.0).abs() < 1e-9);
        }
        for row in c.side.iter().chain(&c.depth) {
            assert!((row.iter().map(|v| v.exp()).sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }
}
