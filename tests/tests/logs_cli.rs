//! `pqs simulate`, `pqs replay`, `pqs demo` and `pqs experiment` through the binary.

use std::path::Path;

use pqs_tests::{pqs, root, stderr, stdout, temp_dir};

fn simulate(dir: &Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let log = dir.join(name);
    let mut args = vec![
        "simulate",
        "maps/three_boxes.toml",
        "-o",
        log.to_str().expect("utf-8 path"),
        "--duration",
        "10",
    ];
    args.extend_from_slice(extra);
    let o = pqs(&args);
    assert!(o.status.success(), "simulate failed: {}", stderr(&o));
    log
}

#[test]
fn same_seed_writes_same_bytes() {
    let dir = temp_dir("same-seed");
    let a = simulate(&dir, "a.mcap", &["--seed", "5"]);
    let b = simulate(&dir, "b.mcap", &["--seed", "5"]);
    let c = simulate(&dir, "c.mcap", &["--seed", "6"]);
    let (a, b, c) = (
        std::fs::read(a).expect("a"),
        std::fs::read(b).expect("b"),
        std::fs::read(c).expect("c"),
    );
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(&a[..8], b"\x89MCAP0\r\n");
}

#[test]
fn replay_writes_every_output_with_the_report_contract() {
    let dir = temp_dir("replay-outputs");
    let log = simulate(&dir, "sim.mcap", &["--seed", "3"]);
    let (csv, report, svg, annotated) = (
        dir.join("frames.csv"),
        dir.join("report.json"),
        dir.join("confusion.svg"),
        dir.join("annotated.mcap"),
    );
    let o = pqs(&[
        "replay",
        log.to_str().expect("path"),
        "--csv",
        csv.to_str().expect("path"),
        "--report",
        report.to_str().expect("path"),
        "--svg",
        svg.to_str().expect("path"),
        "-o",
        annotated.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "replay failed: {}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("Table 2."), "{out}");
    assert!(out.contains("Table 3."), "{out}");
    for method in ["pp ", "pqs ", "best "] {
        assert!(out.contains(method), "{method} missing: {out}");
    }

    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("JSON");
    assert_eq!(report["frames"], 300, "10 s at 30 Hz");
    let shares = report["objects_per_frame"].as_array().expect("shares");
    assert_eq!(shares.len(), 4);
    let total: f64 = shares.iter().filter_map(|v| v.as_f64()).sum();
    assert!((total - 1.0).abs() < 1e-9, "shares sum to {total}");
    for mode in ["pp", "pqs", "best"] {
        let m = &report["modes"][mode];
        for key in ["accuracy", "accuracy_n"] {
            let a = m["overall"][key].as_f64().expect("accuracy");
            assert!((0.0..=1.0).contains(&a), "{mode} {key} = {a}");
        }
        let by_objects = m["by_objects"].as_array().expect("by_objects");
        assert_eq!(by_objects.len(), 4);
        assert_eq!(by_objects[0]["objects"], 0);
        let frames: u64 = by_objects.iter().filter_map(|b| b["frames"].as_u64()).sum();
        assert_eq!(
            frames,
            report["frames_evaluated"].as_u64().expect("evaluated")
        );
        let by_region = m["by_region"].as_array().expect("by_region");
        assert_eq!(by_region[0]["region"], "R1");
        assert!(by_region.iter().all(|r| r["few_frames"].is_boolean()));
        // Regression: 10 s are one bootstrap block, which resampled only to itself and gave
        // a zero-width interval ("98.3–98.3"); there is none now.
        assert!(
            m["overall"]["accuracy_ci95"].is_null(),
            "{mode}: {}",
            m["overall"]["accuracy_ci95"]
        );
    }

    let csv = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(csv.lines().count(), 301, "header + one row a frame");
    assert!(csv.starts_with("frame,time_s,run,"));
    assert!(
        std::fs::read_to_string(&svg)
            .expect("svg")
            .starts_with("<svg")
    );

    // The annotated log replays too, and its copy of the input gives the same tables.
    let again = pqs(&["replay", annotated.to_str().expect("path")]);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(stdout(&again), out);
    let bytes = std::fs::read(&annotated).expect("annotated");
    for topic in [
        "/pqs/region",
        "/pqs/belief",
        "/pqs/pose",
        "/camera/detections",
    ] {
        assert!(
            bytes.windows(topic.len()).any(|w| w == topic.as_bytes()),
            "{topic} missing from the annotated log"
        );
    }
    // Regression: an annotated log annotated again carried both replays' answers, two a
    // frame on /pqs/region that disagreed in 1,136 of 1,800 frames.
    let twice = dir.join("twice.mcap");
    let o = pqs(&[
        "replay",
        annotated.to_str().expect("path"),
        "--filter",
        "pqs",
        "-o",
        twice.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&twice).expect("annotated twice");
    let regions = mcap::MessageStream::new(&bytes)
        .expect("MCAP")
        .filter(|m| m.as_ref().is_ok_and(|m| m.channel.topic == "/pqs/region"))
        .count();
    assert_eq!(regions, 300, "one answer a frame");
    std::fs::remove_file(&twice).expect("remove");
    // Regression: on other relations the annotated log kept the log's true regions (of the
    // observable map) beside answers on the full one: they agreed in 0 of 1,800 frames.
    let full = dir.join("full.mcap");
    let o = pqs(&[
        "replay",
        log.to_str().expect("path"),
        "--relations",
        "full",
        "--filter",
        "pqs",
        "-o",
        full.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&full).expect("annotated on full relations");
    let mut by_topic: std::collections::BTreeMap<(String, u64), String> = Default::default();
    for m in mcap::MessageStream::new(&bytes).expect("MCAP") {
        let m = m.expect("message");
        if ["/pqs/region", "/pqs/ground_truth/region"].contains(&m.channel.topic.as_str()) {
            // std_msgs/String in CDR: 4 bytes of header, a u32 length, the text and a NUL.
            let text = String::from_utf8_lossy(&m.data[8..m.data.len() - 1]).into_owned();
            by_topic.insert((m.channel.topic.clone(), m.log_time), text);
        }
    }
    let truth: Vec<&String> = by_topic
        .iter()
        .filter(|((t, _), _)| t == "/pqs/ground_truth/region")
        .map(|(_, v)| v)
        .collect();
    assert_eq!(
        truth.len(),
        300,
        "one truth a frame, not the log's and this map's"
    );
    let agree = by_topic
        .iter()
        .filter(|((t, time), v)| {
            t == "/pqs/region"
                && by_topic.get(&("/pqs/ground_truth/region".into(), *time)) == Some(v)
        })
        .count();
    assert!(agree > 0, "the truth names this map's regions");
    std::fs::remove_file(&full).expect("remove");
    // Nothing left behind but the outputs.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "annotated.mcap",
            "confusion.svg",
            "frames.csv",
            "report.json",
            "sim.mcap"
        ]
    );
}

#[test]
fn replay_with_given_map_and_every_filter_mode() {
    let dir = temp_dir("replay-modes");
    let log = simulate(&dir, "sim.mcap", &["--seed", "4"]);
    let o = pqs(&[
        "replay",
        log.to_str().expect("path"),
        "--map",
        "maps/three_boxes.toml",
        "--filter",
        "all",
        "--confusion",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for mode in ["soft", "odometry", "recovery", "best", "Table 1."] {
        assert!(out.contains(mode), "{mode} missing");
    }
    // An unknown --filter value: tests/bad/cases.toml (replay-unknown-filter-mode).
}

#[test]
fn fit_saves_models_that_replay_uses() {
    let dir = temp_dir("fit");
    let train = simulate(&dir, "train.mcap", &["--seed", "21"]);
    let test = simulate(&dir, "test.mcap", &["--seed", "22"]);
    let o = pqs(&["fit", train.to_str().expect("path")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let models = dir.join("train.models.json");
    assert!(stdout(&o).contains(" labelled frames"), "{}", stdout(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&models).expect("models")).expect("JSON");
    assert_eq!(v["format"], "pqs-models/1");
    assert_eq!(v["regions"][0], "R1");
    let csv = dir.join("frames.csv");
    let o = pqs(&[
        "replay",
        test.to_str().expect("path"),
        "--models",
        models.to_str().expect("path"),
        "--filter",
        "learned",
        "--csv",
        csv.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("learned "), "{}", stdout(&o));
    // Regression: the tables showed pp-view, the CSV had no column for it.
    let csv = std::fs::read_to_string(&csv).expect("csv");
    assert!(
        csv.starts_with("frame,time_s,run,truth_published,truth,objects,landmarks,pp,pp-view,"),
        "{}",
        csv.lines().next().unwrap_or_default()
    );
    let o = pqs(&[
        "replay",
        test.to_str().expect("path"),
        "--filter",
        "learned",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("pqs fit"), "{}", stderr(&o));
    // Models of another map are refused with one line.
    let o = pqs(&[
        "replay",
        test.to_str().expect("path"),
        "--map",
        "maps/two_boxes.toml",
        "--models",
        models.to_str().expect("path"),
        "--filter",
        "learned",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("fitted on map"), "{}", stderr(&o));
}

// rosbag2 recordings (../shared/fixtures): tests/bad/cases.toml (log-rosbag2-*).

#[test]
fn truncated_log_reports_frames_then_the_offset() {
    let dir = temp_dir("truncated");
    let log = simulate(&dir, "sim.mcap", &["--seed", "8"]);
    let bytes = std::fs::read(&log).expect("log");
    let cut = dir.join("cut.mcap");
    // Two thirds into the last chunk: the frames of the chunks before it are whole.
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("indexed");
    let last = summary.chunk_indexes.last().expect("a chunk");
    let at = (last.chunk_start_offset + last.chunk_length * 2 / 3) as usize;
    std::fs::write(&cut, &bytes[..at]).expect("write");
    let report = dir.join("report.json");
    let o = pqs(&[
        "replay",
        cut.to_str().expect("path"),
        "--report",
        report.to_str().expect("path"),
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("truncated"), "{err}");
    assert!(err.contains(&format!("byte {at}")), "{err}");
    assert!(stdout(&o).contains("Table 3."), "tables of the frames read");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("JSON");
    let frames = json["frames"].as_u64().expect("frames");
    assert!(frames > 0 && frames < 300, "{frames} frames before the cut");
    // Regression: the report of a damaged log looked like a whole log's without the exit code.
    let fault = json["fault"].as_str().expect("the fault, in the report");
    assert!(fault.contains(&format!("byte {at}")), "{fault}");
}

#[test]
fn corrupt_chunk_is_an_error_with_an_offset_not_a_panic() {
    let dir = temp_dir("corrupt");
    let log = simulate(&dir, "sim.mcap", &["--seed", "9"]);
    let mut bytes = std::fs::read(&log).expect("log");
    // Flip bytes in the middle of the data section (inside a compressed chunk).
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, &bytes).expect("write");
    let o = pqs(&["replay", bad.to_str().expect("path")]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("byte"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // Files that are not MCAP, or missing: tests/bad/cases.toml.
}

#[test]
fn trajectory_file_drives_the_robot() {
    let dir = temp_dir("trajectory");
    let traj = dir.join("path.csv");
    std::fs::write(&traj, "t,x,y,yaw_deg\n0,5.5,-1,90\n4,5.5,3,90\n").expect("write");
    let log = dir.join("t.mcap");
    let o = pqs(&[
        "simulate",
        "maps/three_boxes.toml",
        "-o",
        log.to_str().expect("path"),
        "--trajectory",
        traj.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("120 frames"), "{}", stdout(&o));
    std::fs::write(&traj, "0,1,2\n").expect("write");
    let o = pqs(&[
        "simulate",
        "maps/three_boxes.toml",
        "-o",
        log.to_str().expect("path"),
        "--trajectory",
        traj.to_str().expect("path"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("line 1"), "{}", stderr(&o));
}

/// `text`'s words joined by single spaces: the demo wraps its headline at spaces, so a phrase
/// is looked for in the words, not across line breaks.
fn words(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn demo_prints_a_summary_in_100_columns_and_the_tables_on_request() {
    let o = pqs(&["demo", "--duration", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.starts_with("PQS demo:"), "{out}");
    assert!(words(&out).contains("600 frames"), "{out}");
    assert!(out.contains("Accuracy (%) by landmarks"), "{out}");
    assert!(!out.contains("Table 2."), "{out}");
    let widest = out.lines().map(|l| l.chars().count()).max();
    assert!(
        widest <= Some(100),
        "a line of {widest:?} characters:\n{out}"
    );
    for mode in ["pp", "pqs", "metric", "best"] {
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().next() == Some(mode)),
            "no {mode} row:\n{out}"
        );
    }

    let o = pqs(&["demo", "--duration", "20", "--tables"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(words(&out).contains("600 frames"), "{out}");
    assert!(out.contains("Table 2.") && out.contains("Table 3."));
}

#[test]
fn readme_shows_what_the_demo_prints() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README");
    let start = readme
        .find("```text\nPQS demo:")
        .expect("demo block in README")
        + 8;
    let block = &readme[start..start + readme[start..].find("```").expect("block end")];
    let o = pqs(&["demo"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for line in block.lines().filter(|l| *l != "…") {
        assert!(
            out.lines().any(|o| o == line),
            "README line not printed: {line:?}"
        );
    }
}

#[test]
fn experiment_writes_markdown_with_its_command() {
    let dir = temp_dir("experiment");
    let md = dir.join("results.md");
    let o = pqs(&[
        "experiment",
        "--runs",
        "1",
        "--duration",
        "10",
        "--markdown",
        md.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&md).expect("markdown");
    assert!(text.contains(
        "cargo run --release -p pqs-cli -- experiment --seed 2016 --runs 1 --duration 10"
    ));
    assert!(text.contains("| paper pqs | 59.0 | 73.2 |"));
}

#[test]
fn experiment_over_two_seeds_reports_means_minima_and_intervals() {
    let dir = temp_dir("experiment-seeds");
    let report = dir.join("seeds.json");
    let o = pqs(&[
        "experiment",
        "--seeds",
        "5..6",
        "--runs",
        "1",
        "--duration",
        "10",
        "--report",
        report.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("Accuracy over 2 seeds (%)"), "{out}");
    assert!(out.contains("Goals over seeds:"), "{out}");
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("JSON");
    assert_eq!(v["seeds"], serde_json::json!([5, 6]));
    assert!(
        v["command"]
            .as_str()
            .expect("command")
            .contains("--seeds 5..6")
    );
    let per_seed = v["per_seed"].as_array().expect("per_seed");
    assert_eq!(per_seed.len(), 2);
    // PP and PP over the fitted view rules report their tie sets.
    for pp in ["pp", "pp-view"] {
        let overall = &per_seed[0]["modes"][pp]["overall"];
        let t = &overall["tie_set_mean"];
        assert!(
            t.is_null() || t.as_f64().is_some_and(|t| t >= 1.0),
            "{pp}: {t}"
        );
        assert!(overall["unanswered"].is_u64(), "{pp}: {overall}");
    }
    for mode in ["pp", "pqs", "best"] {
        let values: Vec<f64> = per_seed
            .iter()
            .map(|r| {
                r["modes"][mode]["overall"]["accuracy"]
                    .as_f64()
                    .expect("accuracy")
            })
            .collect();
        let stats = &v["modes"][mode]["accuracy"];
        assert_eq!(stats["n"], 2, "{mode}");
        let mean = (values[0] + values[1]) / 2.0;
        assert!(
            (stats["mean"].as_f64().expect("mean") - mean).abs() < 1e-12,
            "{mode}"
        );
        assert_eq!(
            stats["min"].as_f64(),
            Some(values[0].min(values[1])),
            "{mode}"
        );
        let (lo, hi) = (&stats["ci95"]["lo"], &stats["ci95"]["hi"]);
        assert!(
            lo.as_f64().expect("lo") <= mean && mean <= hi.as_f64().expect("hi"),
            "{mode}: the interval of the mean holds the mean"
        );
        assert_eq!(
            v["modes"][mode]["by_objects"].as_array().map(Vec::len),
            Some(4)
        );
    }
}

#[test]
fn experiment_seeds_rejects_an_empty_range() {
    let o = pqs(&["experiment", "--seeds", "9..3"]);
    assert_eq!(o.status.code(), Some(2), "a usage error");
    assert!(stderr(&o).contains("empty range 9..3"), "{}", stderr(&o));
}

/// Paper mode's image model was a Gaussian of σ = 1 hop on the paper's map too, which threw
/// PP's evidence away: with three or more landmarks in view PQS fell 30 points below PP.
#[test]
fn paper_mode_is_not_below_pp_in_any_landmark_bucket_on_the_paper_map() {
    let dir = temp_dir("paper-shape");
    let (log, report) = (dir.join("loops.mcap"), dir.join("report.json"));
    let o = pqs(&[
        "simulate",
        "maps/three_boxes.toml",
        "--relations",
        "full",
        "--route",
        "loops",
        "--runs",
        "2",
        "--duration",
        "60",
        "-o",
        log.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = pqs(&[
        "replay",
        log.to_str().expect("path"),
        "--relations",
        "full",
        "--filter",
        "pqs",
        "--report",
        report.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("JSON");
    for b in 0..4 {
        let at = |mode: &str| v["modes"][mode]["by_objects"][b]["accuracy"].as_f64();
        if let (Some(q), Some(p)) = (at("pqs"), at("pp")) {
            assert!(q >= p - 0.01, "{b} landmarks: pqs {q:.3} < pp {p:.3}");
        }
    }
}

/// The overall accuracy (%) of `mode` in a replay's printed tables.
fn overall_accuracy(out: &str, mode: &str) -> f64 {
    out.lines()
        .rev()
        .find_map(|l| {
            let mut w = l.split_whitespace();
            (w.next() == Some(mode)).then(|| w.next()?.parse().ok())?
        })
        .unwrap_or_else(|| panic!("no overall line for {mode} in:\n{out}"))
}

#[test]
fn replay_on_other_relations_scores_the_true_pose_not_another_maps_region_ids() {
    // A log simulated with observable regions names them in its ground truth ("R3"); replayed
    // with --relations full, region "R3" of the other map was compared with it (best 5 %).
    let dir = temp_dir("replay-other-relations");
    let log = simulate(&dir, "sim.mcap", &["--seed", "4"]);
    let log = log.to_str().expect("path");
    let full = pqs(&["replay", log, "--relations", "full"]);
    assert!(full.status.success(), "{}", stderr(&full));
    assert!(
        stderr(&full).contains("note: accuracy scored against the true pose located on this map: the log's true regions are those of its map with observable relations, not full"),
        "{}",
        stderr(&full)
    );
    assert!(
        overall_accuracy(&stdout(&full), "best") > 50.0,
        "{}",
        stdout(&full)
    );
    // Scoring from the pose is scoring from the region ids when the regions are the same: the
    // same map under another text (a comment added) prints the same tables.
    let copy = dir.join("copy.toml");
    let text = std::fs::read_to_string(root().join("maps/three_boxes.toml")).expect("map");
    std::fs::write(&copy, text + "# a copy\n").expect("write");
    let same = pqs(&["replay", log]);
    let copied = pqs(&["replay", log, "--map", copy.to_str().expect("path")]);
    assert!(stderr(&copied).contains("those of the map attached to it"));
    assert_eq!(stdout(&same), stdout(&copied));
}

#[test]
fn a_map_with_no_mapped_region_is_said_by_simulate_and_refused_by_replay() {
    // Regression: under full relations a 10-landmark room is all slivers; simulate quietly
    // drove the loops instead of the tour and replay evaluated no frame, both exiting 0.
    let dir = temp_dir("no-mapped-region");
    let map = dir.join("random10.toml");
    let map = map.to_str().expect("utf-8");
    let o = pqs(&[
        "map",
        "random",
        "--landmarks",
        "10",
        "--seed",
        "1",
        "-o",
        map,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = dir.join("full.mcap");
    let log = log.to_str().expect("utf-8");
    let o = pqs(&[
        "simulate",
        map,
        "--relations",
        "full",
        "--duration",
        "2",
        "-o",
        log,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: ")
            && stderr(&o).contains("no mapped region under full relations")
            && stderr(&o).contains("drives the loops instead of the tour"),
        "{}",
        stderr(&o)
    );
    let o = pqs(&["replay", log, "--relations", "full"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("the map has no mapped region") && err.contains("--relations observable"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
