//! The small-map filter step as dense kernels, compiled for the best SIMD the CPU has.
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

/// What a fused [`Kernels::step`] did.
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
            t,
            stride,
            belief,
            scratch: &mut scratch[..stride],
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

struct Step<'a> {
    t: &'a [f64],
    stride: usize,
    belief: &'a mut [f64],
    scratch: &'a mut [f64],
    likelihood: &'a [f64],
    recovery: f64,
}

impl WithSimd for Step<'_> {
    type Output = Fused;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Fused {
        let Step {
            t,
            stride,
            belief,
            scratch,
            likelihood,
            recovery,
        } = self;
        let n = belief.len();
        product::<S>(t, stride, belief, scratch);
        let predicted = lane_sum(scratch);
        if !(predicted.is_finite() && predicted > 0.0) {
            return Fused::PredictionFailed;
        }
        let posterior = lane_dot(&scratch[..n], likelihood);
        // The update's test on the normalised prediction, Σ (p/Σp)·l > 1e-250, without
        // waiting for a division.
        if !(posterior.is_finite() && posterior > 1e-250 * predicted) {
            let inv_predicted = 1.0 / predicted;
            for (b, &s) in belief.iter_mut().zip(scratch.iter()) {
                *b = s * inv_predicted;
            }
            mix(belief, recovery);
            return Fused::Rejected;
        }
        let products = scratch.iter().zip(likelihood).map(|(&s, &l)| s * l);
        write_posterior(belief, products, posterior, recovery);
        Fused::Applied
    }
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
