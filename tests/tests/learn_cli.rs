//! `pqs map learn` through the binary: a simulated log learned back into a map, compared with
//! the true one, drawn, and replayed on.

use pqs_tests::{json, pqs, simulate_log, stderr, stdout, temp_dir};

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

    // The learned file is a map like any other.
    let info = pqs(&["map", "info", out]);
    assert!(info.status.success(), "{}", stderr(&info));

    // Replayed on it, scored against the true pose in its frame.
    let replay = pqs(&[
        "replay",
        log,
        "--map",
        out,
        "--truth-map",
        "maps/three_boxes.toml",
    ]);
    assert!(replay.status.success(), "{}", stderr(&replay));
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
