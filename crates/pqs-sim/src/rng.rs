//! The simulator's random numbers: SplitMix64 (same seed, same log on every platform) with
//! Gaussian draws by Box–Muller.

use roc_core::synthetic::SplitMix64;

/// A seeded generator of uniform and normal draws.
#[derive(Debug, Clone)]
pub struct SimRng {
    bits: SplitMix64,
    spare: Option<f64>,
}

impl SimRng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> SimRng {
        SimRng {
            bits: SplitMix64::new(seed),
            spare: None,
        }
    }

    /// An independent generator for stream `k` of this seed (runs, people, sensors).
    pub fn fork(&mut self, k: u64) -> SimRng {
        SimRng::new(self.bits.next_u64() ^ k.wrapping_mul(0xA24B_AED4_963E_E407))
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.bits.uniform(lo, hi)
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }

    /// A standard normal draw.
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = self.uniform(f64::MIN_POSITIVE, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}
