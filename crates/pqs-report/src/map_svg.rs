//! A picture of a qualitative map as SVG text, like the paper's Figure 4: footprints in their
//! colours, lines of sight, mapped regions labelled, negligible regions hatched grey, a scale
//! bar. Returns a string; writing it is the caller's business.
//!
//! With full relations ([`RelationModel::Full`]) every line of sight is drawn beyond its two
//! tangent points to the bounds, regions get light colours by index and labels one size.
//!
//! With observable relations ([`RelationModel::Observable`]) the picture is made for maps of
//! many landmarks:
//!
//! - a line of sight is drawn only where its pair is co-observable
//!   ([`roc_core::observable::co_observable`]): the drawn segment is sampled every
//!   [`LOS_SAMPLE_STEP`] m (within the two landmarks' range), each maximal run of samples
//!   where the pair is co-observable is drawn as its own `<line>`, its ends placed by
//!   bisection to within a micrometre, and runs shorter than half a pixel are left out. Each
//!   such line carries `data-pair="i j"`, the map-order indices of its pair;
//! - mapped regions are filled from a palette of 12 light colours such that neighbouring
//!   regions ([`roc_core::qmap::Region::neighbours`], direct or through negligible regions)
//!   differ: a DSatur greedy colouring that spreads the palette (should it ever run out of
//!   colours, the colour least used among the neighbours, and an SVG comment counts the
//!   clashes);
//! - each mapped region's id is written at its label point in a size fitted to its inscribed
//!   disc (7 to 18 px), with a white halo so it reads over lines; a label is left out only
//!   where that disc is under 3 px in radius, and an SVG comment counts the labels drawn and
//!   left out.

use std::fmt::Write;

use nalgebra::{Point2, Vector2};

use roc_core::lines_of_sight::{LineKind, lines_of_sight};
use roc_core::map::Map;
use roc_core::observable::co_observable;
use roc_core::qmap::QualitativeMap;
use roc_core::spec::RelationModel;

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

/// Spacing of the samples along a line of sight at which co-observability is tested
/// (observable relations), m.
pub const LOS_SAMPLE_STEP: f64 = 0.02;

/// Light fills of regions with observable relations (ColorBrewer Set3, its grey replaced by
/// a tan so no region looks negligible).
const REGION_PALETTE: [&str; 12] = [
    "#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3", "#fdb462", "#b3de69", "#fccde5",
    "#e5c494", "#bc80bd", "#ccebc5", "#ffed6f",
];

/// Labels of regions whose inscribed disc is smaller than this radius are left out, px.
const MIN_LABEL_RADIUS_PX: f64 = 3.0;
/// Label font sizes, px.
const LABEL_FONT_PX: (f64, f64) = (7.0, 18.0);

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
    let observable = qmap.relations() == RelationModel::Observable;
    let colouring = observable.then(|| colour_regions(qmap));
    if let Some(c) = &colouring {
        out.push_str("<g id=\"regions\" stroke=\"#555\" stroke-width=\"0.6\" fill-rule=\"evenodd\" fill-opacity=\"0.85\">\n");
        if c.clashes > 0 {
            let _ = writeln!(
                out,
                "<!-- region colours: {} pairs of neighbours share a colour -->",
                c.clashes
            );
        }
    } else {
        out.push_str(
            "<g id=\"regions\" stroke=\"#555\" stroke-width=\"0.6\" fill-rule=\"evenodd\">\n",
        );
    }
    for (k, r) in qmap.regions().iter().enumerate() {
        let fill = if !r.mapped {
            "url(#negligible)".to_owned()
        } else if let Some(c) = &colouring {
            REGION_PALETTE[c.colours[k]].to_owned()
        } else {
            pastel(k)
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
                if !observable {
                    let ((x1, y1), (x2, y2)) = (px(from), px(end));
                    let _ = writeln!(
                        out,
                        r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}"{dash}/>"#
                    );
                    continue;
                }
                let (i, j) = los.pair;
                for (p, q) in co_observable_runs(map, los.pair, from, end, 0.5 / s) {
                    let ((x1, y1), (x2, y2)) = (px(p), px(q));
                    let _ = writeln!(
                        out,
                        r#"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}"{dash} data-pair="{i} {j}"/>"#
                    );
                }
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
    if observable {
        out.push_str("</g>\n<g id=\"labels\" text-anchor=\"middle\" fill=\"#111\" stroke=\"white\" stroke-width=\"3\" stroke-linejoin=\"round\" paint-order=\"stroke\">\n");
        let mut skipped = 0usize;
        for r in qmap.mapped_regions() {
            let Some(size) = label_size(r.inscribed_radius * s, r.id.chars().count()) else {
                skipped += 1;
                continue;
            };
            let (x, y) = px(r.label_point);
            let _ = writeln!(
                out,
                r#"<text x="{x:.1}" y="{:.1}" font-size="{size:.1}">{}</text>"#,
                y + 0.35 * size,
                escape(&r.id)
            );
        }
        let _ = writeln!(
            out,
            "<!-- region labels: {} drawn, {skipped} left out (inscribed radius under {MIN_LABEL_RADIUS_PX} px) -->",
            qmap.mapped_regions().len() - skipped
        );
        out.push_str("</g>\n");
    } else {
        out.push_str(
            "</g>\n<g id=\"labels\" font-size=\"11\" text-anchor=\"middle\" fill=\"#111\">\n",
        );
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
    }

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
        if observable {
            REGION_PALETTE[0].to_owned()
        } else {
            pastel(0)
        },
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

/// The parts of the segment `from`–`to` where the pair is co-observable, each longer than
/// `min_len` (m), in order from `from`. Samples every [`LOS_SAMPLE_STEP`] m within both
/// landmarks' range; the ends of each run are placed by bisection, on the co-observable side.
fn co_observable_runs(
    map: &Map,
    (a, b): (usize, usize),
    from: Point2<f64>,
    to: Point2<f64>,
    min_len: f64,
) -> Vec<(Point2<f64>, Point2<f64>)> {
    let len = (to - from).norm();
    if len <= 0.0 {
        return Vec::new();
    }
    let u = (to - from) / len;
    let lm = map.landmarks();
    let (fa, fb) = (&lm[a].footprint, &lm[b].footprint);
    let at = |t: f64| from + u * t;
    let co = |t: f64| {
        let p = at(t);
        match (fa.image_from(p), fb.image_from(p)) {
            (Some(x), Some(y)) => co_observable(&map.camera, &x, &y),
            _ => false,
        }
    };
    // Both centroids within range: an interval of the line (a little wider, to be safe; the
    // samples decide).
    let (mut t0, mut t1) = (0.0_f64, len);
    let range = map.camera.max_range + LOS_SAMPLE_STEP;
    for c in [fa.centroid(), fb.centroid()] {
        let w = from - c;
        let half_b = w.dot(&u);
        let disc = half_b * half_b - w.norm_squared() + range * range;
        if disc < 0.0 {
            return Vec::new();
        }
        let root = disc.sqrt();
        t0 = t0.max(-half_b - root);
        t1 = t1.min(-half_b + root);
    }
    if t1 <= t0 {
        return Vec::new();
    }
    // The boundary between `yes` (co-observable) and `no`, on the `yes` side.
    let boundary = |mut yes: f64, mut no: f64| {
        for _ in 0..20 {
            let mid = 0.5 * (yes + no);
            if co(mid) {
                yes = mid;
            } else {
                no = mid;
            }
        }
        yes
    };
    let n = ((t1 - t0) / LOS_SAMPLE_STEP).ceil().max(1.0) as usize;
    let mut runs = Vec::new();
    let mut start: Option<f64> = None;
    let mut prev = (t0, false);
    for k in 0..=n {
        let t = t0 + (t1 - t0) * k as f64 / n as f64;
        let here = co(t);
        match (start, here) {
            (None, true) => start = Some(if k == 0 { t } else { boundary(t, prev.0) }),
            (Some(s0), false) => {
                runs.push((s0, boundary(prev.0, t)));
                start = None;
            }
            _ => {}
        }
        prev = (t, here);
    }
    if let Some(s0) = start {
        runs.push((s0, t1));
    }
    runs.into_iter()
        .filter(|(p, q)| q - p >= min_len)
        .map(|(p, q)| (at(p), at(q)))
        .collect()
}

/// A colouring of the mapped regions: an index into [`REGION_PALETTE`] per region
/// (0 for negligible ones), and how many pairs of neighbours share a colour.
struct Colouring {
    colours: Vec<usize>,
    clashes: usize,
}

/// DSatur: colour next the uncoloured mapped region whose neighbours use the most distinct
/// colours (ties: more neighbours, then lower index), with the least used colour none of
/// them use.
fn colour_regions(qmap: &QualitativeMap) -> Colouring {
    let regions = qmap.regions();
    let n = qmap.mapped_regions().len();
    let mut adjacent: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, r) in regions[..n].iter().enumerate() {
        for nb in &r.neighbours {
            let m = nb.region;
            if m < n && m != k {
                adjacent[k].push(m);
                adjacent[m].push(k);
            }
        }
    }
    for list in &mut adjacent {
        list.sort_unstable();
        list.dedup();
    }
    let colours_n = REGION_PALETTE.len();
    let mut colour: Vec<Option<usize>> = vec![None; n];
    // Per region, how many coloured neighbours use each colour.
    let mut used = vec![[0u32; REGION_PALETTE.len()]; n];
    // How many regions use each colour.
    let mut total = [0usize; REGION_PALETTE.len()];
    for _ in 0..n {
        let next = (0..n).filter(|&k| colour[k].is_none()).max_by_key(|&k| {
            let saturation = used[k].iter().filter(|&&c| c > 0).count();
            (saturation, adjacent[k].len(), std::cmp::Reverse(k))
        });
        let Some(k) = next else { break };
        // Of the colours no neighbour uses, the one used least so far (spreads the whole
        // palette over the map); if all are taken, the one least used among the neighbours.
        let c = (0..colours_n)
            .filter(|&c| used[k][c] == 0)
            .min_by_key(|&c| (total[c], c))
            .unwrap_or_else(|| (0..colours_n).min_by_key(|&c| (used[k][c], c)).unwrap_or(0));
        colour[k] = Some(c);
        total[c] += 1;
        for &m in &adjacent[k] {
            used[m][c] += 1;
        }
    }
    let colours: Vec<usize> = (0..regions.len())
        .map(|k| colour.get(k).copied().flatten().unwrap_or(0))
        .collect();
    let clashes = (0..n)
        .flat_map(|k| adjacent[k].iter().map(move |&m| (k, m)))
        .filter(|&(k, m)| k < m && colours[k] == colours[m])
        .count();
    Colouring { colours, clashes }
}

/// The font size of a label of `chars` characters in a region whose inscribed disc has
/// radius `radius_px`: wide and tall enough to fill most of the disc, within
/// [`LABEL_FONT_PX`]. `None` when the disc is under [`MIN_LABEL_RADIUS_PX`].
fn label_size(radius_px: f64, chars: usize) -> Option<f64> {
    if radius_px.is_nan() || radius_px < MIN_LABEL_RADIUS_PX {
        return None;
    }
    // A sans-serif digit is about 0.6 em wide: fit the text's width to 1.8 r, its height to
    // 1.2 r.
    let fit = (1.8 * radius_px / (0.6 * chars.max(1) as f64)).min(1.2 * radius_px);
    Some(fit.clamp(LABEL_FONT_PX.0, LABEL_FONT_PX.1))
}

/// Where the ray from `from` along `dir` leaves the bounds.
fn ray_to_bounds(from: Point2<f64>, dir: Vector2<f64>, b: &roc_core::map::Bounds) -> Point2<f64> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use roc_core::map::Map;
    use std::sync::LazyLock;

    fn shipped(name: &str, relations: RelationModel) -> QualitativeMap {
        let path = format!("{}/../../maps/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(path).expect("shipped map");
        let mut map = Map::from_toml(&text).expect("valid map");
        map.relations = relations;
        QualitativeMap::derive(map).expect("derive")
    }

    static THREE_FULL: LazyLock<QualitativeMap> =
        LazyLock::new(|| shipped("three_boxes", RelationModel::Full));
    static THREE_OBS: LazyLock<QualitativeMap> =
        LazyLock::new(|| shipped("three_boxes", RelationModel::Observable));
    static ROOM: LazyLock<QualitativeMap> =
        LazyLock::new(|| shipped("room_6", RelationModel::Observable));
    static WAREHOUSE: LazyLock<QualitativeMap> =
        LazyLock::new(|| shipped("warehouse_24", RelationModel::Observable));

    /// The value of attribute `name` in an element's text.
    fn attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
        let key = format!(" {name}=\"");
        let start = element.find(&key)? + key.len();
        let len = element[start..].find('"')?;
        Some(&element[start..start + len])
    }

    /// The text of the group `<g id="{id}" …> … </g>`.
    fn group<'a>(svg: &'a str, id: &str) -> &'a str {
        let open = format!("<g id=\"{id}\"");
        let start = svg.find(&open).expect("group");
        let len = svg[start..].find("</g>").expect("group end");
        &svg[start..start + len]
    }

    /// SVG pixel coordinates back to world coordinates.
    fn world(qmap: &QualitativeMap, scale: f64, x: f64, y: f64) -> Point2<f64> {
        let b = qmap.map().bounds;
        Point2::new(
            (x - MARGIN) / scale + b.min.x,
            b.max.y - (y - MARGIN) / scale,
        )
    }

    fn num(element: &str, name: &str) -> f64 {
        attr(element, name)
            .and_then(|v| v.parse().ok())
            .expect("numeric attribute")
    }

    /// A drawn line of sight: its pair and world end points.
    type DrawnLine = ((usize, usize), Point2<f64>, Point2<f64>);

    /// The drawn lines of sight of an observable map.
    fn drawn_lines(qmap: &QualitativeMap, svg: &str, scale: f64) -> Vec<DrawnLine> {
        group(svg, "lines-of-sight")
            .lines()
            .filter(|l| l.starts_with("<line"))
            .map(|l| {
                let pair = attr(l, "data-pair").expect("data-pair");
                let (i, j) = pair.split_once(' ').expect("two indices");
                let pair = (
                    i.parse::<usize>().expect("index"),
                    j.parse::<usize>().expect("index"),
                );
                let p = world(qmap, scale, num(l, "x1"), num(l, "y1"));
                let q = world(qmap, scale, num(l, "x2"), num(l, "y2"));
                (pair, p, q)
            })
            .collect()
    }

    fn co_observable_at(map: &Map, (a, b): (usize, usize), p: Point2<f64>) -> bool {
        let lm = map.landmarks();
        match (lm[a].footprint.image_from(p), lm[b].footprint.image_from(p)) {
            (Some(x), Some(y)) => co_observable(&map.camera, &x, &y),
            _ => false,
        }
    }

    #[test]
    fn full_model_draws_every_line_of_sight_beyond_both_tangent_points() {
        let qmap = &*THREE_FULL;
        assert_eq!(qmap.relations(), RelationModel::Full);
        let svg = map_svg(qmap, RenderOptions::default());
        // As before observable rendering: 2 lines per line of sight (3 pairs x 4), the
        // pattern's stripe and the scale bar; no pair attributes, no label comment.
        assert_eq!(lines_of_sight(qmap.map()).len(), 12);
        assert_eq!(svg.matches("<line").count(), 26);
        assert_eq!(group(&svg, "lines-of-sight").matches("<line").count(), 24);
        assert!(!svg.contains("data-pair") && !svg.contains("<!--"));
        assert!(group(&svg, "labels").starts_with(
            "<g id=\"labels\" font-size=\"11\" text-anchor=\"middle\" fill=\"#111\">"
        ));
    }

    #[test]
    fn observable_lines_are_drawn_only_where_their_pair_is_co_observable() {
        for (qmap, scale) in [(&*THREE_OBS, 60.0), (&*ROOM, 60.0), (&*WAREHOUSE, 60.0)] {
            let map = qmap.map();
            let svg = map_svg(
                qmap,
                RenderOptions {
                    scale,
                    ..RenderOptions::default()
                },
            );
            let lines = drawn_lines(qmap, &svg, scale);
            assert!(!lines.is_empty(), "{}", map.name);
            // On the large map, fewer than half the full drawing's 2 per line of sight.
            if map.landmarks().len() > 20 {
                assert!(lines.len() < lines_of_sight(map).len(), "{}", lines.len());
            }
            for &(pair, p, q) in &lines {
                assert!(map.pairs().contains(&pair), "{pair:?}");
                let mid = p + (q - p) / 2.0;
                assert!(
                    co_observable_at(map, pair, mid),
                    "{}: pair {pair:?} drawn at {mid} where not co-observable",
                    map.name
                );
            }
        }
    }

    #[test]
    fn observable_lines_cover_where_their_pair_is_co_observable() {
        // The converse on the smaller maps: a point of a line of sight's drawn segment where
        // the pair is co-observable (with 2 cm to spare either way) lies on a drawn line.
        for qmap in [&*THREE_OBS, &*ROOM] {
            let map = qmap.map();
            let scale = 60.0;
            let svg = map_svg(qmap, RenderOptions::default());
            let lines = drawn_lines(qmap, &svg, scale);
            let mut checked = 0;
            for los in lines_of_sight(map) {
                let [tx, ty] = los.tangent_points;
                for (from, away) in [(tx, tx - ty), (ty, ty - tx)] {
                    let end = ray_to_bounds(from, away, &map.bounds);
                    let len = (end - from).norm();
                    let u = (end - from) / len.max(1e-12);
                    let mut t = 0.03;
                    while t < len - 0.03 {
                        let p = from + u * t;
                        let robust = [-0.02, 0.0, 0.02]
                            .iter()
                            .all(|&dt| co_observable_at(map, los.pair, p + u * dt));
                        if robust {
                            checked += 1;
                            let on_a_line = lines.iter().any(|&(pair, a, b)| {
                                let ab = b - a;
                                let s = (p - a).dot(&ab) / ab.norm_squared();
                                pair == los.pair
                                    && (-0.01..=1.01).contains(&s)
                                    && (a + ab * s - p).norm() < 1.0 / scale
                            });
                            assert!(on_a_line, "{}: {:?} at {p} not drawn", map.name, los.pair);
                        }
                        t += 0.05;
                    }
                }
            }
            assert!(checked > 100, "{}: {checked}", map.name);
        }
    }

    /// Region id → fill, from the regions group.
    fn fills(svg: &str) -> std::collections::HashMap<String, String> {
        group(svg, "regions")
            .lines()
            .filter(|l| l.starts_with("<path"))
            .map(|l| {
                let id = l
                    .split_once("<title>")
                    .and_then(|(_, rest)| rest.split_once("</title>"))
                    .expect("title")
                    .0;
                (id.to_owned(), attr(l, "fill").expect("fill").to_owned())
            })
            .collect()
    }

    #[test]
    fn observable_regions_are_filled_and_neighbours_differ() {
        for qmap in [&*THREE_OBS, &*ROOM, &*WAREHOUSE] {
            let svg = map_svg(qmap, RenderOptions::default());
            let fills = fills(&svg);
            assert_eq!(fills.len(), qmap.regions().len());
            assert!(!svg.contains("share a colour"), "{}", qmap.map().name);
            let regions = qmap.regions();
            for r in qmap.mapped_regions() {
                let fill = &fills[&r.id];
                assert!(REGION_PALETTE.contains(&fill.as_str()), "{}: {fill}", r.id);
                for nb in &r.neighbours {
                    let other = &regions[nb.region];
                    if other.mapped {
                        assert_ne!(fill, &fills[&other.id], "{} and {}", r.id, other.id);
                    }
                }
            }
            // The palette is spread, not 4 colours over a large map.
            if qmap.mapped_regions().len() > 100 {
                let distinct: std::collections::HashSet<&String> = fills.values().collect();
                assert_eq!(distinct.len(), REGION_PALETTE.len());
            }
        }
    }

    #[test]
    fn every_mapped_region_is_labelled_on_room_and_warehouse() {
        for qmap in [&*ROOM, &*WAREHOUSE] {
            let svg = map_svg(qmap, RenderOptions::default());
            let labels = group(&svg, "labels");
            assert!(labels.contains("paint-order=\"stroke\""));
            let texts: Vec<&str> = labels.lines().filter(|l| l.starts_with("<text")).collect();
            assert_eq!(
                texts.len(),
                qmap.mapped_regions().len(),
                "{}",
                qmap.map().name
            );
            for (r, t) in qmap.mapped_regions().iter().zip(&texts) {
                assert!(t.ends_with(&format!(">{}</text>", r.id)), "{t}");
                let size = num(t, "font-size");
                assert!((LABEL_FONT_PX.0..=LABEL_FONT_PX.1).contains(&size), "{t}");
            }
            let comment = format!(
                "<!-- region labels: {} drawn, 0 left out",
                qmap.mapped_regions().len()
            );
            assert!(labels.contains(&comment), "{}", qmap.map().name);
        }
    }

    #[test]
    fn labels_are_left_out_only_below_a_few_pixels_and_counted() {
        // At 2 px per metre the warehouse's regions are mostly under 3 px across.
        let qmap = &*WAREHOUSE;
        let scale = 2.0;
        let svg = map_svg(
            qmap,
            RenderOptions {
                scale,
                ..RenderOptions::default()
            },
        );
        let small = qmap
            .mapped_regions()
            .iter()
            .filter(|r| r.inscribed_radius * scale < MIN_LABEL_RADIUS_PX)
            .count();
        assert!(small > 0);
        let comment = format!(
            "<!-- region labels: {} drawn, {small} left out",
            qmap.mapped_regions().len() - small
        );
        assert!(svg.contains(&comment), "{comment}");
        assert_eq!(
            group(&svg, "labels").matches("<text").count(),
            qmap.mapped_regions().len() - small
        );
    }

    #[test]
    fn label_sizes_fit_the_region_within_bounds() {
        assert_eq!(label_size(2.9, 3), None);
        assert_eq!(label_size(f64::NAN, 3), None);
        assert_eq!(label_size(3.0, 3), Some(LABEL_FONT_PX.0));
        assert_eq!(label_size(1000.0, 3), Some(LABEL_FONT_PX.1));
        // Longer ids, smaller text; bounded by the disc's height for short ones.
        let (short, long) = (
            label_size(12.0, 2).expect("label"),
            label_size(12.0, 4).expect("label"),
        );
        assert!(long < short && short <= 1.2 * 12.0, "{short} {long}");
    }
}
