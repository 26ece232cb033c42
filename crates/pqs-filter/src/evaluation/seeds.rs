//! The same experiment over several seeds: per method and landmark bucket, the mean, spread,
//! minimum and the 95 % interval of the mean of the per-seed accuracies.

use serde_json::{Value, json};

use super::interval::SeedStats;
use super::{MethodReport, OBJECT_BUCKETS, Report};

/// One method's accuracies over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedSummary {
    /// The method's name.
    pub name: String,
    /// Overall accuracy over seeds.
    pub accuracy: Option<SeedStats>,
    /// Overall accuracy-n over seeds.
    pub accuracy_n: Option<SeedStats>,
    /// Accuracy per landmark-count bucket (0, 1, 2, ≥3) over the seeds with frames in it.
    pub by_objects: [Option<SeedStats>; OBJECT_BUCKETS],
    /// Accuracy-n per landmark-count bucket over the seeds with frames in it.
    pub by_objects_n: [Option<SeedStats>; OBJECT_BUCKETS],
}

/// An experiment repeated over seeds: each seed's report and the summary across them.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedsReport {
    /// The seeds, in the order run.
    pub seeds: Vec<u64>,
    /// Each seed's report, in the same order.
    pub reports: Vec<Report>,
    /// Per method (in the order they first appear), its accuracies over the seeds that have it.
    pub methods: Vec<SeedSummary>,
}

impl SeedsReport {
    /// The summary of `runs` (seed, report); methods are those of any report, in the order
    /// they first appear, each summarised over the seeds that have it (`pp-view` is left out
    /// of a seed whose view rules are the map's own).
    pub fn new(runs: Vec<(u64, Report)>) -> SeedsReport {
        let (seeds, reports): (Vec<u64>, Vec<Report>) = runs.into_iter().unzip();
        let mut names: Vec<String> = Vec::new();
        for m in reports.iter().flat_map(|r| &r.methods) {
            if !names.contains(&m.name) {
                names.push(m.name.clone());
            }
        }
        let methods = names
            .into_iter()
            .map(|name| {
                let scores: Vec<&MethodReport> =
                    reports.iter().filter_map(|r| r.method(&name)).collect();
                SeedSummary {
                    accuracy: stats_over(&scores, |m| m.overall.accuracy()),
                    accuracy_n: stats_over(&scores, |m| m.overall.accuracy_n()),
                    by_objects: std::array::from_fn(|b| {
                        stats_over(&scores, |m| m.by_objects[b].score.accuracy())
                    }),
                    by_objects_n: std::array::from_fn(|b| {
                        stats_over(&scores, |m| m.by_objects[b].score.accuracy_n())
                    }),
                    name,
                }
            })
            .collect();
        SeedsReport {
            seeds,
            reports,
            methods,
        }
    }

    /// The summary of the method called `name`.
    pub fn method(&self, name: &str) -> Option<&SeedSummary> {
        self.methods.iter().find(|m| m.name == name)
    }

    /// Per landmark-count bucket, the smallest and largest share of frames over seeds.
    pub fn objects_share_range(&self) -> [(f64, f64); OBJECT_BUCKETS] {
        std::array::from_fn(|b| {
            self.reports
                .iter()
                .map(|r| r.objects_per_frame[b])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        })
    }

    /// As JSON: `{"seeds": [...], "modes": {"<method>": {"accuracy": stats, "accuracy_n":
    /// stats, "by_objects": [{"objects": 0, "accuracy": stats, "accuracy_n": stats}, …]}},
    /// "per_seed": [{"seed", "frames_evaluated", "objects_per_frame", "modes": {"<method>":
    /// {"overall", "by_objects"}}}]}`, where stats is `{"n", "mean", "sd", "min", "max",
    /// "ci95": {"lo", "hi"} | null}` or `null` when no seed had frames. Per-seed entries
    /// leave out the per-region rows and confusion matrices (a 400-region map would make
    /// them megabytes per seed).
    pub fn to_json(&self) -> Value {
        let modes: serde_json::Map<String, Value> = self
            .methods
            .iter()
            .map(|m| {
                let by_objects: Vec<Value> = (0..OBJECT_BUCKETS)
                    .map(|b| {
                        json!({
                            "objects": b,
                            "accuracy": m.by_objects[b],
                            "accuracy_n": m.by_objects_n[b],
                        })
                    })
                    .collect();
                (
                    m.name.clone(),
                    json!({
                        "accuracy": m.accuracy,
                        "accuracy_n": m.accuracy_n,
                        "by_objects": by_objects,
                    }),
                )
            })
            .collect();
        let per_seed: Vec<Value> = self
            .seeds
            .iter()
            .zip(&self.reports)
            .map(|(seed, r)| {
                let mut v = r.to_json();
                if let Some(modes) = v["modes"].as_object_mut() {
                    for m in modes.values_mut() {
                        if let Some(m) = m.as_object_mut() {
                            m.remove("by_region");
                            m.remove("confusion");
                        }
                    }
                }
                if let Some(o) = v.as_object_mut() {
                    o.remove("regions");
                    o.insert("seed".to_owned(), json!(seed));
                }
                v
            })
            .collect();
        json!({
            "seeds": self.seeds,
            "modes": modes,
            "per_seed": per_seed,
        })
    }
}

/// The statistics over seeds of `value` (seeds where it is `None` left out).
fn stats_over(
    methods: &[&MethodReport],
    value: impl Fn(&MethodReport) -> Option<f64>,
) -> Option<SeedStats> {
    let values: Vec<f64> = methods.iter().filter_map(|m| value(m)).collect();
    SeedStats::of(&values)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::sample_report;
    use super::*;

    #[test]
    fn two_identical_seeds_have_no_spread() {
        let r = SeedsReport::new(vec![(1, sample_report()), (2, sample_report())]);
        assert_eq!(r.seeds, [1, 2]);
        let pp = r.method("pp").expect("pp");
        let a = pp.accuracy.expect("frames");
        assert_eq!(a.n, 2);
        assert!((a.mean - 3.0 / 9.0).abs() < 1e-12);
        assert_eq!(a.sd, 0.0);
        assert_eq!(a.min, a.mean);
        let v = r.to_json();
        assert_eq!(v["seeds"][1], 2);
        assert_eq!(v["modes"]["pqs"]["by_objects"][3]["accuracy"]["n"], 2);
        assert!(v["per_seed"][0]["modes"]["pp"].get("confusion").is_none());
        assert_eq!(v["per_seed"][1]["seed"], 2);
    }

    /// Regression: a method missing from the first seed (`pp-view` where its view rules are
    /// the map's own) was dropped from the summary of every seed.
    #[test]
    fn a_method_the_first_seed_lacks_is_summarised_over_the_seeds_that_have_it() {
        let mut first = sample_report();
        first.methods.retain(|m| m.name != "pqs");
        let r = SeedsReport::new(vec![(1, first), (2, sample_report()), (3, sample_report())]);
        let pqs = r.method("pqs").expect("pqs kept");
        assert_eq!(pqs.accuracy.expect("frames").n, 2);
        assert_eq!(r.method("pp").expect("pp").accuracy.expect("frames").n, 3);
    }
}
