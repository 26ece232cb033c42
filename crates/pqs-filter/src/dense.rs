//! The filter's per-region kernels (the small maps' dense prediction, the update from any
//! prediction, sums and the argmax), compiled for the best SIMD the CPU has.
//!
//! [`pulp::Arch::dispatch`] runs each kernel in a function built with AVX-512, AVX2+FMA or
//! SSE2 (chosen once at run time), so the plain loops below vectorise at the widest width
//! without `unsafe` here. The arithmetic is spelt out (no `mul_add`, sums over eight fixed
//! lanes), so every CPU computes the same bits.

use pulp::{Arch, Simd, WithSimd};

/// Columns per register block of the product: two sets of four accumulators, AVX-512
/// (`WIDE`) or AVX2 and narrower (`BLOCK`). Narrow tail blocks vectorise badly, so rows
/// are padded to a multiple of `WIDE`.
const WIDE: usize = 32;
const BLOCK: usize = 16;

/// The row stride of a padded dense matrix over `n` regions: `n` rounded up to 32.
pub fn padded_stride(n: usize) -> usize {
    n.div_ceil(WIDE).max(1) * WIDE
}

/// The kernels' dispatcher, detected once.
#[derive(Debug, Clone, Copy, Default)]
pub struct Kernels {
    /// `Arch::default()` is `Arch::new()`: the best instruction set this CPU has.
    arch: Arch,
}

/// Sum over eight interleaved lanes, combined pairwise, then the tail past the last multiple
/// of eight: one fixed order on every CPU, and no serial chain of 4-cycle additions.
#[inline(always)]
fn lane_sum(x: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            acc[k] += c[k];
        }
    }
    // The tail as scalars: a masked add into `acc` would stall on the store it forwards.
    let tail = rest.iter().fold(0.0, |t, &r| t + r);
    combine(&acc) + tail
}

/// The eight lanes added pairwise, in one fixed order.
#[inline(always)]
fn combine(acc: &[f64; 8]) -> f64 {
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// The posterior from unnormalised `values` summing to `total`, mixed with the uniform:
/// `belief ← (1 − ε)·values / total + ε / N`.
#[inline(always)]
fn write_posterior(
    belief: &mut [f64],
    values: impl Iterator<Item = f64>,
    total: f64,
    recovery: f64,
) {
    let inv = 1.0 / total;
    if recovery > 0.0 {
        let keep = (1.0 - recovery) * inv;
        let floor = recovery / belief.len().max(1) as f64;
        for (b, v) in belief.iter_mut().zip(values) {
            *b = v * keep + floor;
        }
    } else {
        for (b, v) in belief.iter_mut().zip(values) {
            *b = v * inv;
        }
    }
}

/// Σ x·y over eight interleaved lanes (products rounded, then added: the same bits on every
/// CPU), in [`lane_sum`]'s order.
#[inline(always)]
fn lane_dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let xs = x.chunks_exact(8);
    let ys = y.chunks_exact(8);
    let (x_rest, y_rest) = (xs.remainder(), ys.remainder());
    for (a, b) in xs.zip(ys) {
        for k in 0..8 {
            acc[k] += a[k] * b[k];
        }
    }
    let tail = x_rest.iter().zip(y_rest).fold(0.0, |t, (&a, &b)| t + a * b);
    combine(&acc) + tail
}

/// What a fused [`Kernels::step`] or [`Kernels::step_predicted`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fused {
    /// Predicted and updated.
    Applied,
    /// Predicted; the evidence underflowed, so the belief is the (mixed) prediction.
    Rejected,
    /// The prediction's sum was not finite and positive: nothing done.
    PredictionFailed,
}

impl Kernels {
    /// [`Kernels::predict`] then [`Kernels::update`] in one pass: the prediction's
    /// normalisation cancels in the update's, so the belief is written once.
    pub fn step(
        &self,
        t: &[f64],
        stride: usize,
        belief: &mut [f64],
        scratch: &mut [f64],
        likelihood: &[f64],
        recovery: f64,
    ) -> Fused {
        let n = belief.len();
        assert!(stride.is_multiple_of(WIDE) && t.len() >= n * stride && scratch.len() >= stride);
        if likelihood.len() != n {
            return Fused::PredictionFailed;
        }
        self.arch.dispatch(Step {
            prediction: Prediction::Dense {
                t,
                stride,
                scratch: &mut scratch[..stride],
            },
            belief,
            likelihood,
            recovery,
        })
    }

    /// Prediction through a dense transition matrix, normalised: `belief ← Tᵀ·belief / Σ`.
    ///
    /// `t` holds `belief.len()` rows of `stride` ([`padded_stride`]) entries, row i = from
    /// region i, zero past column N; `scratch` has `stride` entries. False (belief unchanged)
    /// when the sum is not finite and positive.
    pub fn predict(
        &self,
        t: &[f64],
        stride: usize,
        belief: &mut [f64],
        scratch: &mut [f64],
    ) -> bool {
        let n = belief.len();
        assert!(stride.is_multiple_of(WIDE) && t.len() >= n * stride && scratch.len() >= stride);
        self.arch.dispatch(Predict {
            t,
            stride,
            belief,
            scratch: &mut scratch[..stride],
        })
    }

    /// [`Kernels::step`]'s update half, for a prediction computed elsewhere (the sparse
    /// two-ring one): `predicted` and `likelihood` hold N values (the prediction
    /// unnormalised), `belief` is overwritten; lengths that differ count as a failed
    /// prediction (the caller's fused step resets then).
    pub fn step_predicted(
        &self,
        predicted: &[f64],
        belief: &mut [f64],
        likelihood: &[f64],
        recovery: f64,
    ) -> Fused {
        let n = belief.len();
        debug_assert!(predicted.len() == n && likelihood.len() == n);
        if predicted.len() != n || likelihood.len() != n {
            return Fused::PredictionFailed;
        }
        self.arch.dispatch(Step {
            prediction: Prediction::Given(predicted),
            belief,
            likelihood,
            recovery,
        })
    }

    /// Bayes update with a likelihood known to be finite and positive, then the recovery mix:
    /// `belief ← (1 − ε)·belief·l / Σ + ε / N`. False, and the belief only mixed, if the
    /// posterior underflows (Σ ≤ 1e-250) or the lengths differ.
    pub fn update(
        &self,
        belief: &mut [f64],
        scratch: &mut [f64],
        likelihood: &[f64],
        recovery: f64,
    ) -> bool {
        let n = belief.len();
        if likelihood.len() != n || scratch.len() < n {
            mix(belief, recovery);
            return false;
        }
        self.arch.dispatch(Update {
            belief,
            scratch: &mut scratch[..n],
            likelihood,
            recovery,
        })
    }

    /// The sum of `x` in [`lane_sum`]'s order.
    pub fn sum(&self, x: &[f64]) -> f64 {
        self.arch.dispatch(Sum(x))
    }

    /// The index of the largest value, the lowest on ties; NaNs are never the largest, and
    /// the answer is 0 when `x[0]` is NaN or every value is (as a plain scan from `x[0]`
    /// keeping the first strictly larger value gives).
    pub fn argmax(&self, x: &[f64]) -> usize {
        self.arch.dispatch(Argmax(x))
    }
}

// Each kernel is a `WithSimd` whose body is inlined into pulp's per-feature function, so the
// plain loops are compiled, and vectorised, for that feature set (a closure would not be).

struct Predict<'a> {
    t: &'a [f64],
    stride: usize,
    belief: &'a mut [f64],
    scratch: &'a mut [f64],
}

impl WithSimd for Predict<'_> {
    type Output = bool;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> bool {
        let Predict {
            t,
            stride,
            belief,
            scratch,
        } = self;
        product::<S>(t, stride, belief, scratch);
        // Columns past N are zero: summing the whole padded row needs no tail.
        let total = lane_sum(scratch);
        if !(total.is_finite() && total > 0.0) {
            return false;
        }
        let inv = 1.0 / total;
        for (b, &s) in belief.iter_mut().zip(scratch.iter()) {
            *b = s * inv;
        }
        true
    }
}

/// `out = Tᵀ·b`, by blocks of as many columns as eight registers hold.
#[inline(always)]
fn product<S: Simd>(t: &[f64], stride: usize, b: &[f64], out: &mut [f64]) {
    if core::mem::size_of::<S::f64s>() >= 64 {
        for (i, out_block) in out.chunks_exact_mut(WIDE).enumerate() {
            product_block::<WIDE>(t, stride, i * WIDE, b, out_block);
        }
    } else {
        for (i, out_block) in out.chunks_exact_mut(BLOCK).enumerate() {
            product_block::<BLOCK>(t, stride, i * BLOCK, b, out_block);
        }
    }
}

/// Columns `column..column + W` of `Tᵀ·b`, their sums kept in registers while the rows
/// stream past. Each output sums even rows and odd rows apart (two FMA chains, half the
/// latency), then adds the two: the same order, and with fused multiply-adds the same bits,
/// whatever the CPU (without FMA hardware `mul_add` is libm's correctly rounded `fma`).
#[inline(always)]
fn product_block<const W: usize>(
    t: &[f64],
    stride: usize,
    column: usize,
    b: &[f64],
    out: &mut [f64],
) {
    let columns = column..column + W;
    let mut even = [0.0f64; W];
    let mut odd = [0.0f64; W];
    let mut rows = t.chunks_exact(stride).zip(b.iter());
    while let Some((row, &bi)) = rows.next() {
        let row: &[f64; W] = row[columns.clone()].try_into().expect("block in the row");
        for k in 0..W {
            even[k] = bi.mul_add(row[k], even[k]);
        }
        let Some((row, &bi)) = rows.next() else {
            break;
        };
        let row: &[f64; W] = row[columns.clone()].try_into().expect("block in the row");
        for k in 0..W {
            odd[k] = bi.mul_add(row[k], odd[k]);
        }
    }
    for k in 0..W {
        out[k] = even[k] + odd[k];
    }
}

/// Where a fused step's prediction comes from.
enum Prediction<'a> {
    /// `Tᵀ·belief` through the dense matrix `t` (rows of `stride`), into `scratch`.
    Dense {
        t: &'a [f64],
        stride: usize,
        scratch: &'a mut [f64],
    },
    /// Computed by the caller (the sparse two-ring prediction): N values.
    Given(&'a [f64]),
}

struct Step<'a> {
    prediction: Prediction<'a>,
    belief: &'a mut [f64],
    likelihood: &'a [f64],
    recovery: f64,
}

impl WithSimd for Step<'_> {
    type Output = Fused;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Fused {
        let Step {
            prediction,
            belief,
            likelihood,
            recovery,
        } = self;
        let predicted: &[f64] = match prediction {
            Prediction::Dense { t, stride, scratch } => {
                product::<S>(t, stride, belief, scratch);
                scratch
            }
            Prediction::Given(p) => p,
        };
        posterior_from_prediction(predicted, belief, likelihood, recovery)
    }
}

/// The belief from an unnormalised prediction `predicted` (past N only zeros) and the
/// likelihood: the normalised prediction times the likelihood, normalised, then mixed; the
/// prediction's normalisation cancels in the update's, so it is never divided out.
#[inline(always)]
fn posterior_from_prediction(
    predicted: &[f64],
    belief: &mut [f64],
    likelihood: &[f64],
    recovery: f64,
) -> Fused {
    let n = belief.len();
    let total = lane_sum(predicted);
    if !(total.is_finite() && total > 0.0) {
        return Fused::PredictionFailed;
    }
    let posterior = lane_dot(&predicted[..n], likelihood);
    // The update's test on the normalised prediction, Σ (p/Σp)·l > 1e-250, without
    // waiting for a division.
    if !(posterior.is_finite() && posterior > 1e-250 * total) {
        let inv_total = 1.0 / total;
        for (b, &p) in belief.iter_mut().zip(predicted) {
            *b = p * inv_total;
        }
        mix(belief, recovery);
        return Fused::Rejected;
    }
    let products = predicted.iter().zip(likelihood).map(|(&p, &l)| p * l);
    write_posterior(belief, products, posterior, recovery);
    Fused::Applied
}

struct Update<'a> {
    belief: &'a mut [f64],
    scratch: &'a mut [f64],
    likelihood: &'a [f64],
    recovery: f64,
}

impl WithSimd for Update<'_> {
    type Output = bool;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> bool {
        let Update {
            belief,
            scratch,
            likelihood,
            recovery,
        } = self;
        for (s, (&b, &l)) in scratch.iter_mut().zip(belief.iter().zip(likelihood)) {
            *s = b * l;
        }
        let total = lane_sum(scratch);
        if !(total.is_finite() && total > 1e-250) {
            mix(belief, recovery);
            return false;
        }
        write_posterior(belief, scratch.iter().copied(), total, recovery);
        true
    }
}

struct Sum<'a>(&'a [f64]);

impl WithSimd for Sum<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> f64 {
        lane_sum(self.0)
    }
}

struct Argmax<'a>(&'a [f64]);

impl WithSimd for Argmax<'_> {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> usize {
        let x = self.0;
        if x.first().is_none_or(|v| v.is_nan()) {
            return 0;
        }
        // Per lane its largest value and where it first comes; the lanes' first maxima, the
        // lowest index among equal values, are then the whole slice's.
        let mut value = [f64::NEG_INFINITY; 8];
        let mut index = [0usize; 8];
        let chunks = x.chunks_exact(8);
        let rest = chunks.remainder();
        for (c, chunk) in chunks.enumerate() {
            for k in 0..8 {
                if chunk[k] > value[k] {
                    value[k] = chunk[k];
                    index[k] = 8 * c + k;
                }
            }
        }
        let (mut best_value, mut best) = (x[0], 0);
        for k in 0..8 {
            let better = value[k] > best_value || (value[k] == best_value && index[k] < best);
            if better {
                (best_value, best) = (value[k], index[k]);
            }
        }
        let tail = x.len() - rest.len();
        for (i, &v) in rest.iter().enumerate() {
            if v > best_value {
                (best_value, best) = (v, tail + i);
            }
        }
        best
    }
}

/// The recovery mix alone: `belief ← (1 − ε)·belief + ε / N` (nothing when ε ≤ 0).
#[inline(always)]
pub fn mix(belief: &mut [f64], recovery: f64) {
    if recovery > 0.0 {
        let floor = recovery / belief.len().max(1) as f64;
        for b in belief.iter_mut() {
            *b = (1.0 - recovery) * *b + floor;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_is_the_first_largest_as_a_plain_scan_finds_it() {
        let scan = |x: &[f64]| {
            let mut best = 0;
            for (i, &v) in x.iter().enumerate() {
                if v > x[best] {
                    best = i;
                }
            }
            best
        };
        let kernels = Kernels::default();
        for n in 1..40 {
            for seed in 0..20u64 {
                // Few distinct values, so ties are common; some NaNs.
                let x: Vec<f64> = (0..n as u64)
                    .map(|i| match (i * 7 + seed * 13) % 11 {
                        10 if seed % 3 == 0 => f64::NAN,
                        v => (v % 5) as f64,
                    })
                    .collect();
                assert_eq!(kernels.argmax(&x), scan(&x), "{x:?}");
            }
        }
        assert_eq!(kernels.argmax(&[]), 0);
        assert_eq!(kernels.argmax(&[f64::NAN, 1.0]), 0);
    }

    #[test]
    fn lane_sum_adds_every_element() {
        for n in 0..40 {
            let x: Vec<f64> = (0..n).map(|i| i as f64 + 0.5).collect();
            let expected: f64 = x.iter().sum();
            assert_eq!(lane_sum(&x), expected, "n = {n}");
        }
    }

    #[test]
    fn predict_matches_the_plain_product() {
        let n = 37;
        let stride = padded_stride(n);
        assert_eq!(stride, 64);
        let mut t = vec![0.0; n * stride];
        for i in 0..n {
            for j in 0..n {
                t[i * stride + j] = ((i * 31 + j * 17) % 13) as f64 + 0.25;
            }
        }
        let b0: Vec<f64> = (0..n).map(|i| (i % 5) as f64 + 1.0).collect();
        let mut b = b0.clone();
        let mut scratch = vec![0.0; stride];
        assert!(Kernels::default().predict(&t, stride, &mut b, &mut scratch));
        let plain: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| b0[i] * t[i * stride + j]).sum())
            .collect();
        let total: f64 = plain.iter().sum();
        for (got, want) in b.iter().zip(&plain) {
            assert!((got - want / total).abs() < 1e-15);
        }
    }

    /// The SIMD paths compute the same bits as the scalar one (what makes results
    /// reproducible from one machine to another).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let scalar = Kernels { arch: Arch::Scalar };
        let best = Kernels::default();
        for n in [1, 7, 25, 33, 64] {
            let stride = padded_stride(n);
            let mut t = vec![0.0; n * stride];
            let mut x = 0x9e37_79b9_u64;
            let mut next = || {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x % 1000) as f64 / 997.0 + 1e-3
            };
            for i in 0..n {
                for j in 0..n {
                    t[i * stride + j] = next();
                }
            }
            let b0: Vec<f64> = (0..n).map(|_| next()).collect();
            let l: Vec<f64> = (0..n).map(|_| next()).collect();
            let run = |k: &Kernels| {
                let (mut b, mut scratch) = (b0.clone(), vec![0.0; stride]);
                let fused = k.step(&t, stride, &mut b, &mut scratch, &l, 0.01);
                let mut b2 = b0.clone();
                k.predict(&t, stride, &mut b2, &mut scratch);
                k.update(&mut b2, &mut scratch, &l, 0.01);
                (fused, b, b2, k.sum(&l))
            };
            let (a, s) = (run(&best), run(&scalar));
            assert_eq!(a.0, s.0);
            for (x, y) in a.1.iter().chain(&a.2).zip(s.1.iter().chain(&s.2)) {
                assert_eq!(x.to_bits(), y.to_bits(), "n = {n}");
            }
            assert_eq!(a.3.to_bits(), s.3.to_bits());
        }
    }

    #[test]
    fn update_keeps_the_belief_when_the_posterior_underflows() {
        let k = Kernels::default();
        let mut b = vec![0.5, 0.5, 0.0];
        let mut scratch = vec![0.0; 3];
        assert!(!k.update(&mut b, &mut scratch, &[0.0, 0.0, 1.0], 0.0));
        assert_eq!(b, [0.5, 0.5, 0.0]);
        assert!(k.update(&mut b, &mut scratch, &[1.0, 3.0, 1.0], 0.0));
        assert_eq!(b, [0.25, 0.75, 0.0]);
    }
}
