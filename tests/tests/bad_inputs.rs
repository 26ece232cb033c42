//! The bad-input corpus of `tests/bad/cases.toml`: each case ends with its exit code and a clear
//! message, never a panic; damaged logs still report the frames read before the damage.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use pqs_tests::bad_logs::{self, ChannelEdit};
use pqs_tests::{pqs_bin, root, simulate_log, stderr, stdout, temp_dir};
use serde::Deserialize;

#[derive(Debug, Deserialize)]
struct Corpus {
    case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    file: Option<String>,
    log: Option<String>,
    rewrite: Option<Rewrite>,
    special: Option<String>,
    args: Vec<String>,
    exit: i32,
    stderr: Vec<String>,
    #[serde(default)]
    one_line: bool,
    frames: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Rewrite {
    #[serde(rename = "type")]
    type_name: String,
    schema_text: Option<String>,
    schema_encoding: Option<String>,
    message_encoding: Option<String>,
    cut_messages_to: Option<usize>,
    #[serde(default = "yes")]
    keep_map: bool,
    map_text: Option<String>,
}

fn yes() -> bool {
    true
}

/// The good log every damaged one is made from: 100 s, several zstd chunks, map attached.
fn good_log() -> &'static [u8] {
    static LOG: OnceLock<Vec<u8>> = OnceLock::new();
    LOG.get_or_init(|| {
        let path = simulate_log(&temp_dir("bad-corpus-good"), "100", "30");
        std::fs::read(&path).expect("good log")
    })
}

fn running_as_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .map(|l| l.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}

fn have_setpriv() -> bool {
    Command::new("setpriv")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The input path of `case` inside `dir`.
fn make_input(case: &Case, dir: &Path) -> PathBuf {
    let bad = root().join("tests/bad");
    if let Some(f) = &case.file {
        return bad.join(f);
    }
    let path = dir.join("input.mcap");
    if let Some(kind) = &case.log {
        let bytes = if kind == "none" {
            good_log().to_vec()
        } else {
            bad_logs::damage(good_log(), kind)
        };
        std::fs::write(&path, bytes).expect("write input");
        return path;
    }
    if let Some(r) = &case.rewrite {
        let edit = ChannelEdit {
            schema_text: r.schema_text.clone(),
            schema_encoding: r.schema_encoding.clone(),
            message_encoding: r.message_encoding.clone(),
            cut_messages_to: r.cut_messages_to,
        };
        let bytes = bad_logs::rewrite(
            good_log(),
            &r.type_name,
            &edit,
            r.keep_map,
            r.map_text.as_deref(),
        );
        std::fs::write(&path, bytes).expect("write input");
        return path;
    }
    match case.special.as_deref() {
        Some("directory") => {
            let d = dir.join("a-directory.mcap");
            std::fs::create_dir_all(&d).expect("dir");
            d
        }
        Some("missing") => dir.join("missing.mcap"),
        Some("unreadable") if running_as_root() && !have_setpriv() => {
            panic!(
                "{}: root reads any file, and setpriv (util-linux) is missing to drop root",
                case.name
            )
        }
        Some("unreadable") => {
            use std::os::unix::fs::PermissionsExt;
            std::fs::write(&path, good_log()).expect("write input");
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o000)).expect("chmod");
            path
        }
        Some("no-depth") => {
            let o = pqs_tests::pqs(&[
                "simulate",
                "maps/three_boxes.toml",
                "--no-depth",
                "--duration",
                "20",
                "-o",
                path.to_str().expect("utf-8 path"),
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            path
        }
        Some("chatter-only") => {
            std::fs::write(&path, bad_logs::chatter_only()).expect("write input");
            path
        }
        Some(s) if s.starts_with("fixture:") => {
            let path = root()
                .join("tests/fixtures/rosbag2")
                .join(&s["fixture:".len()..]);
            assert!(
                path.is_file(),
                "{}: no fixture {}",
                case.name,
                path.display()
            );
            path
        }
        other => panic!("{}: no input kind {other:?}", case.name),
    }
}

/// Runs one case; `Err` says what was wrong.
fn run_case(case: &Case) -> Result<(), String> {
    let dir = temp_dir(&format!("bad-{}", case.name));
    let out = dir.join("out");
    std::fs::create_dir_all(&out).expect("out dir");
    let input = make_input(case, &dir);
    let args: Vec<String> = case
        .args
        .iter()
        .map(|a| {
            a.replace("{input}", input.to_str().expect("utf-8 path"))
                .replace("{out}", out.to_str().expect("utf-8 path"))
        })
        .collect();
    // Root reads any file: the unreadable case runs as nobody, from a binary nobody can reach.
    let output = if case.special.as_deref() == Some("unreadable") && running_as_root() {
        let bin = dir.join("pqs");
        if std::fs::hard_link(pqs_bin(), &bin).is_err() {
            std::fs::copy(pqs_bin(), &bin).expect("copy pqs");
        }
        Command::new("setpriv")
            .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .arg(&bin)
            .args(&args)
            .current_dir(&dir)
            .output()
            .expect("run setpriv")
    } else {
        Command::new(pqs_bin())
            .args(&args)
            .current_dir(root())
            .output()
            .expect("run pqs")
    };
    let err = stderr(&output);
    let mut wrong = Vec::new();
    if output.status.code() != Some(case.exit) {
        wrong.push(format!(
            "exit {:?}, expected {}",
            output.status.code(),
            case.exit
        ));
    }
    if err.contains("panicked") || err.contains("RUST_BACKTRACE") {
        wrong.push("panicked".to_owned());
    }
    for want in &case.stderr {
        if !err.contains(want.as_str()) {
            wrong.push(format!("stderr lacks {want:?}"));
        }
    }
    if case.one_line && err.trim_end().lines().count() != 1 {
        wrong.push("stderr is not one line".to_owned());
    }
    if let Some(frames) = &case.frames {
        let report: Option<serde_json::Value> = std::fs::read(out.join("report.json"))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let n = report.as_ref().and_then(|r| r["frames"].as_u64());
        match (frames.as_str(), n) {
            ("some", Some(n)) if n > 0 => {
                if !stdout(&output).contains("Table 3.") {
                    wrong.push("tables of the frames read not printed".to_owned());
                }
            }
            ("none", Some(0)) => {}
            _ => wrong.push(format!("report frames {n:?}, expected {frames}")),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    if wrong.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{}: {}\n    stderr: {}",
            case.name,
            wrong.join("; "),
            err.trim_end()
        ))
    }
}

#[test]
fn every_bad_input_ends_with_its_exit_code_and_message() {
    let text = std::fs::read_to_string(root().join("tests/bad/cases.toml")).expect("corpus");
    let corpus: Corpus = toml::from_str(&text).expect("corpus parses");
    assert!(corpus.case.len() >= 30, "{} cases", corpus.case.len());
    let mut names: Vec<&str> = corpus.case.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), corpus.case.len(), "case names are unique");
    // Cases are independent processes: run them on every core (the corpus is the slowest
    // test of the suite when run one by one).
    let good = good_log().len();
    assert!(good > 0);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    let mut failures: Vec<String> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut failed = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(case) = corpus.case.get(i) else {
                            break failed;
                        };
                        if let Err(e) = run_case(case) {
                            failed.push(e);
                        }
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a case runner panicked"))
            .collect()
    });
    failures.sort();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        corpus.case.len(),
        failures.join("\n")
    );
}
