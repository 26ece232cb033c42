//! `pqs experiment --seeds`: the paper's protocol once per seed (seeds in parallel, one per
//! core), then per mode and landmark bucket the mean, spread, minimum and 95 % interval over
//! seeds, and the experiment's goals checked on every seed.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Result, anyhow};
use pqs_filter::evaluation::{OBJECT_BUCKETS, Report, SeedsReport};
use pqs_sim::SimSummary;
use roc_core::QualitativeMap;
use serde_json::json;

use super::experiment::{
    PAPER_BY_OBJECTS, PAPER_OBJECTS_SHARE, PAPER_OVERALL, SHARE_TOLERANCE, command_line,
    mix_goal_route_note, one_seed, pct, pqs_and_pp, pqs_below_pp, shares_close,
};
use crate::cli::ExperimentArgs;
use crate::stdout::out;
use pqs_log::files::write_atomically;
use pqs_report::SeedsText;

/// The experiment over `seeds`.
pub fn run(
    args: &ExperimentArgs,
    qmap: &Arc<QualitativeMap>,
    map_name: &str,
    seeds: &[u64],
) -> Result<()> {
    let results = run_all(args, qmap, seeds)?;
    let summaries: Vec<SimSummary> = results.iter().map(|(_, s, _)| *s).collect();
    let report = SeedsReport::new(results.into_iter().map(|(s, _, r)| (s, r)).collect());

    let seeds_text = match args.seeds {
        Some(crate::cli::SeedRange::Range(a, b)) => format!("{a}..{b}"),
        _ => seeds.len().to_string(),
    };
    let command = command_line(args, qmap, Some(&seeds_text));
    let mut text = String::new();
    let _ = writeln!(
        text,
        "Experiment on {map_name} over {} seeds ({}–{}): {} runs × {} s each.",
        seeds.len(),
        seeds.first().copied().unwrap_or_default(),
        seeds.last().copied().unwrap_or_default(),
        args.runs,
        args.duration
    );
    let _ = writeln!(text);
    let _ = write!(text, "{}", per_seed_table(&report, &summaries));
    let _ = writeln!(text);
    let _ = writeln!(text, "{}", report.text());
    let shares = shares_text(&report);
    let _ = writeln!(text, "{shares}");
    let goal_lines: Vec<String> = goals(&report, args.route)
        .into_iter()
        .map(|(g, ok)| format!("- [{}] {g}", if ok { "x" } else { " " }))
        .collect();
    let _ = writeln!(text, "Goals over seeds:\n{}", goal_lines.join("\n"));
    out!("{text}")?;

    if let Some(path) = &args.report {
        let mut v = report.to_json();
        v["command"] = json!(command);
        let json = serde_json::to_string_pretty(&v)?;
        write_atomically(path, json.as_bytes())?;
    }
    if let Some(path) = &args.markdown {
        let paper: Vec<String> = PAPER_OVERALL
            .iter()
            .zip(PAPER_BY_OBJECTS)
            .map(|((name, a, an), (_, by))| {
                format!(
                    "| paper {name} | {a:.1} | {an:.1} | {} |",
                    by.map(|v| format!("{v:.1}")).join(" | ")
                )
            })
            .collect();
        let md = format!(
            "# Results over {} seeds\n\nReproduce with (release build, deterministic):\n\n\
             ```\ncargo run --release -p pqs-cli -- {}\n```\n\n\
             The paper's figures (Tables 2 and 3, one robot, 3 runs):\n\n\
             | method | overall | overall-n | 0 objects | 1 | 2 | 3+ |\n|---|---|---|---|---|---|---|\n{}\n\n\
             ```\n{text}```\n",
            seeds.len(),
            command.trim_start_matches("pqs "),
            paper.join("\n")
        );
        write_atomically(path, md.as_bytes())?;
    }
    Ok(())
}

/// One seed's outcome: its simulation summary and report.
type SeedResult = Result<(SimSummary, Report)>;

/// Every seed's experiment, in the order of `seeds`; seeds run in parallel, one per core
/// (each is single-threaded and independent, so the results do not depend on the split).
fn run_all(
    args: &ExperimentArgs,
    qmap: &Arc<QualitativeMap>,
    seeds: &[u64],
) -> Result<Vec<(u64, SimSummary, Report)>> {
    let workers = std::thread::available_parallelism()
        .map_or(1, usize::from)
        .min(seeds.len())
        .max(1);
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<SeedResult>>> =
        Mutex::new((0..seeds.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&seed) = seeds.get(k) else { break };
                    let result = one_seed(qmap, args, seed, false).map(|(_, s, r)| (s, r));
                    let failed = result.is_err();
                    if let Ok(mut slots) = slots.lock() {
                        slots[k] = Some(result);
                    }
                    if failed {
                        // Stop handing out seeds: the first error is what the user sees.
                        next.store(seeds.len(), Ordering::Relaxed);
                    }
                }
            });
        }
    });
    let slots = slots
        .into_inner()
        .map_err(|_| anyhow!("a seed's worker panicked"))?;
    let mut out = Vec::with_capacity(seeds.len());
    for (seed, slot) in seeds.iter().zip(slots) {
        match slot {
            Some(Ok((summary, report))) => out.push((*seed, summary, report)),
            Some(Err(e)) => return Err(e.context(format!("seed {seed}"))),
            None => {}
        }
    }
    if out.len() < seeds.len() {
        return Err(anyhow!(
            "{} of {} seeds did not run",
            seeds.len() - out.len(),
            seeds.len()
        ));
    }
    Ok(out)
}

/// One line per seed: landmarks per frame and each mode's overall accuracy with its
/// interval.
fn per_seed_table(report: &SeedsReport, summaries: &[SimSummary]) -> String {
    let mut s = String::new();
    let names: Vec<&str> = report.methods.iter().map(|m| m.name.as_str()).collect();
    let _ = writeln!(
        s,
        "| seed | landmarks 0/1/2/3+ (%) | visited | {} |",
        names.join(" | ")
    );
    let _ = writeln!(s, "|---|---|---|{}", "---|".repeat(names.len()));
    for ((seed, r), summary) in report.seeds.iter().zip(&report.reports).zip(summaries) {
        let share = r
            .objects_per_frame
            .map(|v| format!("{:.0}", 100.0 * v))
            .join("/");
        let cells: Vec<String> = names
            .iter()
            .map(|n| {
                r.method(n).map_or("-".to_owned(), |m| {
                    let ci = m.overall_ci.map_or(String::new(), |c| {
                        format!(
                            " [{}, {}]",
                            pct(Some(c.accuracy.lo)),
                            pct(Some(c.accuracy.hi))
                        )
                    });
                    format!("{}{ci}", pct(m.overall.accuracy()))
                })
            })
            .collect();
        let _ = writeln!(
            s,
            "| {seed} | {share} | {}/{} | {} |",
            summary.regions_visited,
            summary.regions_mapped,
            cells.join(" | ")
        );
    }
    s
}

/// The range over seeds of the share of frames per landmark bucket, against the paper's.
fn shares_text(report: &SeedsReport) -> String {
    let range = report.objects_share_range();
    let cells: Vec<String> = (0..OBJECT_BUCKETS)
        .map(|b| {
            format!(
                "{b}{}: {:.1}–{:.1} (paper {:.0})",
                if b + 1 == OBJECT_BUCKETS { "+" } else { "" },
                100.0 * range[b].0,
                100.0 * range[b].1,
                PAPER_OBJECTS_SHARE[b]
            )
        })
        .collect();
    format!(
        "Landmarks per frame over seeds (%, min–max): {}",
        cells.join(", ")
    )
}

/// The goals of the experiment over seeds, each with whether it holds.
fn goals(report: &SeedsReport, route: pqs_sim::RouteKind) -> Vec<(String, bool)> {
    let n = report.seeds.len();
    let mut out = Vec::new();
    let close = report.reports.iter().filter(|r| shares_close(r)).count();
    out.push((
        format!(
            "landmarks per frame within {SHARE_TOLERANCE} points of the paper's 3/41/45/11 % on every seed: {close} of {n}{}",
            mix_goal_route_note(route)
        ),
        close == n,
    ));
    if let Some(best) = report.method("best") {
        let a = best.accuracy.map_or(0.0, |s| s.min);
        let an = best.accuracy_n.map_or(0.0, |s| s.min);
        out.push((format!("best: minimum accuracy {a:.3} >= 0.90"), a >= 0.90));
        out.push((
            format!("best: minimum accuracy-n {an:.3} >= 0.98"),
            an >= 0.98,
        ));
    }
    let per_seed = |ok: &dyn Fn(&Report) -> bool| report.reports.iter().filter(|r| ok(r)).count();
    let not_below = per_seed(&|r| pqs_below_pp(r).is_empty());
    out.push((
        format!("pqs >= pp - 1 point in every landmark bucket: {not_below} of {n} seeds"),
        not_below == n,
    ));
    for b in [0usize, 1] {
        let beats = per_seed(&|r| pqs_and_pp(r, b).is_some_and(|(q, p)| q > p));
        out.push((
            format!("pqs beats pp with {b} landmark(s): {beats} of {n} seeds"),
            beats == n,
        ));
    }
    out
}
