//! `pqs map …` and `pqs demo` through the built binary (`pqs map learn`: a simulated log
//! learned back into a map, compared with the true one, drawn, and replayed on).

use pqs_tests::{json, pqs, simulate_log, simulate_map_log, stderr, stdout, temp_dir};
use serde_json::Value;

const THREE: &str = "maps/three_boxes.toml";

/// `pqs map info` of the three-box map with the paper's full relations, as JSON, negligible
/// regions listed.
fn full_info_with_negligible() -> Value {
    json(&pqs(&[
        "map",
        "info",
        THREE,
        "--relations",
        "full",
        "--json",
        "--negligible",
    ]))
}

#[test]
fn info_json_lists_landmarks_lines_of_sight_and_regions() {
    // Mapped regions only by default; `--negligible` adds the others.
    let short = json(&pqs(&[
        "map",
        "info",
        THREE,
        "--relations",
        "full",
        "--json",
    ]));
    let listed = short["regions"].as_array().expect("regions");
    assert!(listed.iter().all(|r| r["mapped"] == true));
    assert_eq!(Some(listed.len() as u64), short["mapped_regions"].as_u64());
    assert_eq!(short["relations"], "full");
    assert!(
        short["coverage"]["mapped_share"]
            .as_f64()
            .is_some_and(|s| s > 0.6 && s < 0.8)
    );
    let v = full_info_with_negligible();
    assert_eq!(v["landmarks"].as_array().map(Vec::len), Some(3));
    let lines = v["lines_of_sight"].as_array().expect("lines");
    assert_eq!(lines.len(), 12, "4 per pair");
    assert_eq!(lines.iter().filter(|l| l["kind"] == "inner").count(), 6);
    assert_eq!(lines[0]["pair"], serde_json::json!(["r", "g"]));
    assert_eq!(lines[0]["tangent_points"].as_array().map(Vec::len), Some(2));
    let regions = v["regions"].as_array().expect("regions");
    let mapped: Vec<&Value> = regions.iter().filter(|r| r["mapped"] == true).collect();
    assert!(mapped.len() >= 20);
    assert!(
        regions.iter().any(|r| r["mapped"] == false),
        "negligible regions are listed too"
    );
    for (k, r) in mapped.iter().enumerate() {
        assert_eq!(r["id"], format!("R{}", k + 1));
        let signature = r["signature"].as_array().expect("signature");
        assert_eq!(signature.len(), 9, "3 pairs x 3 relations");
        let rule = r["rule"].as_array().expect("rule");
        assert!(rule.len() >= 3 && rule.iter().all(|p| signature.contains(p)));
        assert!(r["area"].as_f64().is_some_and(|a| a > 0.0));
        assert!(
            r["neighbours"].as_array().is_some_and(|n| !n.is_empty()),
            "{} has neighbours",
            r["id"]
        );
    }
    assert!(
        regions
            .iter()
            .filter(|r| r["mapped"] == false)
            .all(|r| r["id"].as_str().is_some_and(|s| s.starts_with('N')))
    );
}

#[test]
fn observe_accepts_negative_coordinates_and_reports_inside() {
    let v = json(&pqs(&[
        "map", "observe", THREE, "--at", "-2.5,3", "--at", "0,0", "--json",
    ]));
    let points = v.as_array().expect("array");
    assert_eq!(points.len(), 2);
    assert_eq!(points[0]["at"], serde_json::json!([-2.5, 3.0]));
    let pairs = points[0]["pairs"].as_array().expect("pairs");
    assert_eq!(pairs.len(), 3);
    assert_eq!(pairs[0]["pair"], serde_json::json!(["r", "g"]));
    let rels = pairs[0]["relations"].as_array().expect("relations");
    assert_eq!(rels.len(), 3);
    assert!(rels[1].as_str().is_some_and(|s| s.ends_with("(r,g)")));
    assert_eq!(points[1]["inside"], "r");
}

/// Regression: `map observe` printed every pair as seen under observable relations (the
/// default), where PP reads only the pairs in range and one field of view.
#[test]
fn observe_marks_the_pairs_a_region_rule_leaves_out_as_unobserved() {
    let info = json(&pqs(&["map", "info", THREE, "--json"]));
    let regions = info["regions"].as_array().expect("regions");
    let mut args = vec![
        "map".to_owned(),
        "observe".into(),
        THREE.into(),
        "--json".into(),
    ];
    for r in regions {
        let at = &r["label_point"];
        args.push("--at".into());
        args.push(format!("{},{}", at[0], at[1]));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let observed = json(&pqs(&args));
    let pair_of = |text: &str| {
        let start = text.rfind('(').expect("(") + 1;
        let inner = &text[start..start + text[start..].find(')').expect(")")];
        let mut ids: Vec<String> = inner.split(',').map(str::to_owned).collect();
        ids.sort();
        ids
    };
    // A label point can lie in a sliver absorbed into the region (at the edge of the range,
    // say), where the pairs in view are not the rule's: most regions agree, not all.
    let (mut unobserved, mut agree) = (0, 0);
    for (r, o) in regions.iter().zip(observed.as_array().expect("array")) {
        let mut in_rule: Vec<Vec<String>> = r["rule"]
            .as_array()
            .expect("rule")
            .iter()
            .map(|p| pair_of(p.as_str().expect("text")))
            .collect();
        in_rule.sort();
        in_rule.dedup();
        let mut seen = Vec::new();
        for p in o["pairs"].as_array().expect("pairs") {
            let mut ids: Vec<String> = serde_json::from_value(p["pair"].clone()).expect("ids");
            ids.sort();
            if p["observed"] == true {
                seen.push(ids);
            } else {
                unobserved += 1;
            }
        }
        seen.sort();
        agree += usize::from(seen == in_rule);
    }
    assert!(unobserved > 0);
    assert!(
        10 * agree >= 9 * regions.len(),
        "{agree} of {}",
        regions.len()
    );
    let text = String::from_utf8(pqs(&["map", "observe", THREE, "--at", "1.31,1.36"]).stdout)
        .expect("utf-8");
    assert!(text.contains("unobserved(r,g)"), "{text}");
    let full = String::from_utf8(
        pqs(&[
            "map",
            "observe",
            THREE,
            "--at",
            "1.31,1.36",
            "--relations",
            "full",
        ])
        .stdout,
    )
    .expect("utf-8");
    assert!(!full.contains("unobserved"), "{full}");
}

#[test]
fn locate_agrees_with_observe_and_explains_nulls() {
    let info = full_info_with_negligible();
    let rules: std::collections::HashMap<String, Vec<Value>> = info["regions"]
        .as_array()
        .expect("regions")
        .iter()
        .map(|r| {
            (
                r["id"].as_str().unwrap_or_default().to_owned(),
                r["signature"].as_array().cloned().unwrap_or_default(),
            )
        })
        .collect();
    let mut args = vec!["map", "locate", THREE, "--relations", "full", "--json"];
    let points: Vec<String> = (0..15)
        .flat_map(|i| {
            (0..15).map(move |j| format!("{},{}", -3.9 + 0.8 * i as f64, -3.9 + 0.8 * j as f64))
        })
        .collect();
    for p in &points {
        args.push("--at");
        args.push(p);
    }
    let located = json(&pqs(&args));
    let mut obs_args = vec!["map", "observe", THREE, "--json"];
    for p in &points {
        obs_args.push("--at");
        obs_args.push(p);
    }
    let observed = json(&pqs(&obs_args));
    let mut mapped = 0;
    for (l, o) in located
        .as_array()
        .expect("array")
        .iter()
        .zip(observed.as_array().expect("array"))
    {
        if let Some(id) = l["region"].as_str() {
            mapped += 1;
            let seen: Vec<Value> = o["pairs"]
                .as_array()
                .expect("pairs")
                .iter()
                .flat_map(|p| p["relations"].as_array().cloned().unwrap_or_default())
                .collect();
            assert_eq!(&seen, &rules[id], "at {}", l["at"]);
        } else {
            assert!(
                ["negligible", "inside", "outside"].contains(&l["reason"].as_str().unwrap_or("")),
                "{l}"
            );
        }
    }
    assert!(mapped > 150, "{mapped} of 225 points in mapped regions");

    let edge = json(&pqs(&[
        "map",
        "locate",
        THREE,
        "--relations",
        "full",
        "--at",
        "100,0",
        "--at",
        "0.1,0.1",
        "--json",
    ]));
    assert_eq!(edge[0]["region"], Value::Null);
    assert_eq!(edge[0]["reason"], "outside");
    assert_eq!(edge[1]["reason"], "inside");
}

#[test]
fn render_writes_an_svg_picture() {
    let dir = temp_dir("render");
    let out = dir.join("map.svg");
    let o = pqs(&[
        "map",
        "render",
        THREE,
        "-o",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&out).expect("svg written");
    assert!(svg.starts_with("<svg"));
    for needle in [
        "#d62728",
        "#2ca02c",
        "#1f77b4",
        ">R1<",
        "url(#negligible)",
        "id=\"scale-bar\"",
        "id=\"lines-of-sight\"",
    ] {
        assert!(svg.contains(needle), "svg lacks {needle}");
    }
    assert!(svg.trim_end().ends_with("</svg>"));
}

#[test]
fn two_box_map_has_figure_3_regions() {
    let v = json(&pqs(&[
        "map",
        "info",
        "maps/two_boxes.toml",
        "--relations",
        "full",
        "--json",
    ]));
    let rules: Vec<String> = v["regions"]
        .as_array()
        .expect("regions")
        .iter()
        .filter(|r| r["mapped"] == true)
        .flat_map(|r| r["rule"].as_array().cloned().unwrap_or_default())
        .filter_map(|s| s.as_str().map(str::to_owned))
        .collect();
    // Figure 3's regions 1, 3, 4 and 5: DC, partial occlusion, total occlusion (TPPI, NTPPI).
    for want in [
        "NonOccludesDC(o1,o2)",
        "PartiallyOccludesPO(",
        "TotallyOccludesNTPPI(o1,o2)",
    ] {
        assert!(
            rules.iter().any(|s| s.starts_with(want)),
            "no region with {want}"
        );
    }
}

#[test]
fn viewpoint_outside_bounds_or_inside_footprint_has_an_answer() {
    let o = pqs(&[
        "map",
        "locate",
        "maps/two_boxes.toml",
        "--at",
        "-1000,1000",
        "--at",
        "0,0",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v[0]["reason"], "outside");
    assert_eq!(v[1]["reason"], "inside");
}

/// Regression: the learner assumed the paper's mounting (90°, 0.45 m) whatever the log said;
/// a log's `/tf_static` now gives it, and the flags override it.
#[test]
fn a_camera_mounted_otherwise_is_read_from_tf_static() {
    let dir = temp_dir("learn-mounting");
    let text = std::fs::read_to_string(pqs_tests::root().join("maps/three_boxes.toml"))
        .expect("map")
        .replacen("yaw_deg = 90.0", "yaw_deg = -90.0", 1)
        .replacen("mount_height = 0.45", "mount_height = 0.6", 1);
    let map = dir.join("facing-right.toml");
    std::fs::write(&map, text).expect("write map");
    let map = map.to_str().expect("utf-8");
    let log = simulate_map_log(&dir, map, "120", "2");
    let log = log.to_str().expect("utf-8");
    let out = dir.join("learned.toml");
    let out = out.to_str().expect("utf-8");
    let j = json(&pqs(&[
        "map", "learn", log, "-o", out, "--truth", map, "--json",
    ]));
    let camera = &j["camera"];
    let near = |v: &Value, x: f64| v.as_f64().is_some_and(|v| (v - x).abs() < 1e-6);
    assert!(
        near(&camera["yaw_deg"], -90.0) && near(&camera["mount_height"], 0.6),
        "{camera}"
    );
    assert!(near(&camera["tf_static"]["yaw_deg"], -90.0), "{camera}");
    let c = &j["comparison"];
    assert!(c["missing"].as_array().is_some_and(Vec::is_empty), "{c}");
    assert!(c["center_rms"].as_f64().is_some_and(|v| v < 0.15), "{c}");
    let text = pqs(&["map", "learn", log, "-o", out]);
    assert!(
        stdout(&text).contains("camera: yaw -90.0 deg, 0.60 m up (from the log's /tf_static)"),
        "{}",
        stdout(&text)
    );
    // The flags override it: the paper's mounting, wrong for this log, places nothing.
    let given = pqs(&["map", "learn", log, "-o", out, "--camera-yaw-deg", "90"]);
    assert!(
        !given.status.success() && stderr(&given).contains("0 landmark(s) could be placed"),
        "{}",
        stderr(&given)
    );
}

#[test]
fn a_simulated_log_learns_back_its_map_and_replays_on_it() {
    let dir = temp_dir("learn");
    let log = simulate_log(&dir, "60", "1");
    let (log, out, svg) = (
        log.to_str().expect("utf-8"),
        dir.join("learned.toml"),
        dir.join("learned.svg"),
    );
    let (out, svg) = (out.to_str().expect("utf-8"), svg.to_str().expect("utf-8"));
    let j = json(&pqs(&[
        "map",
        "learn",
        log,
        "-o",
        out,
        "--truth",
        "maps/three_boxes.toml",
        "--svg",
        svg,
        "--json",
    ]));
    let c = &j["comparison"];
    assert_eq!(j["landmarks"].as_array().map(Vec::len), Some(3), "{j}");
    assert!(c["missing"].as_array().is_some_and(Vec::is_empty), "{c}");
    assert!(c["extra"].as_array().is_some_and(Vec::is_empty), "{c}");
    assert!(c["center_rms"].as_f64().is_some_and(|v| v < 0.15), "{c}");
    assert!(c["size_error_max"].as_f64().is_some_and(|v| v < 0.2), "{c}");
    assert!(
        c["signature_agreement"].as_f64().is_some_and(|v| v >= 0.9),
        "{c}"
    );
    let picture = std::fs::read_to_string(svg).expect("svg written");
    assert!(picture.starts_with("<svg") && picture.matches("<polygon").count() == 6);
    assert!(picture.contains("stroke-dasharray=\"5,3\"") && picture.contains("<polyline"));
    // Regression: the picture was the learned map's bounds, and a true landmark the learner
    // never saw, beyond them, was cut off. Every point drawn lies in the picture.
    let far = dir.join("with-a-far-landmark.toml");
    let truth = std::fs::read_to_string(pqs_tests::root().join("maps/three_boxes.toml"))
        .expect("map")
        .replacen("max = [8.0, 8.0]", "max = [30.0, 30.0]", 1)
        + "\n[[landmark]]\nid = \"far\"\ncenter = [25.0, 25.0]\nsize = [1.0, 1.0]\nheight = 0.5\n";
    std::fs::write(&far, truth).expect("write");
    let o = pqs(&[
        "map",
        "learn",
        log,
        "-o",
        out,
        "--truth",
        far.to_str().expect("utf-8"),
        "--svg",
        svg,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let picture = std::fs::read_to_string(svg).expect("svg written");
    let size = |key: &str| -> f64 {
        let at = picture.find(&format!("{key}=\"")).expect("size") + key.len() + 2;
        picture[at..]
            .split('"')
            .next()
            .and_then(|v| v.parse().ok())
            .expect("a number")
    };
    let (w, h) = (size("width"), size("height"));
    let points: Vec<(f64, f64)> = picture
        .split("points=\"")
        .skip(1)
        .flat_map(|rest| rest.split('"').next().unwrap_or("").split(' '))
        .filter_map(|xy| xy.split_once(','))
        .map(|(x, y)| (x.parse().expect("x"), y.parse().expect("y")))
        .collect();
    assert_eq!(
        picture.matches("<polygon").count(),
        7,
        "the far one drawn too"
    );
    assert!(
        points
            .iter()
            .all(|&(x, y)| (0.0..=w).contains(&x) && (0.0..=h).contains(&y)),
        "a point outside {w} × {h}"
    );

    // The learned file is a map like any other.
    let info = pqs(&["map", "info", out]);
    assert!(info.status.success(), "{}", stderr(&info));

    // Replayed on it, scored against the true pose in its frame.
    let annotated = dir.join("annotated.mcap");
    let replay = pqs(&[
        "replay",
        log,
        "--map",
        out,
        "--truth-map",
        "maps/three_boxes.toml",
        "-o",
        annotated.to_str().expect("utf-8"),
    ]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    // The log's true pose and `/tf` place the robot in the other map's frame: left out, the
    // camera's mounting kept.
    let bytes = std::fs::read(&annotated).expect("annotated log");
    let topics: std::collections::BTreeSet<String> = mcap::MessageStream::new(&bytes)
        .expect("MCAP")
        .map(|m| m.expect("message").channel.topic.clone())
        .collect();
    assert!(!topics.contains("/tf") && !topics.contains("/pqs/ground_truth/pose"));
    assert!(topics.contains("/tf_static") && topics.contains("/pqs/region"));
    // Regression: the note telling a user to pass `--truth-map` was printed when they had.
    assert!(
        !stderr(&replay).contains("note: accuracy scored"),
        "{}",
        stderr(&replay)
    );
    let best = stdout(&replay)
        .lines()
        .find_map(|l| l.strip_prefix("best").map(str::to_owned))
        .expect("a best row");
    let exact: f64 = best
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .expect("an accuracy");
    assert!(exact > 80.0, "{best}");

    // A landmark seen from too few keyframes is left out, by name.
    let fewest = j["landmarks"]
        .as_array()
        .expect("landmarks")
        .iter()
        .min_by_key(|l| l["keyframes"].as_u64())
        .expect("one");
    let threshold = (fewest["keyframes"].as_u64().expect("count") + 1).to_string();
    let o = pqs(&[
        "map",
        "learn",
        log,
        "-o",
        out,
        "--min-keyframes",
        &threshold,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let id = fewest["id"].as_str().expect("id");
    assert!(
        stderr(&o).contains(&format!("warning: landmark \"{id}\" left out")),
        "{}",
        stderr(&o)
    );
}

/// A minute of `room_6` (seed 10) fitted the sofa `o` 32° off its wall from the best start of
/// the footprint search alone, and keyframes of a few detections pulled its centre as hard as
/// ones of thirty: 31.7° off, 12.0 % size error and 65.7 % signature agreement (now 1.2°,
/// 2.2 % and 83.2 %).
#[test]
fn a_sofa_seen_from_one_side_for_a_minute_is_not_learned_turned() {
    let dir = temp_dir("learn-sofa");
    let log = simulate_map_log(&dir, "maps/room_6.toml", "60", "10");
    let out = dir.join("learned.toml");
    let j = json(&pqs(&[
        "map",
        "learn",
        log.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
        "--truth",
        "maps/room_6.toml",
        "--json",
    ]));
    let c = &j["comparison"];
    let sofa = c["landmarks"]
        .as_array()
        .and_then(|ls| ls.iter().find(|l| l["id"] == "o"))
        .expect("the sofa compared");
    assert!(sofa["size_error"].as_f64().is_some_and(|e| e < 0.1), "{c}");
    assert!(
        c["signature_agreement"].as_f64().is_some_and(|a| a > 0.8),
        "{c}"
    );
    // Its long side in the true map's frame runs along x, as the file has it (yaw 0).
    let learned = j["landmarks"]
        .as_array()
        .and_then(|ls| ls.iter().find(|l| l["id"] == "o"))
        .expect("the sofa learned");
    let number = |v: &Value| v.as_f64().expect("a number");
    let (size, yaw) = (&learned["size"], number(&learned["yaw_deg"]));
    let long_side = if number(&size[0]) >= number(&size[1]) {
        yaw
    } else {
        yaw + 90.0
    };
    let turned = (long_side + number(&c["alignment"]["theta_deg"])).rem_euclid(180.0);
    assert!(turned.min(180.0 - turned) < 5.0, "turned {turned} deg: {j}");
}

#[test]
fn info_piped_into_head_exits_quietly_instead_of_panicking() {
    // `pqs map info … | head`: the reader leaves after one line; 260 kB of JSON is more than
    // a pipe holds, so pqs writes into a closed pipe. It used to panic in `println!`.
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let mut child = Command::new(pqs_tests::pqs_bin())
        .args(["map", "info", THREE, "--json"])
        .current_dir(pqs_tests::root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run pqs");
    let mut first = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut first)
        .expect("first line");
    assert_eq!(first.trim(), "{");
    let out = child.wait_with_output().expect("pqs ends");
    assert!(out.status.success(), "{:?}: {}", out.status, stderr(&out));
    assert_eq!(stderr(&out), "", "no message for a reader that left");
}
