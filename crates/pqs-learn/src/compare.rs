//! A learned map against the true one: landmark errors after a rigid alignment fitted on the
//! centres, and how often a free point has the same observable signature in both.

use nalgebra::{Point2, Vector2};
use roc_core::synthetic::SplitMix64;
use roc_core::{Map, ObservableView, observe_observable};

use crate::error::LearnError;

/// One landmark of the true map against its learned counterpart (same id).
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkComparison {
    /// The id.
    pub id: String,
    /// Distance between the aligned learned centre and the true centre, m.
    pub center_error: f64,
    /// Relative error of the footprint's sides (longer side against longer side, shorter
    /// against shorter), the larger of the two.
    pub size_error: f64,
    /// Relative error of the height.
    pub height_error: f64,
}

/// The comparison of a learned map with the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Per landmark found in both, in the true map's order.
    pub landmarks: Vec<LandmarkComparison>,
    /// True landmarks the learned map lacks.
    pub missing: Vec<String>,
    /// Learned landmarks the true map lacks.
    pub extra: Vec<String>,
    /// `truth_from_learned`: rotation (rad) and translation (m) of the alignment.
    pub alignment: (f64, [f64; 2]),
    /// Root mean square of the centre errors, m.
    pub center_rms: f64,
    /// Largest size error.
    pub size_error_max: f64,
    /// Share of sampled free points of the true map whose observable signature (over the
    /// landmarks both maps have) is the same in the learned map, at the aligned point.
    pub signature_agreement: f64,
    /// Free points sampled.
    pub samples: usize,
}

/// A footprint's sides, longer first, m: the first two edges of a box, √area otherwise.
fn sides(l: &roc_core::Landmark) -> [f64; 2] {
    let v = l.footprint.vertices();
    let (a, b) = if v.len() == 4 {
        ((v[1] - v[0]).norm(), (v[2] - v[1]).norm())
    } else {
        let s = l.footprint.area().sqrt();
        (s, s)
    };
    [a.max(b), a.min(b)]
}

/// The rigid transform `to ≈ R·from + t` minimising the squared distances (2-D Kabsch).
fn fit_rigid(from: &[Point2<f64>], to: &[Point2<f64>]) -> (f64, Vector2<f64>) {
    let n = from.len() as f64;
    let cf = from.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let ct = to.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (f, t) in from.iter().zip(to) {
        let (a, b) = (f.coords - cf, t.coords - ct);
        sxx += a.x * b.x + a.y * b.y;
        sxy += a.x * b.y - a.y * b.x;
    }
    let theta = sxy.atan2(sxx);
    let r = nalgebra::Rotation2::new(theta);
    (theta, ct - r * cf)
}

/// `truth_from_learned` = (rotation rad, translation m): the rigid transform fitted on the
/// centres of the landmarks both maps have (by id); at least two.
pub fn alignment(learned: &Map, truth: &Map) -> Result<(f64, [f64; 2]), LearnError> {
    let (from, to): (Vec<Point2<f64>>, Vec<Point2<f64>>) = truth
        .landmarks()
        .iter()
        .filter_map(|l| {
            let k = learned.landmark_index(&l.id)?;
            Some((
                learned.landmarks()[k].footprint.centroid(),
                l.footprint.centroid(),
            ))
        })
        .unzip();
    if from.len() < 2 {
        return Err(LearnError::TooFewLandmarks {
            seen: learned.landmarks().len(),
            placed: from.len(),
        });
    }
    let (theta, t) = fit_rigid(&from, &to);
    Ok((theta, [t.x, t.y]))
}

/// `learned` with its landmarks in `truth`'s order (the ones both have first), so that pair
/// `k` of both maps relates the same two landmarks in the same order.
fn reordered(learned: &Map, truth: &Map) -> Result<Map, LearnError> {
    let mut spec: roc_core::spec::MapSpec =
        toml::from_str(learned.source()).map_err(|e| LearnError::InvalidMap(e.to_string()))?;
    let rank = |id: &str| truth.landmark_index(id).unwrap_or(usize::MAX);
    spec.landmark.sort_by_key(|l| rank(&l.get_ref().id));
    let text = toml::to_string(&spec).map_err(|e| LearnError::InvalidMap(e.to_string()))?;
    Map::from_toml(&text).map_err(|e| LearnError::InvalidMap(e.to_string()))
}

/// Compares `learned` with `truth`: landmarks matched by id; the alignment is fitted on the
/// matched centres; `samples` free points of the true map (seeded) are checked for the same
/// observable signature. At least two landmarks must match.
pub fn compare(
    learned: &Map,
    truth: &Map,
    samples: usize,
    seed: u64,
) -> Result<Comparison, LearnError> {
    let learned = reordered(learned, truth)?;
    let common: Vec<(usize, usize)> = truth
        .landmarks()
        .iter()
        .enumerate()
        .filter_map(|(t, l)| learned.landmark_index(&l.id).map(|k| (t, k)))
        .collect();
    let missing = truth
        .landmarks()
        .iter()
        .filter(|l| learned.landmark_index(&l.id).is_none())
        .map(|l| l.id.clone())
        .collect();
    let extra = learned
        .landmarks()
        .iter()
        .filter(|l| truth.landmark_index(&l.id).is_none())
        .map(|l| l.id.clone())
        .collect();
    if common.len() < 2 {
        return Err(LearnError::TooFewShared {
            shared: common.len(),
            learned: learned
                .landmarks()
                .iter()
                .map(|l| l.id.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let from: Vec<Point2<f64>> = common
        .iter()
        .map(|&(_, k)| learned.landmarks()[k].footprint.centroid())
        .collect();
    let to: Vec<Point2<f64>> = common
        .iter()
        .map(|&(t, _)| truth.landmarks()[t].footprint.centroid())
        .collect();
    let (theta, t) = fit_rigid(&from, &to);
    let r = nalgebra::Rotation2::new(theta);
    let landmarks: Vec<LandmarkComparison> = common
        .iter()
        .zip(from.iter().zip(&to))
        .map(|(&(ti, ki), (f, c))| {
            let (lt, ll) = (&truth.landmarks()[ti], &learned.landmarks()[ki]);
            let aligned = r * f + t;
            let (st, sl) = (sides(lt), sides(ll));
            let size_error = ((sl[0] - st[0]).abs() / st[0]).max((sl[1] - st[1]).abs() / st[1]);
            LandmarkComparison {
                id: lt.id.clone(),
                center_error: (aligned - c).norm(),
                size_error,
                height_error: (ll.height - lt.height).abs() / lt.height,
            }
        })
        .collect();
    let center_rms = (landmarks
        .iter()
        .map(|l| l.center_error.powi(2))
        .sum::<f64>()
        / landmarks.len() as f64)
        .sqrt();
    let size_error_max = landmarks.iter().map(|l| l.size_error).fold(0.0, f64::max);

    // Signatures over the common landmarks: pair k of the true map is (a, b) in map order;
    // in the reordered learned map the common landmarks come first in the same order.
    let truth_pairs: Vec<Option<usize>> = truth
        .pairs()
        .iter()
        .map(|&(a, b)| {
            let (ka, kb) = (
                learned.landmark_index(&truth.landmarks()[a].id)?,
                learned.landmark_index(&truth.landmarks()[b].id)?,
            );
            learned.pairs().iter().position(|&p| p == (ka, kb))
        })
        .collect();
    let inverse = r.inverse();
    let mut rng = SplitMix64::new(seed);
    let (mut drawn, mut same, mut tries) = (0usize, 0usize, 0usize);
    while drawn < samples && tries < samples * 100 {
        tries += 1;
        let b = truth.bounds;
        let p = Point2::new(rng.uniform(b.min.x, b.max.x), rng.uniform(b.min.y, b.max.y));
        let ObservableView::Relations { pairs: tp, .. } = observe_observable(truth, p) else {
            continue;
        };
        drawn += 1;
        let q = Point2::from(inverse * (p.coords - t));
        let ObservableView::Relations { pairs: lp, .. } = observe_observable(&learned, q) else {
            continue;
        };
        let agree = truth_pairs
            .iter()
            .zip(&tp)
            .all(|(k, rel)| k.is_none_or(|k| lp[k] == *rel));
        same += usize::from(agree);
    }
    Ok(Comparison {
        landmarks,
        missing,
        extra,
        alignment: (theta, [t.x, t.y]),
        center_rms,
        size_error_max,
        signature_agreement: if drawn > 0 {
            same as f64 / drawn as f64
        } else {
            0.0
        },
        samples: drawn,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rigid_fit_recovers_a_known_transform() {
        let from = [
            Point2::new(0.0, 0.0),
            Point2::new(2.0, 0.5),
            Point2::new(-1.0, 3.0),
        ];
        let (theta, t) = (0.7, Vector2::new(3.0, -2.0));
        let r = nalgebra::Rotation2::new(theta);
        let to: Vec<Point2<f64>> = from.iter().map(|p| r * p + t).collect();
        let (got, shift) = fit_rigid(&from, &to);
        assert!((got - theta).abs() < 1e-12 && (shift - t).norm() < 1e-12);
    }

    /// `room_6` with every box's sides scaled by `factor`.
    fn room_scaled(factor: f64) -> Map {
        let text = include_str!("../../../maps/room_6.toml");
        let mut spec: roc_core::spec::MapSpec = toml::from_str(text).expect("spec");
        for l in &mut spec.landmark {
            let l = l.get_mut();
            l.size = l.size.map(|s| s.map(|x| x * factor));
        }
        Map::from_toml(&toml::to_string(&spec).expect("toml")).expect("map")
    }

    /// What the 90 % agreement target asks of a learner: on `room_6`, boxes 1 % too large or
    /// small already cost 7 points, 2 % too small 13 (README, "Learn the map").
    #[test]
    fn agreement_drops_below_ninety_percent_with_boxes_two_percent_small() {
        let truth = room_scaled(1.0);
        let agreement = |f: f64| compare(&room_scaled(f), &truth, 4000, 0x5eed).expect("compare");
        let (small, large, smaller) = (agreement(0.99), agreement(1.01), agreement(0.98));
        for c in [&small, &large] {
            assert!((0.90..0.95).contains(&c.signature_agreement), "{c:?}");
        }
        assert!(smaller.signature_agreement < 0.90, "{smaller:?}");
        assert!(small.center_rms < 1e-9 && (small.size_error_max - 0.01).abs() < 1e-9);
    }

    #[test]
    fn a_map_against_itself_agrees_everywhere() {
        let map = Map::from_toml(roc_core::THREE_BOXES_TOML).expect("map");
        let c = compare(&map, &map, 300, 3).expect("compare");
        assert!(c.center_rms < 1e-9 && c.size_error_max < 1e-9);
        assert_eq!(c.signature_agreement, 1.0);
        assert_eq!(c.samples, 300);
    }
}
