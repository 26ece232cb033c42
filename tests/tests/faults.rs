//! Faults at the process boundary: `pqs replay -o` killed with SIGKILL leaves no output or a
//! complete one, never a broken file; the annotated log copies every input message unchanged.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use pqs_tests::{pqs, pqs_bin, simulate_log as simulate, stderr, temp_dir};

/// Every message of a log: (topic, log time, sequence) → bytes.
fn messages(path: &Path) -> BTreeMap<(String, u64, u32), Vec<u8>> {
    let bytes = std::fs::read(path).expect("read log");
    mcap::MessageStream::new(&bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a whole message");
            (
                (m.channel.topic.clone(), m.log_time, m.sequence),
                m.data.into_owned(),
            )
        })
        .collect()
}

/// The topics replay adds to an annotated log (the true path is in the simulated input).
const ADDED: [&str; 6] = [
    "/pqs/region",
    "/pqs/belief",
    "/pqs/pose",
    "/pqs/accuracy",
    "/pqs/map",
    "/pqs/belief/markers",
];

#[test]
fn annotated_log_holds_every_input_message_unchanged() {
    let dir = temp_dir("annotated-copy");
    let log = simulate(&dir, "20", "41");
    let out = dir.join("annotated.mcap");
    let o = pqs(&[
        "replay",
        log.to_str().expect("path"),
        "-o",
        out.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let input = messages(&log);
    let output = messages(&out);
    let copied: BTreeMap<_, _> = output
        .iter()
        .filter(|((topic, _, _), _)| !ADDED.contains(&topic.as_str()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    assert_eq!(copied.len(), input.len(), "message count");
    let in_bytes: usize = input.values().map(Vec::len).sum();
    let copied_bytes: usize = copied.values().map(Vec::len).sum();
    assert_eq!(copied_bytes, in_bytes, "message bytes");
    assert!(copied == input, "every input message, byte for byte");
    let per_topic = |topic: &str| output.keys().filter(|(t, _, _)| t == topic).count();
    for topic in ["/pqs/region", "/pqs/belief", "/pqs/pose", "/pqs/accuracy"] {
        assert_eq!(per_topic(topic), 600, "{topic}: one per frame");
    }
    assert_eq!(per_topic("/pqs/map"), 1, "the map's markers once");
    let belief_markers = per_topic("/pqs/belief/markers");
    assert!(
        (1..=600).contains(&belief_markers),
        "belief markers: {belief_markers}, at most one per frame"
    );
}

/// A deterministic sequence of kill moments in `[0, span)`.
fn moments(span: Duration, count: usize) -> Vec<Duration> {
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    (0..count)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            span.mul_f64((x >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

#[test]
fn replay_killed_with_sigkill_leaves_no_output_or_a_complete_one() {
    let dir = temp_dir("sigkill");
    // 40 s of log: a replay long enough that most kills land while it writes (1.2 s in a
    // debug build; 100 s made this the slowest test of the suite).
    let log = simulate(&dir, "40", "42");
    let earlier_log = simulate(&dir, "10", "43");
    let out = dir.join("out.mcap");
    let args = |target: &Path| {
        vec![
            "replay".to_owned(),
            log.to_str().expect("path").to_owned(),
            "-o".to_owned(),
            target.to_str().expect("path").to_owned(),
        ]
    };
    // The complete outputs: of this log (what a finished run leaves), and of another log (the
    // "earlier file" a killed run must leave alone).
    let reference = dir.join("reference.mcap");
    let started = Instant::now();
    let o = Command::new(pqs_bin())
        .args(args(&reference))
        .output()
        .expect("run");
    let full = started.elapsed();
    assert!(o.status.success(), "{}", stderr(&o));
    let reference = std::fs::read(&reference).expect("reference");
    let earlier = dir.join("earlier.mcap");
    let o = pqs(&[
        "replay",
        earlier_log.to_str().expect("path"),
        "-o",
        earlier.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let earlier = std::fs::read(&earlier).expect("earlier");

    let (mut none, mut old, mut complete) = (0, 0, 0);
    for (i, at) in moments(full.mul_f64(1.2), 20).into_iter().enumerate() {
        let _ = std::fs::remove_file(&out);
        let with_earlier = i % 2 == 1;
        if with_earlier {
            std::fs::write(&out, &earlier).expect("earlier file");
        }
        let mut child = Command::new(pqs_bin())
            .args(args(&out))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(at);
        let _ = child.kill(); // SIGKILL; an error means it had already finished
        let status = child.wait().expect("wait");
        match std::fs::read(&out) {
            Err(_) => {
                assert!(!with_earlier, "kill {i} at {at:?} removed the earlier file");
                none += 1;
            }
            Ok(bytes) if bytes == reference => complete += 1,
            Ok(bytes) if with_earlier && bytes == earlier => old += 1,
            Ok(bytes) => panic!(
                "kill {i} at {at:?} ({status}) left a broken {} bytes (complete: {})",
                bytes.len(),
                reference.len()
            ),
        }
    }
    eprintln!(
        "20 kills within {:?}: {none} no output, {old} earlier file, {complete} complete",
        full.mul_f64(1.2)
    );
    assert!(none + old > 0, "some kills landed mid-run");
    // Only the asked-for name and the inputs remain: no stale temporaries pile up.
    let leftovers: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.len() <= 1, "stale temporaries: {leftovers:?}");
}
