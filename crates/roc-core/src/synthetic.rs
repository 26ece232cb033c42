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
    let mut text = format!("name = \"random-{n}-{seed}\"\n");
    place_boxes(&mut rng, n, side, false, 100_000, &mut text);
    text
}

/// Appends up to `n` `[[landmark]]` boxes (0.3–1.0 m sides, random yaw) placed at random in
/// the square `[0, side]²`, at least 0.6 m apart; `inside` keeps each box's circumcircle in
/// the square. Gives up after `attempts` draws.
fn place_boxes(
    rng: &mut SplitMix64,
    n: usize,
    side: f64,
    inside: bool,
    attempts: usize,
    text: &mut String,
) {
    let mut placed: Vec<([f64; 2], f64)> = Vec::new();
    for _ in 0..attempts {
        if placed.len() >= n {
            break;
        }
        let size = [rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0)];
        let radius = 0.5 * (size[0] * size[0] + size[1] * size[1]).sqrt();
        let margin = if inside { radius } else { 0.0 };
        let c = [
            rng.uniform(margin, side - margin),
            rng.uniform(margin, side - margin),
        ];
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
}

/// [`random_boxes_toml`] parsed.
pub fn random_boxes_map(n: usize, seed: u64) -> Map {
    Map::from_toml(&random_boxes_toml(n, seed)).expect("generated maps are valid by construction")
}

/// The TOML text of a map of `n` boxes (0.3–1.0 m sides, random yaw) at a density of one
/// box per `area_per_landmark` m²: placed at random, at least 0.6 m apart, in a square of
/// that total area, with bounds (walls) 1 m beyond it. The same `(n, density, seed)` always
/// gives the same map; the paper-like density of rooms is 5–8 m² per landmark.
pub fn random_map_at_density_toml(n: usize, area_per_landmark: f64, seed: u64) -> String {
    let mut rng = SplitMix64::new(seed ^ 0x5eed_0fde_5157);
    let side = (n as f64 * area_per_landmark).sqrt();
    let mut text = format!(
        "name = \"random-{n}-{area_per_landmark}m2-{seed}\"\n[bounds]\nmin = [-1.0, -1.0]\nmax = [{:.4}, {:.4}]\n",
        side + 1.0,
        side + 1.0
    );
    place_boxes(&mut rng, n, side, true, 1_000_000, &mut text);
    text
}

/// [`random_map_at_density_toml`] parsed.
pub fn random_map_at_density(n: usize, area_per_landmark: f64, seed: u64) -> Map {
    Map::from_toml(&random_map_at_density_toml(n, area_per_landmark, seed))
        .expect("generated maps are valid by construction")
}
