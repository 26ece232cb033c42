//! A standalone SVG heat map of a method's row-normalised confusion matrix (Table 1).

use std::fmt::Write as _;

use pqs_filter::evaluation::Report;

/// Side of a matrix cell, px.
const CELL: f64 = 22.0;
/// Approximate width of a label character at [`LABEL_FONT`], px.
const CHAR_W: f64 = 6.6;
/// Approximate width of a bold title character, px.
const TITLE_CHAR_W: f64 = 8.5;
/// Font size of the axis labels, px.
const LABEL_FONT: f64 = 11.0;
/// Font size of the values in the cells, px.
const VALUE_FONT: f64 = 9.0;
/// Cells at or above this value print it.
const SHOW_VALUE: f64 = 0.05;
/// Width of the colour scale bar, px.
const LEGEND_W: f64 = 16.0;
/// The colour of value 1 (value 0 is white).
const DARK_BLUE: [f64; 3] = [8.0, 48.0, 107.0];

/// A report's confusion matrix as an SVG heat map.
pub trait ReportSvg {
    /// The confusion matrix of `method` as a standalone SVG heat map: rows are the true
    /// regions, columns the outputs (plus "none"), cells shaded white → dark blue by their
    /// row-normalised value, values ≥ 5 % printed as integer percent, a colour scale 0–100 %
    /// and a title with the method's overall accuracy. `None` if there is no such method.
    fn confusion_svg(&self, method: &str) -> Option<String>;
}

impl ReportSvg for Report {
    fn confusion_svg(&self, method: &str) -> Option<String> {
        let m = self.method(method)?;
        let c = &m.confusion;
        let (n_rows, n_cols) = (c.row_labels.len(), c.labels.len());
        let longest = c
            .row_labels
            .iter()
            .chain(&c.labels)
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(0) as f64;
        let label_space = longest * CHAR_W + 8.0;
        let left = 30.0 + label_space;
        let top = 60.0 + label_space;
        let grid_w = n_cols as f64 * CELL;
        let grid_h = n_rows as f64 * CELL;
        let legend_h = grid_h.clamp(100.0, 220.0);
        let legend_x = left + grid_w + 30.0;
        let accuracy = m
            .overall
            .accuracy()
            .map_or_else(|| "-".to_owned(), |a| format!("{:.1} %", a * 100.0));
        let title = format!("Confusion matrix: {} (accuracy {accuracy})", m.name);
        let title_w = title.chars().count() as f64 * TITLE_CHAR_W;
        let width = (legend_x + LEGEND_W + 50.0).max(10.0 + title_w + 10.0);
        let height = top + grid_h.max(legend_h) + 20.0;

        let mut s = String::new();
        // Writing to a String cannot fail: the `fmt::Result`s are ignored throughout.
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif">"#
        );
        let _ = write!(
            s,
            "\n<defs><linearGradient id=\"scale\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\
             <stop offset=\"0\" stop-color=\"{}\"/><stop offset=\"1\" stop-color=\"{}\"/>\
             </linearGradient></defs>\n",
            colour(0.0),
            colour(1.0)
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="10" y="24" font-size="14" font-weight="bold">{}</text>"#,
            escape(&title)
        );
        // Axis titles.
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="46" font-size="12" text-anchor="middle">output</text>"#,
            left + grid_w / 2.0
        );
        let _ = writeln!(
            s,
            r#"<text transform="translate(16 {:.1}) rotate(-90)" font-size="12" text-anchor="middle">true region</text>"#,
            top + grid_h / 2.0
        );
        // Column labels, rotated to read upwards.
        for (j, label) in c.labels.iter().enumerate() {
            let x = left + (j as f64 + 0.5) * CELL;
            let y = top - 6.0;
            let _ = writeln!(
                s,
                r#"<text transform="translate({x:.1} {y:.1}) rotate(-90)" font-size="{LABEL_FONT}" dy="0.35em">{}</text>"#,
                escape(label)
            );
        }
        // Rows: label, then cells.
        for (i, (label, row)) in c.row_labels.iter().zip(&c.rows).enumerate() {
            let y = top + i as f64 * CELL;
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}" text-anchor="end" dy="0.35em">{}</text>"#,
                left - 6.0,
                y + CELL / 2.0,
                escape(label)
            );
            for (j, &v) in row.iter().enumerate() {
                let x = left + j as f64 * CELL;
                let _ = writeln!(
                    s,
                    r##"<rect x="{x:.1}" y="{y:.1}" width="{CELL}" height="{CELL}" fill="{}" stroke="#dddddd" stroke-width="0.5"/>"##,
                    colour(v)
                );
                if v >= SHOW_VALUE {
                    let ink = if v > 0.5 { "white" } else { "black" };
                    let _ = writeln!(
                        s,
                        r#"<text x="{:.1}" y="{:.1}" font-size="{VALUE_FONT}" text-anchor="middle" dy="0.35em" fill="{ink}">{:.0}</text>"#,
                        x + CELL / 2.0,
                        y + CELL / 2.0,
                        (v * 100.0).round()
                    );
                }
            }
        }
        let _ = writeln!(
            s,
            r##"<rect x="{left:.1}" y="{top:.1}" width="{grid_w:.1}" height="{grid_h:.1}" fill="none" stroke="#888888"/>"##
        );
        // Colour scale.
        let _ = writeln!(
            s,
            r##"<rect x="{legend_x:.1}" y="{top:.1}" width="{LEGEND_W}" height="{legend_h:.1}" fill="url(#scale)" stroke="#888888"/>"##
        );
        for (value, label) in [(0.0, "0 %"), (0.5, "50 %"), (1.0, "100 %")] {
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}" font-size="{LABEL_FONT}" dy="0.35em">{label}</text>"#,
                legend_x + LEGEND_W + 4.0,
                top + (1.0 - value) * legend_h
            );
        }
        s.push_str("</svg>");
        Some(s)
    }
}

/// The fill of a cell of value `v` ∈ \[0, 1\]: white → dark blue, as `#rrggbb`.
fn colour(v: f64) -> String {
    let t = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let [r, g, b] = DARK_BLUE.map(|c| (255.0 + (c - 255.0) * t).round() as u8);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// `text` with the XML special characters escaped.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::{colour, escape};
    use pqs_filter::evaluation::test_support::sample_report;
    use pqs_filter::evaluation::{Evaluation, RegionSet};

    #[test]
    fn svg_structure() {
        let r = sample_report();
        let svg = r.confusion_svg("pp").expect("pp");
        assert!(svg.starts_with("<svg"));
        assert!(svg.ends_with("</svg>"));
        for id in ["R1", "R2", "R3", "none"] {
            assert!(svg.contains(&format!(">{id}</text>")), "label {id}");
        }
        assert!(svg.contains("Confusion matrix: pp (accuracy 33.3 %)"));
        assert!(svg.contains(">true region</text>") && svg.contains(">output</text>"));
        assert!(svg.contains(">100 %</text>") && svg.contains(">0 %</text>"));
        // R2's row: four cells of 25 %.
        assert_eq!(svg.matches(">25</text>").count(), 4);
        // 3 rows × 4 columns of cells, plus the background, the frame and the legend bar.
        assert_eq!(svg.matches("<rect").count(), 12 + 3);
        assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
        assert!(r.confusion_svg("nope").is_none());
    }

    #[test]
    fn values_contrast_and_threshold() {
        let r = sample_report();
        let svg = r.confusion_svg("pqs").expect("pqs");
        // R1 row: 67 % (dark, white ink) and 33 % (light, black ink).
        assert!(svg.contains(r#"fill="white">67</text>"#));
        assert!(svg.contains(r#"fill="black">33</text>"#));
        // Zero cells print nothing.
        assert!(!svg.contains(">0</text>"));
    }

    #[test]
    fn empty_matrix_is_valid() {
        let r = Evaluation::new(RegionSet::default(), &["m&<"]).report();
        let svg = r.confusion_svg("m&<").expect("m");
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert!(svg.contains("m&amp;&lt; (accuracy -)"));
    }

    #[test]
    fn colour_scale() {
        assert_eq!(colour(0.0), "#ffffff");
        assert_eq!(colour(1.0), "#08306b");
        assert_eq!(colour(f64::NAN), "#ffffff");
        assert_eq!(escape("a\"b'"), "a&quot;b&apos;");
    }
}
