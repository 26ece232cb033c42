//! The report's tables as CSV: a header row, fractions with 4 decimals, empty for no value.
//!
//! Region ids and method names are written as they are (no quoting): they are expected to be
//! made of `[A-Za-z0-9_-]`.

use pqs_filter::evaluation::{MethodReport, Report, Score};

/// A report's tables as CSV.
pub trait ReportCsv {
    /// Table 2 as CSV: `region,frames,objects_0,objects_1,objects_2,objects_3`, then
    /// `<m>_accuracy` for every method, then `<m>_accuracy_n` for every method; one row per
    /// region (`objects_3` counts 3 or more landmarks).
    fn table2_csv(&self) -> String;

    /// Table 3 as CSV: `objects,frames,share`, then `<m>_accuracy` for every method, then
    /// `<m>_accuracy_n` for every method; one row per bucket 0, 1, 2, 3 (3 = 3 or more).
    fn table3_csv(&self) -> String;

    /// The row-normalised confusion matrix of `method` as CSV: header `true,<ids…>,none`, one
    /// row per true region; `None` if there is no such method.
    fn confusion_csv(&self, method: &str) -> Option<String>;
}

impl ReportCsv for Report {
    fn table2_csv(&self) -> String {
        let mut out = String::from("region,frames,objects_0,objects_1,objects_2,objects_3");
        out.push_str(&self.csv_score_headers());
        out.push('\n');
        for (k, (id, objects)) in self.regions.iter().zip(&self.objects_by_region).enumerate() {
            let counts: Vec<String> = objects.iter().map(u64::to_string).collect();
            out.push_str(&format!(
                "{id},{},{}{}\n",
                objects.iter().sum::<u64>(),
                counts.join(","),
                self.csv_score_cells(|m| m.by_region.get(k).map(|g| g.score))
            ));
        }
        out
    }

    fn table3_csv(&self) -> String {
        let mut out = String::from("objects,frames,share");
        out.push_str(&self.csv_score_headers());
        out.push('\n');
        let totals = self.objects_total();
        for (b, frames) in totals.iter().enumerate() {
            let share = (self.frames_evaluated > 0).then_some(self.objects_per_frame[b]);
            out.push_str(&format!(
                "{b},{frames},{}{}\n",
                frac(share),
                self.csv_score_cells(|m| Some(m.by_objects[b].score))
            ));
        }
        out
    }

    fn confusion_csv(&self, method: &str) -> Option<String> {
        let c = &self.method(method)?.confusion;
        let mut out = format!("true,{}\n", c.labels.join(","));
        for (id, row) in c.row_labels.iter().zip(&c.rows) {
            let cells: Vec<String> = row.iter().map(|&v| frac(Some(v))).collect();
            out.push_str(&format!("{id},{}\n", cells.join(",")));
        }
        Some(out)
    }
}

/// The method columns of the CSV tables.
trait CsvColumns {
    /// `,<m>_accuracy` for every method, then `,<m>_accuracy_n` for every method.
    fn csv_score_headers(&self) -> String;

    /// Cells matching [`CsvColumns::csv_score_headers`], each with its leading comma.
    fn csv_score_cells(&self, pick: impl Fn(&MethodReport) -> Option<Score>) -> String;
}

impl CsvColumns for Report {
    fn csv_score_headers(&self) -> String {
        let plain = self.methods.iter().map(|m| format!(",{}_accuracy", m.name));
        let n = self
            .methods
            .iter()
            .map(|m| format!(",{}_accuracy_n", m.name));
        plain.chain(n).collect()
    }

    fn csv_score_cells(&self, pick: impl Fn(&MethodReport) -> Option<Score>) -> String {
        let scores: Vec<Option<Score>> = self.methods.iter().map(pick).collect();
        let plain = scores.iter().map(|s| s.and_then(|s| s.accuracy()));
        let n = scores.iter().map(|s| s.and_then(|s| s.accuracy_n()));
        plain.chain(n).map(|v| format!(",{}", frac(v))).collect()
    }
}

/// A fraction with 4 decimals, or the empty string.
fn frac(value: Option<f64>) -> String {
    value.map_or_else(String::new, |v| format!("{v:.4}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pqs_filter::evaluation::test_support::sample_report;
    use pqs_filter::evaluation::{Evaluation, RegionSet};

    #[test]
    fn table2_csv_rows() {
        let csv = sample_report().table2_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(
            lines[0],
            "region,frames,objects_0,objects_1,objects_2,objects_3,\
             pp_accuracy,pqs_accuracy,pp_accuracy_n,pqs_accuracy_n"
        );
        assert_eq!(lines[2], "R2,4,0,1,1,2,0.2500,0.5000,0.7500,0.7500");
        for line in &lines {
            assert_eq!(line.split(',').count(), 10);
        }
    }

    #[test]
    fn table3_csv_rows() {
        let csv = sample_report().table3_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 5);
        assert_eq!(
            lines[0],
            "objects,frames,share,pp_accuracy,pqs_accuracy,pp_accuracy_n,pqs_accuracy_n"
        );
        assert_eq!(lines[1], "0,1,0.1111,0.0000,0.0000,1.0000,1.0000");
        assert!(lines[4].starts_with("3,2,0.2222,"));
    }

    #[test]
    fn confusion_csv_rows() {
        let r = sample_report();
        let csv = r.confusion_csv("pqs").expect("pqs");
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[0], "true,R1,R2,R3,none");
        assert_eq!(lines[1], "R1,0.6667,0.3333,0.0000,0.0000");
        assert!(r.confusion_csv("nope").is_none());
    }

    #[test]
    fn empty_is_blank() {
        let regions = RegionSet {
            ids: vec!["A".into()],
            neighbours: vec![],
        };
        let r = Evaluation::new(regions, &["m"]).report();
        assert_eq!(r.table3_csv().lines().nth(1), Some("0,0,,,"));
        assert_eq!(r.table2_csv().lines().nth(1), Some("A,0,0,0,0,0,,"));
    }
}
