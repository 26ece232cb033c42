//! A picture of a qualitative map as SVG text, like the paper's Figure 4: footprints in their
//! colours, lines of sight, mapped regions labelled, negligible regions hatched grey, a scale
//! bar. Returns a string; writing it is the caller's business.

use std::fmt::Write;

use nalgebra::{Point2, Vector2};

use crate::lines_of_sight::{LineKind, lines_of_sight};
use crate::qmap::QualitativeMap;

/// Options of [`map_svg`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Pixels per metre.
    pub scale: f64,
    /// Draw the lines of sight.
    pub lines_of_sight: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            scale: 60.0,
            lines_of_sight: true,
        }
    }
}

const MARGIN: f64 = 30.0;
const PAIR_COLOURS: [&str; 6] = [
    "#e377c2", "#17becf", "#bcbd22", "#8c564b", "#7f7f7f", "#9467bd",
];

/// Renders the map as a standalone SVG document.
pub fn map_svg(qmap: &QualitativeMap, options: RenderOptions) -> String {
    let map = qmap.map();
    let b = map.bounds;
    let s = options.scale;
    let (w, h) = (
        b.width() * s + 2.0 * MARGIN,
        b.height() * s + 2.0 * MARGIN + 30.0,
    );
    let px = |p: Point2<f64>| ((p.x - b.min.x) * s + MARGIN, (b.max.y - p.y) * s + MARGIN);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.1} {h:.1}" font-family="sans-serif">"##
    );
    let _ = writeln!(
        out,
        "<title>{} — qualitative map</title>",
        escape(&map.name)
    );
    out.push_str(
        r##"<defs><pattern id="negligible" width="6" height="6" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><rect width="6" height="6" fill="#e6e6e6"/><line x1="0" y1="0" x2="0" y2="6" stroke="#9a9a9a" stroke-width="2"/></pattern></defs>
"##,
    );
    let (x0, y0) = px(Point2::new(b.min.x, b.max.y));
    let _ = writeln!(
        out,
        r##"<rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" fill="white" stroke="#333"/>"##,
        b.width() * s,
        b.height() * s
    );

    let path_of = |loops: &[Vec<Point2<f64>>]| {
        let mut d = String::new();
        for lp in loops {
            for (k, p) in lp.iter().enumerate() {
                let (x, y) = px(*p);
                let _ = write!(d, "{}{x:.1},{y:.1}", if k == 0 { "M" } else { "L" });
            }
            d.push('Z');
        }
        d
    };
    out.push_str("<g id=\"regions\" stroke=\"#555\" stroke-width=\"0.6\" fill-rule=\"evenodd\">\n");
    for (k, r) in qmap.regions().iter().enumerate() {
        let fill = if r.mapped {
            pastel(k)
        } else {
            "url(#negligible)".to_owned()
        };
        let _ = writeln!(
            out,
            r#"<path d="{}" fill="{fill}"><title>{}</title></path>"#,
            path_of(&r.loops),
            r.id
        );
    }
    out.push_str("</g>\n");

    if options.lines_of_sight {
        out.push_str("<g id=\"lines-of-sight\" stroke-width=\"1.2\" fill=\"none\">\n");
        for los in lines_of_sight(map) {
            let colour = PAIR_COLOURS
                [map.pairs().iter().position(|&p| p == los.pair).unwrap_or(0) % PAIR_COLOURS.len()];
            let [tx, ty] = los.tangent_points;
            let dash = if los.kind == LineKind::Inner {
                " stroke-dasharray=\"6 3\""
            } else {
                ""
            };
            // The occlusion boundary: the parts of the bitangent beyond each tangent point.
            for (from, away) in [(tx, tx - ty), (ty, ty - tx)] {
                let end = ray_to_bounds(from, away, &b);
                let ((x1, y1), (x2, y2)) = (px(from), px(end));
                let _ = writeln!(
                    out,
                    r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}"{dash}/>"#
                );
            }
        }
        out.push_str("</g>\n");
    }

    out.push_str("<g id=\"landmarks\" stroke=\"#111\" stroke-width=\"1\">\n");
    for l in map.landmarks() {
        let fill = l.color.map_or("#444444".to_owned(), |[r, g, bl]| {
            format!("#{r:02x}{g:02x}{bl:02x}")
        });
        let _ = writeln!(
            out,
            r#"<path d="{}" fill="{fill}"><title>{}</title></path>"#,
            path_of(&[l.footprint.vertices().to_vec()]),
            escape(l.name.as_deref().unwrap_or(&l.id))
        );
        let (x, y) = px(l.footprint.centroid());
        let _ = writeln!(
            out,
            r#"<text x="{x:.1}" y="{:.1}" font-size="12" font-weight="bold" text-anchor="middle" fill="white" stroke="none">{}</text>"#,
            y + 4.0,
            escape(&l.id)
        );
    }
    out.push_str("</g>\n<g id=\"labels\" font-size=\"11\" text-anchor=\"middle\" fill=\"#111\">\n");
    for r in qmap.mapped_regions() {
        let (x, y) = px(r.label_point);
        let _ = writeln!(
            out,
            r#"<text x="{x:.1}" y="{:.1}">{}</text>"#,
            y + 4.0,
            r.id
        );
    }
    out.push_str("</g>\n");

    // Scale bar (1 m, or 2 m on large maps) and legend below the map.
    let bar = if b.width() > 20.0 {
        5.0
    } else if b.width() > 8.0 {
        2.0
    } else {
        1.0
    };
    let (bx, by) = (MARGIN, b.height() * s + MARGIN + 18.0);
    let _ = writeln!(
        out,
        r##"<g id="scale-bar"><line x1="{bx:.1}" y1="{by:.1}" x2="{:.1}" y2="{by:.1}" stroke="#111" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-size="11">{bar} m</text></g>"##,
        bx + bar * s,
        bx + bar * s + 6.0,
        by + 4.0
    );
    let lx = bx + bar * s + 60.0;
    let _ = writeln!(
        out,
        r##"<g id="legend" font-size="11"><rect x="{lx:.1}" y="{:.1}" width="14" height="10" fill="{}" stroke="#555"/><text x="{:.1}" y="{:.1}">mapped region ({})</text><rect x="{:.1}" y="{:.1}" width="14" height="10" fill="url(#negligible)" stroke="#555"/><text x="{:.1}" y="{:.1}">negligible ({})</text></g>"##,
        by - 6.0,
        pastel(0),
        lx + 18.0,
        by + 3.0,
        qmap.mapped_regions().len(),
        lx + 170.0,
        by - 6.0,
        lx + 188.0,
        by + 3.0,
        qmap.regions().len() - qmap.mapped_regions().len()
    );
    out.push_str("</svg>\n");
    out
}

/// Where the ray from `from` along `dir` leaves the bounds.
fn ray_to_bounds(from: Point2<f64>, dir: Vector2<f64>, b: &crate::map::Bounds) -> Point2<f64> {
    let mut t = f64::INFINITY;
    for (d, lo, hi, o) in [
        (dir.x, b.min.x, b.max.x, from.x),
        (dir.y, b.min.y, b.max.y, from.y),
    ] {
        if d > 1e-15 {
            t = t.min((hi - o) / d);
        } else if d < -1e-15 {
            t = t.min((lo - o) / d);
        }
    }
    if t.is_finite() {
        from + dir * t.max(0.0)
    } else {
        from
    }
}

/// A light colour for region `k`: hues spread by the golden angle.
fn pastel(k: usize) -> String {
    let hue = (k as f64 * 137.507_764) % 360.0;
    format!("hsl({hue:.0},70%,82%)")
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
