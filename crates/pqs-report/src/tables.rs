//! The report as aligned text tables, laid out like the paper's Tables 1–3.
//!
//! Accuracies are percentages with one decimal ("53.7"); an empty bucket prints as "-".

use pqs_filter::evaluation::interval::FEW_FRAMES;
use pqs_filter::evaluation::{
    Interval, MethodReport, OBJECT_BUCKETS, Report, Score, ScoreInterval,
};

/// The paper's tables of a report as aligned text.
pub trait ReportText {
    /// Table 1: the row-normalised confusion matrix of `method` in percent (zero cells "-"),
    /// with each row's frame count; `None` if there is no such method.
    fn table1_text(&self, method: &str) -> Option<String>;

    /// Table 2: per region, #images, landmarks per image (counts of 0, 1, 2, ≥3), then each
    /// method's accuracy and each method's accuracy-n; a last row "All". A region with fewer
    /// than [`FEW_FRAMES`] frames has a `*` after its count, explained below the table.
    fn table2_text(&self) -> String;

    /// Table 3: per number of landmarks (0, 1, 2, 3+), #images, their share, then each
    /// method's accuracy and accuracy-n; a last row "All".
    fn table3_text(&self) -> String;

    /// The 95 % intervals of Table 3's accuracies: per landmark bucket and over all frames,
    /// each method's accuracy then accuracy-n interval in percent ("lo–hi"), from the block
    /// bootstrap (see [`pqs_filter::evaluation::interval`]).
    fn intervals_text(&self) -> String;

    /// Frame counts, landmarks per frame and each method's overall accuracy and accuracy-n.
    fn overall_text(&self) -> String;

    /// One row per method: its accuracy per landmark bucket and over all frames, the 95 %
    /// interval of the overall accuracy, accuracy-n and the median distance: Tables 2 and 3
    /// condensed to fit 100 columns whatever the map (the full tables grow with the modes
    /// and regions).
    fn summary_text(&self) -> String;
}

impl ReportText for Report {
    fn table1_text(&self, method: &str) -> Option<String> {
        let m = self.method(method)?;
        let c = &m.confusion;
        let mut header = vec!["true\\output".to_owned()];
        header.extend(c.labels.iter().cloned());
        header.push("#im".to_owned());
        let mut rows = vec![header];
        for ((id, row), counts) in c.row_labels.iter().zip(&c.rows).zip(&c.counts) {
            let mut line = vec![id.clone()];
            line.extend(row.iter().map(|&v| {
                if v > 0.0 {
                    pct(Some(v))
                } else {
                    "-".to_owned()
                }
            }));
            line.push(counts.iter().sum::<u64>().to_string());
            rows.push(line);
        }
        Some(format!(
            "Table 1. Confusion matrix of {} (%): rows = true region, columns = output.\n{}",
            m.name,
            align(&rows)
        ))
    }

    fn table2_text(&self) -> String {
        let mut header: Vec<String> = ["Region", "#im", "0", "1", "2", "3+"]
            .map(str::to_owned)
            .to_vec();
        header.extend(self.score_headers());
        let mut rows = vec![header];
        let mut few = 0;
        for (k, (id, objects)) in self.regions.iter().zip(&self.objects_by_region).enumerate() {
            let frames = objects.iter().sum::<u64>();
            let mark = if (1..FEW_FRAMES).contains(&frames) {
                few += 1;
                "*"
            } else {
                ""
            };
            let mut line = vec![id.clone(), format!("{frames}{mark}")];
            line.extend(objects.iter().map(u64::to_string));
            line.extend(self.score_cells(|m| m.by_region.get(k).map(|g| g.score)));
            rows.push(line);
        }
        let mut all = vec!["All".to_owned(), self.frames_evaluated.to_string()];
        all.extend(self.objects_total().iter().map(u64::to_string));
        all.extend(self.score_cells(|m| Some(m.overall)));
        rows.push(all);
        let note = if few > 0 {
            format!(
                "* {few} region(s) with fewer than {FEW_FRAMES} frames (about a second): \
                 their accuracies say little.\n"
            )
        } else {
            String::new()
        };
        format!(
            "Table 2. Accuracy per region (%), with the number of landmarks per image.\n{}{note}",
            align(&rows)
        )
    }

    fn table3_text(&self) -> String {
        let mut header: Vec<String> = ["#Objects", "#Images", "Share(%)"]
            .map(str::to_owned)
            .to_vec();
        header.extend(self.score_headers());
        let mut rows = vec![header];
        let totals = self.objects_total();
        for (b, frames) in totals.iter().enumerate() {
            let label = if b + 1 == OBJECT_BUCKETS {
                format!("{b}+")
            } else {
                b.to_string()
            };
            let share = (self.frames_evaluated > 0).then_some(self.objects_per_frame[b]);
            let mut line = vec![label, frames.to_string(), pct(share)];
            line.extend(self.score_cells(|m| Some(m.by_objects[b].score)));
            rows.push(line);
        }
        let share = (self.frames_evaluated > 0).then_some(1.0);
        let mut all = vec![
            "All".to_owned(),
            self.frames_evaluated.to_string(),
            pct(share),
        ];
        all.extend(self.score_cells(|m| Some(m.overall)));
        rows.push(all);
        format!(
            "Table 3. Accuracy per number of landmarks in the image (%).\n{}",
            align(&rows)
        )
    }

    fn intervals_text(&self) -> String {
        let mut header = vec!["#Objects".to_owned()];
        header.extend(self.score_headers());
        let mut rows = vec![header];
        let cells = |pick: &dyn Fn(&MethodReport) -> Option<ScoreInterval>| -> Vec<String> {
            let cis: Vec<Option<ScoreInterval>> = self.methods.iter().map(pick).collect();
            let plain = cis.iter().map(|c| range_cell(c.map(|c| c.accuracy)));
            let n = cis.iter().map(|c| range_cell(c.map(|c| c.accuracy_n)));
            plain.chain(n).collect()
        };
        for b in 0..OBJECT_BUCKETS {
            let label = if b + 1 == OBJECT_BUCKETS {
                format!("{b}+")
            } else {
                b.to_string()
            };
            let mut line = vec![label];
            line.extend(cells(&|m| m.by_objects[b].ci));
            rows.push(line);
        }
        let mut all = vec!["All".to_owned()];
        all.extend(cells(&|m| m.overall_ci));
        rows.push(all);
        format!(
            "95 % intervals of Table 3 (%): bootstrap over {}-frame blocks (10 s at 30 Hz).\n{}",
            pqs_filter::evaluation::interval::BLOCK_FRAMES,
            align(&rows)
        )
    }

    fn overall_text(&self) -> String {
        let shares: Vec<String> = (0..OBJECT_BUCKETS)
            .map(|b| {
                let plus = if b + 1 == OBJECT_BUCKETS { "+" } else { "" };
                let share = (self.frames_evaluated > 0).then_some(self.objects_per_frame[b]);
                format!("{b}{plus}: {}", pct(share))
            })
            .collect();
        let distances = self.methods.iter().any(|m| m.median_distance.is_some());
        let mut header = ["Method", "Accuracy(%)", "Accuracy-n(%)"]
            .map(str::to_owned)
            .to_vec();
        if distances {
            header.push("Median dist(m)".to_owned());
        }
        let mut rows = vec![header];
        for m in &self.methods {
            let mut row = vec![
                m.name.clone(),
                pct(m.overall.accuracy()),
                pct(m.overall.accuracy_n()),
            ];
            if distances {
                row.push(distance_cell(m));
            }
            rows.push(row);
        }
        format!(
            "Frames: {}, evaluated: {}\nLandmarks per frame (%): {}\n{}",
            self.frames,
            self.frames_evaluated,
            shares.join("  "),
            align(&rows)
        )
    }

    fn summary_text(&self) -> String {
        let distances = self.methods.iter().any(|m| m.median_distance.is_some());
        let mut header = vec!["Method".to_owned()];
        header.extend((0..OBJECT_BUCKETS).map(|b| {
            if b + 1 == OBJECT_BUCKETS {
                format!("{b}+")
            } else {
                b.to_string()
            }
        }));
        header.extend(["All", "95 % interval", "All-n"].map(str::to_owned));
        if distances {
            header.push("Median dist(m)".to_owned());
        }
        let mut rows = vec![header];
        for m in &self.methods {
            let mut row = vec![m.name.clone()];
            row.extend(m.by_objects.iter().map(|o| pct(o.score.accuracy())));
            row.push(pct(m.overall.accuracy()));
            row.push(range_cell(m.overall_ci.map(|c| c.accuracy)));
            row.push(pct(m.overall.accuracy_n()));
            if distances {
                row.push(distance_cell(m));
            }
            rows.push(row);
        }
        format!(
            "Accuracy (%) by landmarks in the image, over all {} frames (All-n: a neighbour counts \
             as right).\n{}",
            self.frames_evaluated,
            align(&rows)
        )
    }
}

/// The method columns of Tables 2 and 3.
trait ScoreColumns {
    /// Column headers "<m>(%)" for every method, then "<m>-n(%)" for every method.
    fn score_headers(&self) -> Vec<String>;

    /// Cells matching [`ScoreColumns::score_headers`] for the score `pick` selects from each method.
    fn score_cells(&self, pick: impl Fn(&MethodReport) -> Option<Score>) -> Vec<String>;
}

impl ScoreColumns for Report {
    fn score_headers(&self) -> Vec<String> {
        let plain = self.methods.iter().map(|m| format!("{}(%)", m.name));
        let n = self.methods.iter().map(|m| format!("{}-n(%)", m.name));
        plain.chain(n).collect()
    }

    fn score_cells(&self, pick: impl Fn(&MethodReport) -> Option<Score>) -> Vec<String> {
        let scores: Vec<Option<Score>> = self.methods.iter().map(pick).collect();
        let plain = scores.iter().map(|s| pct(s.and_then(|s| s.accuracy())));
        let n = scores.iter().map(|s| pct(s.and_then(|s| s.accuracy_n())));
        plain.chain(n).collect()
    }
}

/// An interval of fractions as percentages ("12.2–60.3"), or "-".
fn range_cell(interval: Option<Interval>) -> String {
    interval.map_or_else(
        || "-".to_owned(),
        |i| format!("{:.1}–{:.1}", 100.0 * i.lo, 100.0 * i.hi),
    )
}

/// A method's median distance from the truth in metres with two decimals, or "-".
fn distance_cell(m: &MethodReport) -> String {
    m.median_distance
        .map_or("-".to_owned(), |d| format!("{d:.2}"))
}

/// A fraction as a percentage with one decimal, or "-".
fn pct(value: Option<f64>) -> String {
    value.map_or_else(|| "-".to_owned(), |v| format!("{:.1}", v * 100.0))
}

/// Lays out `rows` (the first is the header) in columns two spaces apart: the first column
/// left-aligned, the others right-aligned; one line per row, each ending in a newline.
pub(crate) fn align(rows: &[Vec<String>]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut widths = vec![0; columns];
    for row in rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (k, (cell, &w)) in row.iter().zip(&widths).enumerate() {
            if k == 0 {
                line.push_str(&format!("{cell:<w$}"));
            } else {
                line.push_str(&format!("  {cell:>w$}"));
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::{OBJECT_BUCKETS, pct};
    use pqs_filter::evaluation::test_support::sample_report;
    use pqs_filter::evaluation::{Evaluation, RegionSet};

    #[test]
    fn table1_aligned() {
        let r = sample_report();
        let t = r.table1_text("pp").expect("pp");
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 5); // title, header, 3 regions
        assert!(lines[0].contains("pp"));
        assert!(lines[1].starts_with("true\\output"));
        assert!(lines[1].contains("none"));
        // R2 row: 25 % everywhere, 4 frames.
        assert_eq!(
            lines[3].split_whitespace().collect::<Vec<_>>(),
            ["R2", "25.0", "25.0", "25.0", "25.0", "4"]
        );
        // Every data line is as long as the header (right-aligned last column).
        for line in &lines[2..] {
            assert_eq!(line.len(), lines[1].len());
        }
        assert!(r.table1_text("nope").is_none());
    }

    #[test]
    fn table2_rows() {
        let t = sample_report().table2_text();
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 7); // title, header, 3 regions, All, the few-frames note
        assert_eq!(
            lines[1].split_whitespace().collect::<Vec<_>>(),
            [
                "Region", "#im", "0", "1", "2", "3+", "pp(%)", "pqs(%)", "pp-n(%)", "pqs-n(%)"
            ]
        );
        assert_eq!(
            lines[3].split_whitespace().collect::<Vec<_>>(),
            [
                "R2", "4*", "0", "1", "1", "2", "25.0", "50.0", "75.0", "75.0"
            ]
        );
        assert!(lines[6].starts_with("* 3 region(s) with fewer than 30 frames"));
        assert_eq!(
            lines[5].split_whitespace().collect::<Vec<_>>(),
            [
                "All", "9", "1", "3", "3", "2", "33.3", "55.6", "66.7", "88.9"
            ]
        );
    }

    #[test]
    fn table3_rows() {
        let t = sample_report().table3_text();
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 7);
        assert_eq!(
            lines[3].split_whitespace().collect::<Vec<_>>(),
            ["1", "3", "33.3", "0.0", "33.3", "0.0", "66.7"]
        );
        assert!(lines[5].starts_with("3+"));
    }

    #[test]
    fn one_block_of_frames_has_no_interval_rows() {
        // The sample's ten frames are one block, which resamples only to itself: no interval
        // (it printed the point estimate as one, "33.3–33.3").
        let t = sample_report().intervals_text();
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 7); // title, header, 4 buckets, All
        assert_eq!(
            lines[6].split_whitespace().collect::<Vec<_>>(),
            ["All", "-", "-", "-", "-"]
        );
        assert_eq!(lines[2].split_whitespace().nth(1), Some("-"));
    }

    #[test]
    fn summary_rows_fit_100_columns() {
        let r = sample_report();
        let t = r.summary_text();
        assert!(t.lines().all(|l| l.chars().count() <= 100), "{t}");
        let pqs = t.lines().find(|l| l.starts_with("pqs")).expect("pqs line");
        let cells: Vec<&str> = pqs.split_whitespace().collect();
        let m = r.method("pqs").expect("pqs");
        assert_eq!(cells[OBJECT_BUCKETS + 1], pct(m.overall.accuracy()));
        assert_eq!(cells[OBJECT_BUCKETS + 3], pct(m.overall.accuracy_n()));
        assert_eq!(
            cells.len(),
            OBJECT_BUCKETS + 4 + usize::from(m.median_distance.is_some())
        );
    }

    #[test]
    fn overall_and_empty_buckets() {
        let t = sample_report().overall_text();
        assert!(t.starts_with("Frames: 10, evaluated: 9\n"));
        let pqs = t.lines().find(|l| l.starts_with("pqs")).expect("pqs line");
        assert_eq!(
            pqs.split_whitespace().collect::<Vec<_>>(),
            ["pqs", "55.6", "88.9"]
        );

        let regions = RegionSet {
            ids: vec!["A".into()],
            neighbours: vec![],
        };
        let r = Evaluation::new(regions, &["m"]).report();
        let t3 = r.table3_text();
        assert_eq!(
            t3.lines()
                .nth(2)
                .map(|l| l.split_whitespace().collect::<Vec<_>>()),
            Some(vec!["0", "0", "-", "-", "-"])
        );
        assert_eq!(
            r.table2_text()
                .lines()
                .nth(2)
                .map(|l| l.split_whitespace().collect::<Vec<_>>()),
            Some(vec!["A", "0", "0", "0", "0", "0", "-", "-"])
        );
        assert!(r.overall_text().contains("0: -"));
    }
}
