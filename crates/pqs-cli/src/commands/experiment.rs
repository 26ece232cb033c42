//! `pqs experiment`: the paper's experiment (§7) in one command — simulate 3 runs on the map,
//! replay them with every mode, print Tables 1–3 next to the paper's figures and check the goals.

use std::sync::Arc;

use anyhow::{Context, Result};
use pqs_filter::evaluation::{Interval, OBJECT_BUCKETS, Report, ScoreInterval};
use pqs_sim::{RouteKind, SimOptions, SimSummary};
use roc_core::{DeriveOptions, Map, QualitativeMap, THREE_BOXES_TOML};
use std::fmt::Write as _;

use super::fit::trained_simulation;
use super::replay::report_perception_warnings;
use super::simulate::summary_text;
use crate::cli::ExperimentArgs;
use crate::stdout::{out, outln};
use pqs_log::files::load_map;
use pqs_log::files::write_atomically;
use pqs_report::ReportText;

/// The paper's figures (JETAI 2016, Tables 2–3): overall accuracy and accuracy-n of PP and
/// PQS, and per number of objects (0/1/2/3) their accuracy, in percent.
pub(super) const PAPER_OVERALL: [(&str, f64, f64); 2] = [("pp", 53.7, 55.8), ("pqs", 59.0, 73.2)];
pub(super) const PAPER_BY_OBJECTS: [(&str, [f64; 4]); 2] = [
    ("pp", [0.0, 11.4, 86.8, 89.7]),
    ("pqs", [70.9, 44.1, 90.2, 99.3]),
];
pub(super) const PAPER_OBJECTS_SHARE: [f64; 4] = [3.0, 41.0, 45.0, 11.0];

pub(super) fn pct(x: Option<f64>) -> String {
    x.map_or("-".to_owned(), |v| format!("{:.1}", 100.0 * v))
}

/// The side-by-side comparison and the goal checks, as Markdown-friendly text.
fn comparison(report: &Report) -> String {
    let mut s = String::new();
    let share = report.objects_per_frame;
    let _ = writeln!(s, "| landmarks per frame | 0 | 1 | 2 | 3+ |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    let _ = writeln!(
        s,
        "| paper (%) | {} |",
        PAPER_OBJECTS_SHARE.map(|v| format!("{v:.0}")).join(" | ")
    );
    let _ = writeln!(
        s,
        "| this run (%) | {} |",
        share.map(|v| format!("{:.1}", 100.0 * v)).join(" | ")
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| method | overall | overall-n | 0 objects | 1 | 2 | 3+ |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for ((name, a, an), (_, by)) in PAPER_OVERALL.iter().zip(PAPER_BY_OBJECTS) {
        let _ = writeln!(
            s,
            "| paper {name} | {a:.1} | {an:.1} | {} |",
            by.map(|v| format!("{v:.1}")).join(" | ")
        );
    }
    for m in &report.methods {
        let ci = |c: Option<ScoreInterval>, pick: fn(&ScoreInterval) -> Interval| {
            c.map_or(String::new(), |c| {
                let i = pick(&c);
                format!(" [{}, {}]", pct(Some(i.lo)), pct(Some(i.hi)))
            })
        };
        let accuracy = |c: &ScoreInterval| c.accuracy;
        let accuracy_n = |c: &ScoreInterval| c.accuracy_n;
        let by: Vec<String> = m
            .by_objects
            .iter()
            .map(|o| format!("{}{}", pct(o.score.accuracy()), ci(o.ci, accuracy)))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {}{} | {}{} | {} |",
            m.name,
            pct(m.overall.accuracy()),
            ci(m.overall_ci, accuracy),
            pct(m.overall.accuracy_n()),
            ci(m.overall_ci, accuracy_n),
            by.join(" | ")
        );
    }
    let _ = writeln!(
        s,
        "\n[lo, hi]: 95 % interval, a bootstrap over 10-s blocks of frames (frames are correlated)."
    );
    s
}

/// PP's tie sets (and `pp-view`'s): the mean number of regions an answer ties over per
/// landmark bucket, and the frames without evidence.
pub(super) fn tie_sets_text(report: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| tie set (regions per answer) | 0 objects | 1 | 2 | 3+ | all | frames without evidence |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for m in &report.methods {
        let (Some(buckets), Some(all)) = (m.tie_sets, m.tie_sets_overall()) else {
            continue;
        };
        let mean = |t: &pqs_filter::evaluation::TieSets| {
            t.mean().map_or("-".to_owned(), |v| format!("{v:.2}"))
        };
        let cells: Vec<String> = buckets.iter().map(mean).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            m.name,
            cells.join(" | "),
            mean(&all),
            all.unanswered
        );
    }
    s
}

/// Relations listed per confusion; beyond this many, the count and the first ones.
const CONFUSION_RELATIONS_SHOWN: usize = 6;

/// The largest confusions of `method`, each with the relations that tell the two regions
/// apart: where the frames could not.
fn confusions(report: &Report, qmap: &QualitativeMap, method: &str) -> String {
    let Some(m) = report.method(method) else {
        return String::new();
    };
    let c = &m.confusion;
    let mut cells: Vec<(u64, usize, usize)> = Vec::new();
    for (t, row) in c.counts.iter().enumerate() {
        for (o, &n) in row.iter().enumerate().take(c.row_labels.len()) {
            if o != t && n > 0 {
                cells.push((n, t, o));
            }
        }
    }
    cells.sort_by(|a, b| b.cmp(a));
    let total: u64 = c.counts.iter().flatten().sum();
    let regions = qmap.mapped_regions();
    let mut s = String::new();
    for &(n, t, o) in cells.iter().take(5) {
        let (a, b) = (&regions[t], &regions[o]);
        let differ = rule_differences(qmap, a, b);
        let how = differences_text(&differ);
        let _ = writeln!(
            s,
            "- {} taken for {}: {n} frames ({:.1} % of all); they differ in {how}",
            a.id,
            b.id,
            100.0 * n as f64 / total.max(1) as f64,
        );
    }
    s
}

/// Where the rules of two regions differ, as `A's vs B's`: what PP could tell them apart by.
/// A pair one of them does not have in view is `unobserved` there (its relation at the
/// region's label point is never seen, so it tells nothing); the side and depth of a pair
/// totally occluded in one of them are left out, as its rule leaves them out.
fn rule_differences(
    qmap: &QualitativeMap,
    a: &roc_core::Region,
    b: &roc_core::Region,
) -> Vec<String> {
    use roc_core::relation::SLOTS_PER_PAIR;
    use std::collections::BTreeMap;
    // Alternatives sorted: two rules allowing the same relations are the same to PP.
    let slots = |r: &roc_core::Region| -> BTreeMap<usize, String> {
        let mut by_slot: BTreeMap<usize, Vec<String>> = BTreeMap::new();
        for p in r.predicates() {
            let (i, j) = qmap.map().pairs()[p.pair()];
            let lm = qmap.map().landmarks();
            by_slot
                .entry(p.slot_code().0)
                .or_default()
                .push(p.text(&lm[i].id, &lm[j].id));
        }
        by_slot
            .into_iter()
            .map(|(slot, mut texts)| {
                texts.sort();
                let text = match texts.len() {
                    1 => texts.remove(0),
                    _ => format!("({})", texts.join(" ∨ ")),
                };
                (slot, text)
            })
            .collect()
    };
    let (sa, sb) = (slots(a), slots(b));
    let pair_of = |m: &BTreeMap<usize, String>, pair: usize| -> Option<String> {
        let texts: Vec<&str> = m
            .range(SLOTS_PER_PAIR * pair..SLOTS_PER_PAIR * (pair + 1))
            .map(|(_, t)| t.as_str())
            .collect();
        (!texts.is_empty()).then(|| texts.join(" ∧ "))
    };
    let unobserved = |pair: usize| {
        let (i, j) = qmap.map().pairs()[pair];
        let lm = qmap.map().landmarks();
        format!("unobserved({},{})", lm[i].id, lm[j].id)
    };
    let mut pairs: Vec<usize> = sa
        .keys()
        .chain(sb.keys())
        .map(|s| s / SLOTS_PER_PAIR)
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut out = Vec::new();
    for pair in pairs {
        match (pair_of(&sa, pair), pair_of(&sb, pair)) {
            (Some(_), Some(_)) => {
                for slot in SLOTS_PER_PAIR * pair..SLOTS_PER_PAIR * (pair + 1) {
                    if let (Some(x), Some(y)) = (sa.get(&slot), sb.get(&slot))
                        && x != y
                    {
                        out.push(format!("{x} vs {y}"));
                    }
                }
            }
            (Some(x), None) => out.push(format!("{x} vs {}", unobserved(pair))),
            (None, Some(y)) => out.push(format!("{} vs {y}", unobserved(pair))),
            (None, None) => {}
        }
    }
    out
}

/// What two confused regions differ in: every relation, or past
/// [`CONFUSION_RELATIONS_SHOWN`] their count and the first ones (regions far apart differ in
/// dozens, and the count says as much).
fn differences_text(differ: &[String]) -> String {
    if differ.is_empty() {
        "nothing observable (perceptual aliases: the same rule)".to_owned()
    } else if differ.len() <= CONFUSION_RELATIONS_SHOWN {
        differ.join(", ")
    } else {
        format!(
            "{} relations ({}, …)",
            differ.len(),
            differ[..CONFUSION_RELATIONS_SHOWN].join(", ")
        )
    }
}

/// The goals of the experiment, each with whether it holds.
/// Points within which a run's share of frames per landmark bucket counts as the paper's.
pub(super) const SHARE_TOLERANCE: f64 = 5.0;

/// Whether a report's shares of frames per landmark bucket are all within
/// [`SHARE_TOLERANCE`] points of the paper's.
pub(super) fn shares_close(report: &Report) -> bool {
    report
        .objects_per_frame
        .iter()
        .zip(PAPER_OBJECTS_SHARE)
        .all(|(s, p)| (100.0 * s - p).abs() <= SHARE_TOLERANCE)
}

/// Paper-mode PQS and PP's accuracy with `bucket` landmarks, when both have frames there.
pub(super) fn pqs_and_pp(report: &Report, bucket: usize) -> Option<(f64, f64)> {
    let at = |m: &str| report.method(m)?.by_objects[bucket].score.accuracy();
    Some((at("pqs")?, at("pp")?))
}

/// The landmark buckets where paper-mode PQS is more than a point below PP: (bucket, pqs, pp).
pub(super) fn pqs_below_pp(report: &Report) -> Vec<(usize, f64, f64)> {
    (0..OBJECT_BUCKETS)
        .filter_map(|b| pqs_and_pp(report, b).map(|(q, p)| (b, q, p)))
        .filter(|&(_, q, p)| q < p - 0.01)
        .collect()
}

/// What the landmark-mix goal adds on a route that is not the paper's: where to find it.
pub(super) fn mix_goal_route_note(route: RouteKind) -> &'static str {
    match route {
        RouteKind::Loops => "",
        RouteKind::Tour => " (the tour is not the paper's route: --route loops drives it)",
    }
}

fn goals(report: &Report, route: RouteKind) -> Vec<(String, bool)> {
    let mut out = Vec::new();
    out.push((
        format!(
            "landmarks per frame within {SHARE_TOLERANCE} points of the paper's 3/41/45/11 %{}",
            mix_goal_route_note(route)
        ),
        shares_close(report),
    ));
    if let Some(best) = report.method("best") {
        let a = best.overall.accuracy().unwrap_or(0.0);
        let an = best.overall.accuracy_n().unwrap_or(0.0);
        let one = best.by_objects[1].score.accuracy().unwrap_or(0.0);
        out.push((format!("best: overall accuracy {a:.3} >= 0.90"), a >= 0.90));
        out.push((format!("best: accuracy-n {an:.3} >= 0.98"), an >= 0.98));
        out.push((
            format!("best: one-landmark accuracy {one:.3} >= 0.80"),
            one >= 0.80,
        ));
    }
    if report.method("pp").is_some() && report.method("pqs").is_some() {
        let below: Vec<String> = pqs_below_pp(report)
            .into_iter()
            .map(|(b, q, p)| format!("{b}: {:.1} < {:.1}", 100.0 * q, 100.0 * p))
            .collect();
        out.push((
            format!(
                "pqs >= pp - 1 point in every landmark bucket{}",
                if below.is_empty() {
                    String::new()
                } else {
                    format!(" (not with {})", below.join(", "))
                }
            ),
            below.is_empty(),
        ));
    }
    if let Some(pp) = report.method("pp") {
        // PP's own variant over view rules answers only with pairs in view, as PP does.
        let filters = report
            .methods
            .iter()
            .filter(|m| m.name != "pp" && m.name != pqs_log::replay::PP_VIEW);
        for m in filters {
            for b in [0usize, 1] {
                let (x, y) = (
                    m.by_objects[b].score.accuracy().unwrap_or(0.0),
                    pp.by_objects[b].score.accuracy().unwrap_or(0.0),
                );
                out.push((
                    format!("{} beats pp with {b} landmark(s): {x:.3} > {y:.3}", m.name),
                    x > y,
                ));
            }
        }
    }
    out
}

/// One seed of the protocol: the simulated log (when `keep_log`), its summary and the report of
/// every mode.
pub(super) fn one_seed(
    qmap: &Arc<QualitativeMap>,
    args: &ExperimentArgs,
    seed: u64,
    keep_log: bool,
) -> Result<(Option<Vec<u8>>, SimSummary, Report)> {
    let options = SimOptions {
        seed,
        runs: args.runs,
        duration: args.duration,
        route: args.route,
        ..SimOptions::default()
    };
    pqs_sim::flags::check_route(qmap, &options)?;
    let run = trained_simulation(qmap, &options, keep_log)?;
    report_perception_warnings(run.localizer.perception_warnings());
    let report = run.localizer.report();
    // Tables of nothing, with goals ticked over no frame, would pass for a result.
    if report.frames_evaluated == 0 {
        anyhow::bail!(
            "seed {seed}: none of the {} simulated frames could be scored (the robot was in no mapped region)",
            report.frames
        );
    }
    Ok((run.log, run.summary, report))
}

/// The command that reproduces the experiment (`seeds` as given to `--seeds`, if any).
pub(super) fn command_line(
    args: &ExperimentArgs,
    qmap: &QualitativeMap,
    seeds: Option<&str>,
) -> String {
    format!(
        "pqs experiment{} --seed {}{} --runs {} --duration {} --relations {} --route {}",
        args.map
            .as_ref()
            .map_or(String::new(), |p| format!(" {}", p.display())),
        args.seed,
        seeds.map_or(String::new(), |s| format!(" --seeds {s}")),
        args.runs,
        args.duration,
        qmap.relations(),
        args.route
    )
}

/// Runs the experiment.
pub fn run(args: ExperimentArgs) -> Result<()> {
    pqs_sim::flags::check_runs_and_duration(args.runs, args.duration)?;
    let (map, map_name) = match &args.map {
        Some(path) => (load_map(path)?, path.display().to_string()),
        None => (
            Map::from_toml(THREE_BOXES_TOML).context("embedded three-box map")?,
            "maps/three_boxes.toml (embedded)".to_owned(),
        ),
    };
    let derive = DeriveOptions {
        relations: args.relations,
        ..DeriveOptions::default()
    };
    let qmap =
        Arc::new(QualitativeMap::derive_with(map, derive).context("deriving the map's regions")?);
    pqs_engine::check_mapped(&qmap).with_context(|| map_name.clone())?;
    for path in [&args.report, &args.markdown, &args.log]
        .into_iter()
        .flatten()
    {
        // Checked before the runs: a typo would otherwise cost the whole experiment.
        pqs_log::files::check_writable(path)?;
    }
    if let Some(range) = args.seeds {
        return super::experiment_seeds::run(&args, &qmap, &map_name, &range.seeds(args.seed));
    }
    let (log, summary, report) = one_seed(&qmap, &args, args.seed, args.log.is_some())?;
    if let (Some(path), Some(bytes)) = (&args.log, log) {
        write_atomically(path, &bytes)?;
    }

    let command = command_line(&args, &qmap, None);
    let mut text = String::new();
    let _ = writeln!(
        text,
        "Experiment on {map_name}: {} runs × {} s, seed {}: {}",
        args.runs,
        args.duration,
        args.seed,
        summary_text(&summary)
    );
    let _ = writeln!(text);
    let _ = writeln!(text, "{}", report.table1_text("best").unwrap_or_default());
    let _ = writeln!(text, "{}", report.table1_text("pqs").unwrap_or_default());
    let _ = writeln!(text, "{}", report.table2_text());
    let _ = writeln!(text, "{}", report.table3_text());
    let _ = writeln!(text, "{}", report.intervals_text());
    let _ = writeln!(text, "{}", report.overall_text());
    let cmp = comparison(&report);
    let goal_lines: Vec<String> = goals(&report, args.route)
        .into_iter()
        .map(|(g, ok)| format!("- [{}] {g}", if ok { "x" } else { " " }))
        .collect();
    let worst = confusions(&report, &qmap, "best");
    let ties = tie_sets_text(&report);
    out!("{text}")?;
    outln!("Against the paper (accuracy %):\n{cmp}")?;
    outln!("{ties}")?;
    outln!("Goals:\n{}", goal_lines.join("\n"))?;
    outln!("\nLargest confusions of best:\n{worst}")?;

    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report.to_json()).context("JSON")?;
        write_atomically(path, json.as_bytes())?;
    }
    if let Some(path) = &args.markdown {
        let md = format!(
            "# Results: the paper's experiment, simulated\n\n\
             Reproduce with (release build, deterministic for a seed):\n\n\
             ```\ncargo run --release -p pqs-cli -- {} --markdown docs/results.md\n```\n\n\
             ## Against the paper\n\nAccuracy in percent; the paper's figures are from its \
             Tables 2 and 3 (9483 images, 3 runs). `learned` and `best` use models fitted by \
             `pqs fit` on a second simulated log (seed + 1000003), not on the log they are \
             scored on, and so do `pp-view`'s view rules (PP over each region's rule restricted \
             to the pairs its camera saw there in that log).\n\n{cmp}\n{ties}\n## Goals\n\n{}\n\n\
             ## Where the errors are\n\nThe largest confusions of `best`, with the relations \
             that tell the regions apart. When those relations involve a pair of landmarks \
             that the left-facing camera rarely has in view together, single frames cannot \
             separate the regions and only the motion model can.\n\n{worst}\n\
             ## Tables\n\n```\n{text}```\n",
            command.trim_start_matches("pqs "),
            goal_lines.join("\n")
        );
        write_atomically(path, md.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: under observable relations the confusions compared signatures, which hold
    /// relations at pairs never in view: "R8 taken for R6 … differ in nothing (perceptual
    /// aliases)" of two regions whose rules differ.
    #[test]
    fn confused_regions_differ_in_nothing_exactly_when_they_are_aliases() {
        let qmap = QualitativeMap::derive(Map::from_toml(THREE_BOXES_TOML).expect("embedded"))
            .expect("derive");
        let regions = qmap.mapped_regions();
        let id = |s: &str| regions.iter().position(|r| r.id == s).expect("id");
        for (i, a) in regions.iter().enumerate() {
            for (j, b) in regions.iter().enumerate().filter(|&(j, _)| j != i) {
                let differ = rule_differences(&qmap, a, b);
                assert_eq!(
                    differ.is_empty(),
                    a.aliases.contains(&j),
                    "{} / {}",
                    a.id,
                    b.id
                );
            }
        }
        let (r8, r6) = (&regions[id("R8")], &regions[id("R6")]);
        let differ = rule_differences(&qmap, r8, r6);
        assert!(
            differ.iter().any(|d| d.ends_with("vs unobserved(g,b)")),
            "{differ:?}"
        );
    }

    #[test]
    fn a_confusion_of_far_regions_gives_the_count_not_83_relations() {
        let differ: Vec<String> = (0..83)
            .map(|k| format!("Left(c{k},c24) vs Right(c{k},c24)"))
            .collect();
        let text = differences_text(&differ);
        assert!(
            text.starts_with("83 relations (Left(c0,c24) vs Right(c0,c24), "),
            "{text}"
        );
        assert_eq!(text.matches(" vs ").count(), CONFUSION_RELATIONS_SHOWN);
        assert_eq!(differences_text(&differ[..2]), differ[..2].join(", "));
        assert_eq!(
            differences_text(&[]),
            "nothing observable (perceptual aliases: the same rule)"
        );
    }
}
