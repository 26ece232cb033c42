//! `pqs map info | observe | locate | render | random` (`learn`: [`super::map_learn`]).

use std::io::Write;

use anyhow::{Context, Result};
use pqs_report::map_svg::{RenderOptions, map_svg};
use roc_core::info::{MapInfo, PointLocation, PointView};
use roc_core::{Location, QualitativeMap, lines_of_sight};

use crate::cli::{InfoArgs, MapCommand, ObserveArgs, PointsArgs, RandomArgs, RenderArgs};
use crate::stdout::out;
use pqs_log::files::{load_map, load_qualitative_map};

/// Runs one map subcommand.
pub fn run(cmd: MapCommand) -> Result<()> {
    match cmd {
        MapCommand::Info(args) => info(args),
        MapCommand::Observe(args) => observe_points(args),
        MapCommand::Locate(args) => locate(args),
        MapCommand::Render(args) => render(args),
        MapCommand::Random(args) => random(args),
        #[cfg(feature = "learn")]
        MapCommand::Learn(args) => super::map_learn::run(args),
        #[cfg(not(feature = "learn"))]
        MapCommand::Learn(_) => anyhow::bail!("this pqs was built without the learn feature"),
    }
}

fn random(args: RandomArgs) -> Result<()> {
    if !(2..=2000).contains(&args.landmarks) {
        anyhow::bail!(
            "--landmarks must be between 2 and 2000, got {}",
            args.landmarks
        );
    }
    if !(args.area_per_landmark.is_finite() && args.area_per_landmark >= 2.0) {
        anyhow::bail!(
            "--area-per-landmark must be at least 2 m², got {}",
            args.area_per_landmark
        );
    }
    let mut text = roc_core::synthetic::random_map_at_density_toml(
        args.landmarks,
        args.area_per_landmark,
        args.seed,
    );
    text.push_str(&format!(
        "[perception]\nrelations = \"{}\"\n",
        args.relations
    ));
    let map = roc_core::Map::from_toml(&text).context("generated map")?;
    pqs_log::files::write_atomically(&args.output, text.as_bytes())?;
    // The boxes fill a square of `landmarks × area` m²; the bounds add a 1 m margin round it,
    // which the total alone made read as a sparser map than asked.
    let placed = map.landmarks().len();
    let area = args.landmarks as f64 * args.area_per_landmark;
    if placed < args.landmarks {
        eprintln!(
            "warning: only {placed} of the {} landmarks asked fit without overlapping: the map is sparser than asked",
            args.landmarks
        );
    }
    eprintln!(
        "wrote {}: {placed} landmarks over {area:.0} m², {:.2} m² each; {:.0} m² inside the bounds, with their 1 m margin",
        args.output.display(),
        area / placed.max(1) as f64,
        map.bounds.area(),
    );
    Ok(())
}

fn info(args: InfoArgs) -> Result<()> {
    let qmap = load_qualitative_map(&args.map.map, args.map.derive())?;
    if args.json {
        return print_json(&MapInfo::new(&qmap, args.negligible));
    }
    out!("{}", info_text(&qmap))?;
    Ok(())
}

/// The text form of `pqs map info` (also printed by `pqs demo`).
pub fn info_text(qmap: &QualitativeMap) -> String {
    use std::fmt::Write as _;
    let map = qmap.map();
    let mut s = String::new();
    let lm = map.landmarks();
    let _ = writeln!(
        s,
        "map \"{}\": {} landmarks, {} pairs, {} lines of sight",
        map.name,
        lm.len(),
        map.pairs().len(),
        lines_of_sight(map).len()
    );
    for l in lm {
        let c = l.footprint.centroid();
        let _ = writeln!(
            s,
            "  {:<4} {:<12} at ({:.2}, {:.2}), footprint {:.2} m², height {:.2} m",
            l.id,
            l.name.as_deref().unwrap_or(""),
            c.x,
            c.y,
            l.footprint.area(),
            l.height
        );
    }
    let mapped = qmap.mapped_regions();
    // The grid fits the bounds in whole cells, so its cells can be a little smaller than the
    // resolution asked for: say so where they are (areas are exact to a cell).
    let resolution = qmap.options().resolution;
    let g = qmap.grid();
    let cells = if (g.hx - resolution).abs() > 1e-9 || (g.hy - resolution).abs() > 1e-9 {
        format!(" (cells {:.4} × {:.4} m to fit the bounds)", g.hx, g.hy)
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "{} mapped regions (hold a {:.2} m disc), {} negligible; sampled at {resolution} m{cells}",
        mapped.len(),
        map.robot_radius,
        qmap.regions().len() - mapped.len(),
    );
    let c = qmap.coverage();
    let range = match qmap.relations() {
        roc_core::RelationModel::Full => String::new(),
        roc_core::RelationModel::Observable => format!(
            " (range {} m; nothing in range over {:.1} m²)",
            map.camera.max_range, c.out_of_range_area
        ),
    };
    let _ = writeln!(
        s,
        "relations: {}{range}; mapped regions cover {:.1} % of the free area ({:.1} of {:.1} m²)",
        qmap.relations(),
        100.0 * c.mapped_share(),
        c.mapped_area,
        c.free_area
    );
    let regions = qmap.regions();
    for r in mapped {
        let neighbours: Vec<&str> = r
            .neighbours
            .iter()
            .map(|n| regions[n.region].id.as_str())
            .collect();
        let _ = writeln!(
            s,
            "{:>4}  {:7.2} m²  centroid ({:6.2}, {:6.2})  neighbours {}",
            r.id,
            r.area,
            r.centroid.x,
            r.centroid.y,
            neighbours.join(" ")
        );
        let _ = writeln!(
            s,
            "      located({}) \u{2190} {}",
            r.id,
            r.rule(map).join(" \u{2227} ")
        );
    }
    s
}

fn observe_points(args: ObserveArgs) -> Result<()> {
    let mut map = load_map(&args.map)?;
    if let Some(r) = args.relations {
        map.set_relations(r);
    }
    if args.json {
        let all: Vec<_> = args.at.iter().map(|&at| PointView::at(&map, at)).collect();
        return print_json(&all);
    }
    let mut out = String::new();
    for at in &args.at {
        match PointView::at(&map, *at) {
            PointView::Inside { inside, .. } => {
                out.push_str(&format!("({}, {}): inside {inside}\n", at[0], at[1]));
            }
            PointView::Relations { pairs, .. } => {
                let (seen, unseen): (Vec<_>, Vec<_>) = pairs.iter().partition(|v| v.observed);
                let mut text: Vec<String> = seen
                    .iter()
                    .flat_map(|v| v.relations.iter().cloned())
                    .collect();
                text.extend(
                    unseen
                        .iter()
                        .map(|v| format!("unobserved({},{})", v.pair[0], v.pair[1])),
                );
                let text = if text.is_empty() {
                    "nothing".to_owned()
                } else {
                    text.join(" \u{2227} ")
                };
                out.push_str(&format!("({}, {}): {text}\n", at[0], at[1]));
            }
        }
    }
    out!("{out}")?;
    Ok(())
}

fn locate(args: PointsArgs) -> Result<()> {
    let qmap = load_qualitative_map(&args.map.map, args.map.derive())?;
    if args.json {
        let all: Vec<_> = args
            .at
            .iter()
            .map(|&at| PointLocation::at(&qmap, at))
            .collect();
        return print_json(&all);
    }
    let mut out = String::new();
    for at in &args.at {
        let answer = match qmap.locate(nalgebra::Point2::new(at[0], at[1])) {
            Location::Mapped(r) => qmap.regions()[r].id.clone(),
            Location::Negligible(Some(r)) => {
                format!("none (negligible region {})", qmap.regions()[r].id)
            }
            Location::Negligible(None) => "none (negligible sliver)".to_owned(),
            Location::Inside(k) => format!("none (inside {})", qmap.map().landmarks()[k].id),
            Location::Outside => "none (outside the bounds)".to_owned(),
        };
        out.push_str(&format!("({}, {}): {answer}\n", at[0], at[1]));
    }
    out!("{out}")?;
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    if !(args.scale.is_finite() && args.scale > 0.0) {
        anyhow::bail!(
            "--scale must be a positive number of pixels per metre, got {}",
            args.scale
        );
    }
    let qmap = load_qualitative_map(&args.map.map, args.map.derive())?;
    let svg = map_svg(
        &qmap,
        RenderOptions {
            scale: args.scale,
            ..RenderOptions::default()
        },
    );
    pqs_log::files::write_atomically(&args.output, svg.as_bytes())?;
    if args.json {
        return print_json(
            &serde_json::json!({"output": args.output, "bytes": svg.len(), "mapped_regions": qmap.mapped_regions().len()}),
        );
    }
    eprintln!(
        "wrote {} ({} mapped regions)",
        args.output.display(),
        qmap.mapped_regions().len()
    );
    Ok(())
}

fn print_json(v: &impl serde::Serialize) -> Result<()> {
    write_json(v).map_err(crate::stdout::from_io)
}

fn write_json(v: &impl serde::Serialize) -> std::io::Result<()> {
    let mut stdout = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut stdout, v).map_err(std::io::Error::from)?;
    writeln!(stdout).and_then(|()| stdout.flush())?;
    Ok(())
}
