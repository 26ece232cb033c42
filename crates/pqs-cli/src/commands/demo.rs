//! `pqs demo`: the built-in default. Simulates a short drive on the embedded three-box map,
//! localises it frame by frame with every filter mode as it is made, and prints the paper's
//! tables.

use std::sync::Arc;

use anyhow::{Context, Result};
use pqs_sim::SimOptions;
use roc_core::{DeriveOptions, Map, QualitativeMap, THREE_BOXES_TOML};

use super::fit::trained_simulation;
use super::replay::print_tables;
use super::simulate::summary_text;
use crate::cli::DemoArgs;
use crate::stdout::{out, outln};
use pqs_report::ReportText;

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    pqs_sim::flags::check_runs_and_duration(1, args.duration)?;
    let map = Map::from_toml(THREE_BOXES_TOML).context("embedded three-box map")?;
    let derive = DeriveOptions {
        relations: args.relations,
        ..DeriveOptions::default()
    };
    let qmap =
        Arc::new(QualitativeMap::derive_with(map, derive).context("embedded three-box map")?);
    let options = SimOptions {
        seed: 7,
        runs: 1,
        duration: args.duration,
        ..SimOptions::default()
    };
    let run = trained_simulation(&qmap, &options, false)?;
    let report = run.localizer.report();
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&report.to_json()).context("JSON")?
        )?;
        return Ok(());
    }
    let headline = format!(
        "PQS demo: {} mapped regions on the embedded three-box map; simulated {} s of driving \
         (seed {}): {}",
        qmap.mapped_regions().len(),
        args.duration,
        options.seed,
        summary_text(&run.summary)
    );
    outln!("{}\n", wrap(&headline, COLUMNS))?;
    if args.tables {
        print_tables(&report, None)?;
    } else {
        out!("{}", report.summary_text())?;
        outln!("\n{}", wrap(MODES_AND_TABLES, COLUMNS))?;
    }
    Ok(())
}

/// The width the default output keeps to.
const COLUMNS: usize = 100;

/// What the summary's rows are, and where the full tables are.
const MODES_AND_TABLES: &str = "pp is the paper's perceptual procedure alone and pqs its filter \
    (Algorithm 1); the other modes are this project's (README, \"pqs demo\"). The paper's Tables 2 \
    and 3 in full, a row per region and a column per mode: pqs demo --tables";

/// `text` broken at spaces into lines of at most `width` characters (a longer word stays whole).
fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line_len = 0;
    for word in text.split_whitespace() {
        let n = word.chars().count();
        if line_len > 0 && line_len + 1 + n > width {
            out.push('\n');
            line_len = 0;
        } else if line_len > 0 {
            out.push(' ');
            line_len += 1;
        }
        out.push_str(word);
        line_len += n;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn wrap_keeps_words_and_width() {
        let text = "one two three four five six seven eight nine ten eleven twelve";
        let w = wrap(text, 12);
        assert!(w.lines().all(|l| l.chars().count() <= 12), "{w}");
        assert_eq!(w.split_whitespace().collect::<Vec<_>>().join(" "), text);
        assert_eq!(wrap("a-very-long-word b", 4), "a-very-long-word\nb");
    }
}
