//! Seeded random maps, for benchmarks and property tests: `n` boxes scattered without
//! overlap. The same `(n, seed)` always gives the same map.

use crate::map::Map;

/// A small deterministic generator (SplitMix64), so maps do not depend on a `rand` version.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// The TOML text of a map of `n` boxes (0.3–1.0 m sides, random yaw) placed at random in a
/// square of side `2.5·√n + 2` m, at least 0.6 m apart (centre distance minus half
/// diagonals), with default bounds.
pub fn random_boxes_toml(n: usize, seed: u64) -> String {
    let mut rng = SplitMix64::new(seed);
    let side = 2.5 * (n as f64).sqrt() + 2.0;
    let mut placed: Vec<([f64; 2], f64)> = Vec::new();
    let mut text = format!("name = \"random-{n}-{seed}\"\n");
    let mut attempts = 0;
    while placed.len() < n && attempts < 100_000 {
        attempts += 1;
        let size = [rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0)];
        let radius = 0.5 * (size[0] * size[0] + size[1] * size[1]).sqrt();
        let c = [rng.uniform(0.0, side), rng.uniform(0.0, side)];
        let yaw = rng.uniform(-90.0, 90.0);
        let clear = placed.iter().all(|(o, r)| {
            ((o[0] - c[0]).powi(2) + (o[1] - c[1]).powi(2)).sqrt() - r - radius >= 0.6
        });
        if !clear {
            continue;
        }
        placed.push((c, radius));
        let k = placed.len() - 1;
        text.push_str(&format!(
            "[[landmark]]\nid = \"l{k}\"\ncenter = [{:.4}, {:.4}]\nsize = [{:.4}, {:.4}]\nyaw_deg = {yaw:.3}\nheight = 0.5\n",
            c[0], c[1], size[0], size[1]
        ));
    }
    text
}

/// [`random_boxes_toml`] parsed.
pub fn random_boxes_map(n: usize, seed: u64) -> Map {
    Map::from_toml(&random_boxes_toml(n, seed)).expect("generated maps are valid by construction")
}
