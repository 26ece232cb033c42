//! `pqs live` end to end, over DDS, each run inside a network namespace of its own that holds
//! only `lo` (`scripts/netns.sh`), with RustDDS restricted to loopback (`--loopback-only`) and
//! a random domain id. They need root for `unshare --net`, so they are ignored by default:
//! `cargo test --test live -- --ignored` runs them (as `scripts/test.sh` does when it is root)
//! and fails, saying why, where they cannot run.

use std::path::Path;
use std::process::{Command, Output};

use pqs_tests::{pqs, pqs_bin, root, simulate_log as simulate, stderr, temp_dir};

/// Why live tests cannot run here, if they cannot.
fn cannot_run() -> Option<String> {
    let ok = Command::new("unshare")
        .args(["--net", "--", "true"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        return Some("`unshare --net` failed (needs root): live DDS tests cannot run".into());
    }
    let ip = Command::new("ip").arg("-V").output().is_ok();
    (!ip).then(|| "no `ip` command: live DDS tests cannot run".into())
}

/// Whether this process may run under SCHED_FIFO (root in a container may lack
/// CAP_SYS_NICE, or its cgroup real-time time).
fn realtime_allowed() -> bool {
    Command::new("chrt")
        .args(["-f", "1", "true"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A domain id of this run (1–200), from the clock and the process id.
fn random_domain() -> u16 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    1 + ((nanos ^ std::process::id().wrapping_mul(2_654_435_761)) % 200) as u16
}

/// The published column (the last) of `pqs replay --csv`, frame by frame.
fn replay_regions(dir: &Path, log: &Path, filter: &str) -> Vec<String> {
    let csv = dir.join("replay.csv");
    let o = pqs(&[
        "replay",
        log.to_str().expect("utf-8"),
        "--map",
        "maps/three_boxes.toml",
        "--filter",
        filter,
        "--csv",
        csv.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "replay: {}", stderr(&o));
    let text = std::fs::read_to_string(&csv).expect("replay csv");
    text.lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap_or_default().to_owned())
        .collect()
}

/// The `frame,region` rows of `pqs play --regions-csv`.
fn played_regions(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).expect("regions csv");
    text.lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap_or_default().to_owned())
        .collect()
}

/// `pqs live` and `peer` in a fresh namespace, through `tests/live/with_node.sh`, all bounded
/// by `timeout` (TERM, then KILL 5 s later).
fn with_node(out: &Path, node: &[&str], peer: &[&str], seconds: u32) -> Output {
    let root = root();
    let mut cmd = Command::new("timeout");
    cmd.args(["-s", "TERM", "-k", "5", &seconds.to_string()])
        .arg(root.join("scripts/netns.sh"))
        .arg(root.join("tests/live/with_node.sh"))
        .arg(out)
        .arg(pqs_bin())
        .args(node)
        .arg("::")
        .args(peer)
        .current_dir(&root)
        .env("RUST_LOG", "info,rustdds=warn,ros2_client=warn");
    cmd.output().expect("run the live session")
}

fn node_log(out: &Path) -> String {
    std::fs::read_to_string(out.join("live.log")).unwrap_or_default()
}

#[test]
#[ignore = "needs root for its network namespace (unshare --net); scripts/test.sh runs it as root"]
fn live_region_matches_replay_frame_for_frame() {
    if let Some(why) = cannot_run() {
        panic!("{why}");
    }
    let dir = temp_dir("live-equal");
    let log = simulate(&dir, "10", "7");
    let filter = "best";
    let expected = replay_regions(&dir, &log, filter);
    assert_eq!(expected.len(), 300);
    let domain = random_domain().to_string();
    let csv = dir.join("live.csv");
    let pqs = pqs_bin().to_str().expect("utf-8").to_owned();
    // Under SCHED_FIFO where allowed, as on a busy robot: the same answers.
    let realtime = realtime_allowed();
    if !realtime {
        eprintln!("no SCHED_FIFO here (chrt -f 1 true failed): the node runs without it");
    }
    let mut node_args = vec![
        "live",
        "--map",
        "maps/three_boxes.toml",
        "--filter",
        filter,
        "--domain-id",
        &domain,
        "--loopback-only",
        "--reliable",
        "--camera-info-topic",
        "/camera/camera_info",
    ];
    if realtime {
        node_args.extend(["--realtime-priority", "1"]);
    }
    let o = with_node(
        &dir,
        &node_args,
        &[
            &pqs,
            "play",
            log.to_str().expect("utf-8"),
            "--domain-id",
            &domain,
            "--loopback-only",
            "--lockstep",
            "--camera-info-topic",
            "/camera/camera_info",
            "--regions-csv",
            csv.to_str().expect("utf-8"),
        ],
        120,
    );
    let node = node_log(&dir);
    assert!(
        o.status.success(),
        "session failed: {}\nnode log:\n{node}",
        stderr(&o)
    );
    let got = played_regions(&csv);
    assert_eq!(got.len(), expected.len(), "one region per frame");
    let diffs: Vec<usize> = (0..got.len()).filter(|&i| got[i] != expected[i]).collect();
    assert!(
        diffs.is_empty(),
        "{} frames differ, first at {:?}",
        diffs.len(),
        diffs.first()
    );
    // Stopped by SIGINT, cleanly.
    let rc = std::fs::read_to_string(dir.join("live.rc")).unwrap_or_default();
    assert_eq!(rc.trim(), "0", "node exit code; log:\n{node}");
    assert!(node.contains("stopped: 300 frames"), "node log:\n{node}");
    assert_eq!(
        node.contains("SCHED_FIFO at priority 1"),
        realtime,
        "node log:\n{node}"
    );
}

#[test]
#[ignore = "needs root for its network namespace (unshare --net); scripts/test.sh runs it as root"]
fn live_keeps_running_through_restarts_garbage_and_disorder() {
    if let Some(why) = cannot_run() {
        panic!("{why}");
    }
    let dir = temp_dir("live-robust");
    let log = simulate(&dir, "10", "8");
    let expected = replay_regions(&dir, &log, "soft");
    let domain = random_domain().to_string();
    let pqs = pqs_bin().to_str().expect("utf-8").to_owned();
    let log_s = log.to_str().expect("utf-8").to_owned();
    let csv = dir.join("again.csv");
    let common =
        format!("--domain-id {domain} --loopback-only --camera-info-topic /camera/camera_info");
    // Three publishers one after the other: the log in lockstep; the log again as fast as
    // possible with undecodable messages first and each pair of frames swapped; the log a
    // third time in lockstep, which must again give replay's regions (time went back: a new
    // run).
    let peer = format!(
        "set -e
         {pqs} play {log_s} {common} --lockstep > /dev/null
         {pqs} play {log_s} {common} --speed 0 --malformed 3 --swap-pairs > /dev/null
         {pqs} play {log_s} {common} --lockstep --regions-csv {} > /dev/null",
        csv.display()
    );
    let o = with_node(
        &dir,
        &[
            "live",
            "--map",
            "maps/three_boxes.toml",
            "--filter",
            "soft",
            "--domain-id",
            &domain,
            "--loopback-only",
            "--reliable",
            // Deep enough for all three plays: with the default 10, a node slowed by a busy
            // machine lost the three malformed messages (pushed out of its reader's history by
            // the frames after them); another run logged none of the swapped pairs as out of
            // order.
            "--queue-depth",
            "2000",
            "--camera-info-topic",
            "/camera/camera_info",
        ],
        &["bash", "-c", &peer],
        180,
    );
    let node = node_log(&dir);
    assert!(
        o.status.success(),
        "session failed: {}\nnode log:\n{node}",
        stderr(&o)
    );
    assert_eq!(played_regions(&csv), expected, "third play vs replay");
    assert!(node.contains("does not decode"), "node log:\n{node}");
    assert!(
        node.contains("older than the last one"),
        "node log:\n{node}"
    );
    assert!(node.contains("a new timeline"), "node log:\n{node}");
    let rc = std::fs::read_to_string(dir.join("live.rc")).unwrap_or_default();
    assert_eq!(rc.trim(), "0", "node exit code; log:\n{node}");
}
