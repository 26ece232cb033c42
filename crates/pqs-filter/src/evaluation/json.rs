//! The report as JSON, with a stable contract.

use serde_json::{Value, json};

use super::{Confusion, MethodReport, Report, Score, ScoreInterval};

impl Report {
    /// The report as JSON.
    ///
    /// Stable contract (further keys may be added alongside):
    /// `{"frames": N, "frames_evaluated": M, "objects_per_frame": [f0, f1, f2, f3] (`null`
    /// when M is 0),
    /// "modes": {"<method>": {"overall": {"accuracy", "accuracy_n", "frames",
    /// "median_distance_m"},
    /// "by_objects": [{"objects": 0, "frames", "accuracy", "accuracy_n"}, …],
    /// "by_region": [{"region": "R1", "frames", "objects": [c0, c1, c2, c3], "accuracy",
    /// "accuracy_n"}, …], "confusion": {"labels": [ids…, "none"], "rows": [[…]],
    /// "counts": [[…]]}}}}`. Accuracies are fractions, `null` for empty buckets. Every
    /// score also has `"accuracy_ci95"` and `"accuracy_n_ci95"` (`{"lo", "hi"}` or `null`),
    /// and every `by_region` row `"few_frames"`; perceptual procedures whose tie sets were
    /// recorded have `"tie_set_mean"` (regions per answer) in `overall` and `by_objects`, and
    /// `"unanswered"` (frames without evidence) in `overall`. If method names repeat, the last one wins
    /// in `"modes"`.
    pub fn to_json(&self) -> Value {
        let modes: serde_json::Map<String, Value> = self
            .methods
            .iter()
            .map(|m| (m.name.clone(), method_json(m)))
            .collect();
        json!({
            "frames": self.frames,
            "frames_evaluated": self.frames_evaluated,
            // Shares of no frame are none, not zeros that sum to 0.
            "objects_per_frame": (self.frames_evaluated > 0).then_some(self.objects_per_frame),
            "regions": self.regions,
            "modes": modes,
        })
    }
}

fn method_json(m: &MethodReport) -> Value {
    let by_objects: Vec<Value> = m
        .by_objects
        .iter()
        .map(|o| {
            let mut v = score_json(&o.score, o.ci);
            v["objects"] = json!(o.objects);
            if let Some(t) = m.tie_sets {
                v["tie_set_mean"] = json!(t[usize::from(o.objects)].mean());
            }
            v
        })
        .collect();
    let by_region: Vec<Value> = m
        .by_region
        .iter()
        .map(|g| {
            let mut v = score_json(&g.score, g.ci);
            v["region"] = json!(g.region);
            v["objects"] = json!(g.objects);
            v["few_frames"] = json!(g.few_frames());
            v
        })
        .collect();
    let mut overall = score_json(&m.overall, m.overall_ci);
    overall["median_distance_m"] = json!(m.median_distance);
    if let Some(t) = m.tie_sets_overall() {
        overall["tie_set_mean"] = json!(t.mean());
        overall["unanswered"] = json!(t.unanswered);
    }
    json!({
        "overall": overall,
        "by_objects": by_objects,
        "by_region": by_region,
        "confusion": confusion_json(&m.confusion),
    })
}

fn score_json(s: &Score, ci: Option<ScoreInterval>) -> Value {
    json!({
        "frames": s.frames,
        "accuracy": s.accuracy(),
        "accuracy_n": s.accuracy_n(),
        "accuracy_ci95": ci.map(|c| c.accuracy),
        "accuracy_n_ci95": ci.map(|c| c.accuracy_n),
    })
}

fn confusion_json(c: &Confusion) -> Value {
    json!({
        "row_labels": c.row_labels,
        "labels": c.labels,
        "rows": c.rows,
        "counts": c.counts,
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_support::sample_report;
    use super::super::{Evaluation, RegionSet};

    #[test]
    fn contract_keys() {
        let v = sample_report().to_json();
        assert_eq!(v["frames"], 10);
        assert_eq!(v["frames_evaluated"], 9);
        let opf = v["objects_per_frame"].as_array().expect("array");
        assert_eq!(opf.len(), 4);
        let modes = v["modes"].as_object().expect("object");
        assert_eq!(modes.len(), 2);
        let pp = &modes["pp"];
        let overall = &pp["overall"];
        assert!((overall["accuracy"].as_f64().expect("f64") - 3.0 / 9.0).abs() < 1e-12);
        assert!((overall["accuracy_n"].as_f64().expect("f64") - 6.0 / 9.0).abs() < 1e-12);
        let by_objects = pp["by_objects"].as_array().expect("array");
        assert_eq!(by_objects.len(), 4);
        for (k, o) in by_objects.iter().enumerate() {
            assert_eq!(o["objects"], k);
            for key in ["frames", "accuracy", "accuracy_n"] {
                assert!(o.get(key).is_some(), "by_objects missing {key}");
            }
        }
        let by_region = pp["by_region"].as_array().expect("array");
        assert_eq!(by_region.len(), 3);
        assert_eq!(by_region[0]["region"], "R1");
        assert_eq!(by_region[1]["frames"], 4);
        assert_eq!(by_region[1]["accuracy_n"], 0.75);
        assert_eq!(pp["confusion"]["labels"][3], "none");
        assert_eq!(pp["confusion"]["rows"][1][0], 0.25);
        assert!(modes["pqs"]["overall"]["accuracy"].is_f64());
    }

    #[test]
    fn empty_buckets_are_null() {
        let regions = RegionSet {
            ids: vec!["A".into()],
            neighbours: vec![],
        };
        let v = Evaluation::new(regions, &["m"]).report().to_json();
        assert!(v["modes"]["m"]["overall"]["accuracy"].is_null());
        assert!(v["modes"]["m"]["by_objects"][2]["accuracy_n"].is_null());
        assert!(v["modes"]["m"]["by_region"][0]["accuracy"].is_null());
        assert!(v["objects_per_frame"].is_null(), "no frame, no shares");
        // Serialises without NaN.
        let text = serde_json::to_string(&v).expect("serialises");
        assert!(!text.contains("NaN"));
    }
}
