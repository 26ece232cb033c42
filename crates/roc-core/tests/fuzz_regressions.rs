//! Inputs the fuzzers (`fuzz/`, `scripts/fuzz.sh`) found to crash, kept so they never return.
//! Each test is named after what broke.

use roc_core::Map;

const TWO_BOXES_THEN: &str = "name = \"t\"\n[[landmark]]\nid = \"a\"\ncenter = [0.0, 0.0]\nsize = [1.0, 1.0]\nheight = 0.5\n[[landmark]]\nid = \"b\"\n";

#[test]
fn polygon_of_repeated_points_is_an_error_not_a_parry_panic() {
    // fuzz/artifacts/map_toml/crash-ee365982…: parry's hull panicked on two equal points.
    for polygon in [
        "[[2.0, 2.0], [2.0, 2.0]]",
        "[[2.0, 2.0], [2.0, 2.0], [2.0, 2.0]]",
        "[[2.0, 2.0]]",
        "[]",
    ] {
        let text = format!("{TWO_BOXES_THEN}polygon = {polygon}\nheight = 0.5\n");
        let e = Map::from_toml(&text).expect_err(polygon).to_string();
        assert!(e.contains("landmark[1].polygon"), "{polygon}: {e}");
        assert!(e.contains("not collinear"), "{polygon}: {e}");
    }
}
