//! Helpers for the end-to-end tests: run the built `pqs` binary and capture what it prints.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

pub mod bad_logs;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// The `pqs` binary of this build profile, built on first use.
pub fn pqs_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        // scripts/test.sh names the binary `cargo test --workspace` has just built (for
        // pqs-cli's own tests): building it again with `-p pqs-cli` alone would resolve other
        // features and recompile much of the workspace (minutes on a fresh machine).
        if let Some(bin) = std::env::var_os("PQS_TEST_BIN") {
            let bin = PathBuf::from(bin);
            assert!(
                bin.is_file(),
                "PQS_TEST_BIN={} is not a file",
                bin.display()
            );
            return bin;
        }
        // Tests live in target/<profile>/deps; the binary beside deps.
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target/<profile>");
        let release = profile_dir.ends_with("release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
        let mut build = Command::new(cargo);
        build
            .args(["build", "-q", "-p", "pqs-cli", "--bin", "pqs"])
            .current_dir(root());
        if release {
            build.arg("--release");
        }
        let status = build.status().expect("run cargo build");
        assert!(status.success(), "building pqs failed");
        profile_dir.join("pqs")
    })
}

/// Runs `pqs` with these arguments from the workspace root.
pub fn pqs(args: &[&str]) -> Output {
    Command::new(pqs_bin())
        .args(args)
        .current_dir(root())
        .output()
        .expect("run pqs")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Parses standard output as JSON, failing the test with stderr when it is not.
pub fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "pqs failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stdout(o)))
}

/// A fresh temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pqs-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Simulates `seconds` of driving on the three-box map with `seed` into
/// `dir/sim-three_boxes-<seed>.mcap`.
pub fn simulate_log(dir: &Path, seconds: &str, seed: &str) -> PathBuf {
    simulate_map_log(dir, "maps/three_boxes.toml", seconds, seed)
}

/// [`simulate_log`] on the map file `map` (a path from the repository's root), into
/// `dir/sim-<map's file stem>-<seed>.mcap`.
pub fn simulate_map_log(dir: &Path, map: &str, seconds: &str, seed: &str) -> PathBuf {
    let stem = Path::new(map)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("map");
    let log = dir.join(format!("sim-{stem}-{seed}.mcap"));
    let o = pqs(&[
        "simulate",
        map,
        "-o",
        log.to_str().expect("utf-8 path"),
        "--duration",
        seconds,
        "--seed",
        seed,
    ]);
    assert!(o.status.success(), "simulate: {}", stderr(&o));
    log
}
