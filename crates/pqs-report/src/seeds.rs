//! A report over seeds as aligned text.

use pqs_filter::evaluation::interval::SeedStats;
use pqs_filter::evaluation::{MethodReport, OBJECT_BUCKETS, SeedSummary, SeedsReport};

use crate::tables::align;

/// A report over seeds as aligned text.
pub trait SeedsText {
    /// Two aligned tables: per method, mean ± sd (min) of the accuracy overall, overall-n
    /// and per landmark bucket, in percent; then the 95 % intervals of those means.
    fn text(&self) -> String;
}

impl SeedsText for SeedsReport {
    fn text(&self) -> String {
        let header: Vec<String> = ["Method", "Overall", "Overall-n", "0", "1", "2", "3+"]
            .map(str::to_owned)
            .to_vec();
        let seeds = self.seeds.len();
        // A bucket some seeds never saw says over how many seeds its figures are.
        let cells = |m: &SeedSummary, f: &dyn Fn(&SeedStats) -> String| -> Vec<String> {
            let mut row = vec![m.name.clone()];
            row.extend(
                [&m.accuracy, &m.accuracy_n]
                    .into_iter()
                    .chain(&m.by_objects)
                    .map(|s| {
                        s.as_ref().map_or_else(
                            || "-".to_owned(),
                            |s| {
                                let n = if s.n < seeds {
                                    format!(" n={}", s.n)
                                } else {
                                    String::new()
                                };
                                format!("{}{n}", f(s))
                            },
                        )
                    }),
            );
            row
        };
        let mut spread = vec![header.clone()];
        let mut intervals = vec![header];
        for m in &self.methods {
            spread.push(cells(m, &|s| {
                format!(
                    "{:.1} ± {:.1} (min {:.1})",
                    100.0 * s.mean,
                    100.0 * s.sd,
                    100.0 * s.min
                )
            }));
            intervals.push(cells(m, &|s| {
                s.ci95.map_or_else(
                    || "-".to_owned(),
                    |c| format!("{:.1}–{:.1}", 100.0 * c.lo, 100.0 * c.hi),
                )
            }));
        }
        format!(
            "Accuracy over {} seeds (%): mean ± standard deviation (minimum).\n{}\n\
             95 % interval of the mean over seeds (Student's t, seeds independent).\n{}{}",
            self.seeds.len(),
            align(&spread),
            align(&intervals),
            tie_sets_text(self)
        )
    }
}

/// For the perceptual procedures with recorded tie sets, the mean over seeds of the
/// regions per answer in each landmark bucket (empty when none has them).
fn tie_sets_text(r: &SeedsReport) -> String {
    let mut rows = vec![
        ["Method", "All", "0", "1", "2", "3+"]
            .map(str::to_owned)
            .to_vec(),
    ];
    for m in &r.methods {
        let per_seed: Vec<&MethodReport> = r
            .reports
            .iter()
            .filter_map(|r| r.method(&m.name))
            .filter(|r| r.tie_sets.is_some())
            .collect();
        if per_seed.is_empty() {
            continue;
        }
        let mean_of = |pick: &dyn Fn(&MethodReport) -> Option<f64>| {
            let v: Vec<f64> = per_seed.iter().filter_map(|r| pick(r)).collect();
            if v.is_empty() {
                "-".to_owned()
            } else {
                format!("{:.2}", v.iter().sum::<f64>() / v.len() as f64)
            }
        };
        let mut row = vec![m.name.clone()];
        row.push(mean_of(&|r| r.tie_sets_overall()?.mean()));
        for b in 0..OBJECT_BUCKETS {
            row.push(mean_of(&|r| r.tie_sets?[b].mean()));
        }
        rows.push(row);
    }
    if rows.len() == 1 {
        return String::new();
    }
    format!(
        "\nTie sets (regions per answer, mean over seeds).\n{}",
        align(&rows)
    )
}
