//! Malformed maps end with exit code 1 and one line naming the file, the key and the problem.

use pqs_tests::{pqs, stderr, temp_dir};

const GOOD: &str = r#"name = "t"
[[landmark]]
id = "a"
center = [0.0, 0.0]
size = [1.0, 1.0]
height = 0.5
[[landmark]]
id = "b"
center = [3.0, 0.0]
size = [1.0, 1.0]
height = 0.5
"#;

fn check(name: &str, text: &str, wants: &[&str]) {
    let dir = temp_dir(&format!("bad-{name}"));
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).expect("write map");
    let o = pqs(&["map", "info", path.to_str().expect("utf-8 path")]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{name}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{name}: one line, got {err}"
    );
    assert!(
        err.contains(&format!("{name}.toml")),
        "{name}: names the file: {err}"
    );
    for w in wants {
        assert!(err.contains(w), "{name}: {err} should contain {w}");
    }
    assert!(!err.contains("panicked"), "{name}: {err}");
}

#[test]
fn overlapping_footprints() {
    check(
        "overlap",
        &GOOD.replace("[3.0, 0.0]", "[0.5, 0.2]"),
        &["landmark[1]", "overlaps"],
    );
}

#[test]
fn touching_footprints() {
    check(
        "touch",
        &GOOD.replace("[3.0, 0.0]", "[1.0, 0.0]"),
        &["landmark[1]", "touches"],
    );
}

#[test]
fn duplicate_ids() {
    check(
        "duplicate",
        &GOOD.replace("id = \"b\"", "id = \"a\""),
        &["landmark[1].id", "duplicate"],
    );
}

#[test]
fn non_convex_polygon() {
    let text = GOOD.replace(
        "center = [3.0, 0.0]\nsize = [1.0, 1.0]",
        "polygon = [[2.0, 0.0], [4.0, 0.0], [3.0, 0.5], [4.0, 2.0], [2.0, 2.0]]",
    );
    check("nonconvex", &text, &["landmark[1].polygon", "not convex"]);
}

#[test]
fn zero_and_negative_sizes() {
    check(
        "zero-size",
        &GOOD.replacen("size = [1.0, 1.0]", "size = [0.0, 1.0]", 1),
        &["landmark[0].size", "positive"],
    );
    check(
        "negative-height",
        &GOOD.replacen("height = 0.5", "height = -1.0", 1),
        &["landmark[0].height", "positive"],
    );
}

#[test]
fn nan_values() {
    check(
        "nan",
        &GOOD.replace("[3.0, 0.0]", "[nan, 0.0]"),
        &["landmark[1].center", "finite"],
    );
    check(
        "nan-radius",
        &format!("[robot]\nradius = nan\n{GOOD}")
            .replacen("name = \"t\"\n", "", 1)
            .replacen("[robot]", "name = \"t\"\n[robot]", 1),
        &["robot.radius"],
    );
}

#[test]
fn missing_key_with_line_and_column() {
    check(
        "missing",
        &GOOD.replacen("height = 0.5\n", "", 1),
        &["line 2", "missing field `height`"],
    );
}

#[test]
fn misspelled_key_with_line_and_column() {
    check(
        "misspelled",
        &GOOD.replacen("size = [1.0, 1.0]", "sise = [1.0, 1.0]", 1),
        &["line 5, column 1", "unknown field `sise`"],
    );
}

#[test]
fn fewer_than_two_landmarks() {
    let one = GOOD
        .split("[[landmark]]\nid = \"b\"")
        .next()
        .unwrap_or_default();
    check("one", one, &["landmark", "at least 2 landmarks"]);
}

#[test]
fn syntax_error_and_missing_file() {
    check("syntax", "name = \"t\"\n[[landmark]\n", &["line 2"]);
    let o = pqs(&["map", "info", "/nonexistent/map.toml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("cannot read map /nonexistent/map.toml"),
        "{}",
        stderr(&o)
    );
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
