//! The picture of `pqs map learn --svg`: learned footprints over the trajectory estimate, the
//! odometry's own path, and (with `--truth`) the true footprints aligned into the learned frame.

use std::fmt::Write as _;

use nalgebra::{Point2, Rotation2, Vector2};
use pqs_learn::{Comparison, LearnedMap};
use roc_core::Map;

/// Pixels per metre.
const SCALE: f64 = 60.0;
/// Room left around what is drawn beyond the learned map's bounds, m.
const MARGIN: f64 = 0.5;

/// The SVG text.
pub fn learned_map_svg(
    learned_map: &Map,
    learned: &LearnedMap,
    truth: Option<&Map>,
    comparison: Option<&Comparison>,
) -> String {
    // The true footprints, aligned into the learned frame.
    let truth_outlines: Vec<Vec<Point2<f64>>> = match (truth, comparison) {
        (Some(t), Some(c)) => {
            // truth_from_learned is (θ, t): the learned frame sees a true point q at R⁻¹(q − t).
            let r = Rotation2::new(c.alignment.0).inverse();
            let shift = Vector2::new(c.alignment.1[0], c.alignment.1[1]);
            t.landmarks()
                .iter()
                .map(|l| {
                    l.footprint
                        .vertices()
                        .iter()
                        .map(|v| Point2::from(r * (v.coords - shift)))
                        .collect()
                })
                .collect()
        }
        _ => Vec::new(),
    };
    // Everything drawn lies in the picture (regression: a true footprint the learner missed,
    // or odometry drifting past the learned bounds, was cut off).
    let (mut min, mut max) = (learned_map.bounds.min, learned_map.bounds.max);
    let poses = learned.odometry.iter().chain(&learned.trajectory);
    for p in truth_outlines
        .iter()
        .flatten()
        .copied()
        .chain(poses.map(|p| Point2::new(p.x, p.y)))
    {
        min = Point2::new(min.x.min(p.x - MARGIN), min.y.min(p.y - MARGIN));
        max = Point2::new(max.x.max(p.x + MARGIN), max.y.max(p.y + MARGIN));
    }
    let (w, h) = ((max.x - min.x) * SCALE, (max.y - min.y) * SCALE);
    // World (y up) to picture (y down).
    let px = |p: Point2<f64>| ((p.x - min.x) * SCALE, (max.y - p.y) * SCALE);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="12">"##
    );
    let _ = writeln!(
        svg,
        r##"<rect width="100%" height="100%" fill="#ffffff" stroke="#444444"/>"##
    );
    let polygon = |svg: &mut String, pts: &[Point2<f64>], style: &str| {
        let list: Vec<String> = pts
            .iter()
            .map(|p| {
                let (x, y) = px(*p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(svg, r#"<polygon points="{}" {style}/>"#, list.join(" "));
    };
    for l in learned_map.landmarks() {
        let fill = l.color.map_or("#9e9e9e".to_owned(), |[r, g, b]| {
            format!("#{r:02x}{g:02x}{b:02x}")
        });
        polygon(
            &mut svg,
            l.footprint.vertices(),
            &format!(r##"fill="{fill}" fill-opacity="0.75" stroke="#222222""##),
        );
        let (x, y) = px(l.footprint.centroid());
        let _ = writeln!(
            svg,
            r#"<text x="{x:.1}" y="{y:.1}" text-anchor="middle">{}</text>"#,
            l.id
        );
    }
    for pts in &truth_outlines {
        polygon(
            &mut svg,
            pts,
            r##"fill="none" stroke="#d62728" stroke-width="1.5" stroke-dasharray="5,3""##,
        );
    }
    let path = |svg: &mut String, poses: &[pqs_learn::Pose2], style: &str| {
        let list: Vec<String> = poses
            .iter()
            .map(|p| {
                let (x, y) = px(Point2::new(p.x, p.y));
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            svg,
            r#"<polyline points="{}" fill="none" {style}/>"#,
            list.join(" ")
        );
    };
    path(
        &mut svg,
        &learned.odometry,
        r##"stroke="#9e9e9e" stroke-width="1" stroke-dasharray="3,3""##,
    );
    path(
        &mut svg,
        &learned.trajectory,
        r##"stroke="#1f77b4" stroke-width="1.5""##,
    );
    let legend = if truth.is_some() {
        "blue: trajectory estimate; grey dashed: odometry; red dashed: true footprints, aligned"
    } else {
        "blue: trajectory estimate; grey dashed: odometry"
    };
    let _ = writeln!(svg, r#"<text x="6" y="{:.0}">{legend}</text>"#, h - 6.0);
    svg.push_str("</svg>\n");
    svg
}
