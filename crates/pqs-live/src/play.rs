//! `pqs play LOG`: publishes a log's detections, odometry and camera info over DDS, as the
//! robot's drivers would, for a running `pqs live` (or any ROS 2 node).
//!
//! Three ways to pace it:
//! - [`Pace::Speed`]: at the log's own timing, `speed` times faster (0: as fast as possible);
//! - [`Pace::Lockstep`]: message by message, each odometry and camera info message acknowledged
//!   by its readers and each detection answered on the region topic before the next is sent,
//!   so the node sees exactly the log's order (what the end-to-end test compares with
//!   `pqs replay`); the regions received are written to a CSV;
//! - [`Pace::Bench`]: the log's detections over and over at a fixed rate, restamped with the
//!   time they are sent, and the regions and poses coming back timed: messages lost, latency
//!   from publish to region.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use futures::StreamExt;
use log::{info, warn};
use ros2_client::{Node, NodeName, NodeOptions, QosProfile, Subscription};
use rustdds::no_key::DataWriterCdr;
use rustdds::{DataWriterStatus, QosPolicies, StatusEvented, Topic};
use serde::Serialize;

use super::{
    LiveError, Network, context, latched_qos, message_type, now_ns, reliable_qos, subscribe,
    topic_name,
};
use pqs_log::{ChannelInfo, LogReader, LogRecord};
use pqs_ros::msgs::{
    CameraInfo, Detection2DArray, Odometry, PoseWithCovarianceStamped, StringMsg, Time,
};
use pqs_ros::topics::{
    CAMERA_INFO_TYPE, DETECTIONS_TYPE, ODOMETRY_TYPE, POSE_COV_TYPE, STRING_TYPE,
};
use pqs_ros::{decode, schema};

/// How fast to publish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pace {
    /// The log's timing sped up this many times; 0 publishes as fast as possible.
    Speed(f64),
    /// One message at a time, each acknowledged (detections: answered with a region).
    Lockstep,
    /// Detections only, restamped, at `rate_hz` for `duration_s` seconds.
    Bench {
        /// Messages per second.
        rate_hz: f64,
        /// Seconds of publishing.
        duration_s: f64,
    },
}

/// What to play and where.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayOptions {
    /// Domain and interfaces.
    pub network: Network,
    /// Node name of the player.
    pub node_name: String,
    /// Where the log's detections go.
    pub detections_topic: String,
    /// Where its odometry goes (`None`: not published).
    pub odometry_topic: Option<String>,
    /// Where its camera info goes (`None`: not published).
    pub camera_info_topic: Option<String>,
    /// The node's region topic (lockstep and bench listen to it).
    pub region_topic: String,
    /// The node's pose topic (the bench times it too).
    pub pose_topic: String,
    /// Pacing.
    pub pace: Pace,
    /// Seconds to wait for subscribers (and, in lockstep, for each answer).
    pub timeout_s: f64,
    /// Lockstep: write `frame,region` rows here.
    pub regions_csv: Option<PathBuf>,
    /// Robustness tests: first publish this many messages on the detection topic that do not
    /// decode (one byte each).
    pub malformed: u32,
    /// Robustness tests: publish each pair of detection messages in reverse order (not with
    /// lockstep).
    pub swap_pairs: bool,
}

/// What a play did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PlaySummary {
    /// Detection messages published.
    pub detections_sent: u64,
    /// Odometry and camera info messages published.
    pub other_sent: u64,
    /// Regions received back (lockstep and bench).
    pub regions_received: u64,
    /// Detections without a region back (bench: sent − received).
    pub lost: u64,
    /// Bench: publish → region latency percentiles, ms (regions matched to detections in
    /// order).
    pub region_latency_ms: Option<Percentiles>,
    /// Bench: publish → pose latency percentiles, ms (poses matched by their stamp).
    pub pose_latency_ms: Option<Percentiles>,
    /// Bench: the rate achieved, messages per second.
    pub sent_rate_hz: Option<f64>,
}

/// Latency percentiles.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    /// Percentiles of `values` (nearest rank); `None` when empty.
    pub fn of(values: &mut [f64]) -> Option<Percentiles> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| {
            let rank = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len());
            values[rank - 1]
        };
        Some(Percentiles {
            p50: at(0.50),
            p90: at(0.90),
            p99: at(0.99),
            max: at(1.0),
        })
    }
}

/// A reliable writer that can wait for its readers' acknowledgements.
struct Writer<M: Serialize> {
    writer: DataWriterCdr<M>,
    topic: String,
    /// Readers matched, from the writer's status events.
    matched: std::cell::Cell<i32>,
}

impl<M: Serialize + std::fmt::Debug> Writer<M> {
    fn new(
        node: &mut Node,
        publisher: &rustdds::Publisher,
        topic: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> Result<Writer<M>, LiveError> {
        let t: Topic = node
            .create_topic(&topic_name(topic)?, message_type(type_name), qos)
            .map_err(LiveError::dds)?;
        let writer = publisher
            .create_datawriter_no_key_cdr::<M>(&t, Some(QosPolicies::from(qos)))
            .map_err(LiveError::dds)?;
        Ok(Writer {
            writer,
            topic: topic.to_owned(),
            matched: std::cell::Cell::new(0),
        })
    }

    fn matched(&self) -> usize {
        while let Some(status) = self.writer.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                self.matched.set(current.count());
            }
        }
        usize::try_from(self.matched.get()).unwrap_or(0)
    }

    fn write(&self, m: M) -> Result<(), LiveError> {
        self.writer
            .write(m, None)
            .map_err(|e| LiveError::Dds(format!("{}: {e:?}", self.topic)))
    }

    /// Writes a state message (odometry, camera info); in lockstep, waits until the node
    /// has it before the next detection goes out.
    fn write_state(&self, m: M, lockstep: bool, timeout: Duration) -> Result<(), LiveError> {
        self.write(m)?;
        if lockstep {
            self.wait_acked(timeout)?;
            std::thread::sleep(LOCKSTEP_GRACE);
        }
        Ok(())
    }

    fn wait_acked(&self, timeout: Duration) -> Result<(), LiveError> {
        match self.writer.wait_for_acknowledgments(timeout) {
            Ok(true) => Ok(()),
            Ok(false) => Err(LiveError::Timeout(format!(
                "{}: not acknowledged within {:.1} s",
                self.topic,
                timeout.as_secs_f64()
            ))),
            Err(e) => Err(LiveError::Dds(format!("{}: {e:?}", self.topic))),
        }
    }
}

/// Lockstep: after a reader acknowledged an odometry or camera info message, time for the
/// node to see it before the next detection goes out. The acknowledgement alone was seen to
/// precede the sample's delivery to the node's reader under load (a detection overtook its
/// odometry in about one run of 20 with 6 sessions in parallel on 2 cores).
const LOCKSTEP_GRACE: Duration = Duration::from_millis(3);

/// Waits until `ready()` or `timeout`; false on timeout.
fn wait_until(timeout: Duration, mut ready: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while !ready() {
        if start.elapsed() >= timeout {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    true
}

/// Which of the log's channels to play, by type (ground-truth topics are never the detector).
fn role_of(topic: &str, schema_name: &str) -> Option<&'static str> {
    let short = schema::short_name(schema_name);
    [DETECTIONS_TYPE, ODOMETRY_TYPE, CAMERA_INFO_TYPE]
        .into_iter()
        .find(|t| schema::short_name(t) == short)
        .filter(|t| !(*t == DETECTIONS_TYPE && topic.starts_with("/pqs/ground_truth/")))
}

/// The channels a log plays: the first of each type [`role_of`] names, decided once per channel.
#[derive(Default)]
struct PlayedChannels {
    roles: std::collections::BTreeMap<u16, Option<&'static str>>,
    chosen: std::collections::BTreeMap<&'static str, u16>,
}

impl PlayedChannels {
    /// The message type `channel` is played as; `None` when it has none or another channel of
    /// its type came first.
    fn role(&mut self, channel: &ChannelInfo) -> Option<&'static str> {
        *self.roles.entry(channel.id).or_insert_with(|| {
            role_of(&channel.topic, &channel.schema_name)
                .filter(|r| *self.chosen.entry(r).or_insert(channel.id) == channel.id)
        })
    }
}

/// Sleeps until `due` after `start`: most of the way asleep, the last few hundred
/// microseconds spinning, as a 1 ms period needs better than the sleep's grain. Returns at
/// once when `due` has passed.
fn sleep_until(start: Instant, due: Duration) {
    loop {
        let now = start.elapsed();
        if now >= due {
            return;
        }
        let left = due - now;
        if left > Duration::from_micros(300) {
            std::thread::sleep(left - Duration::from_micros(200));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// The writers of what a log plays: detections always, odometry and camera info when they
/// are switched on (never in a benchmark).
struct Writers {
    det: Writer<Detection2DArray>,
    odom: Option<Writer<Odometry>>,
    info: Option<Writer<CameraInfo>>,
}

impl Writers {
    fn new(
        node: &mut Node,
        publisher: &rustdds::Publisher,
        options: &PlayOptions,
        qos: &QosProfile,
    ) -> Result<Writers, LiveError> {
        let bench = matches!(options.pace, Pace::Bench { .. });
        Ok(Writers {
            det: Writer::new(
                node,
                publisher,
                &options.detections_topic,
                DETECTIONS_TYPE,
                qos,
            )?,
            odom: match (&options.odometry_topic, bench) {
                (Some(t), false) => Some(Writer::new(node, publisher, t, ODOMETRY_TYPE, qos)?),
                _ => None,
            },
            info: match (&options.camera_info_topic, bench) {
                (Some(t), false) => Some(Writer::new(node, publisher, t, CAMERA_INFO_TYPE, qos)?),
                _ => None,
            },
        })
    }

    /// Waits for the node: a reader of the detections within `timeout` (an error without
    /// one), then briefly for the readers of the others (a warning without them).
    fn wait_for_readers(
        &self,
        options: &PlayOptions,
        timeout: Duration,
        stop: &AtomicBool,
    ) -> Result<(), LiveError> {
        info!(
            "waiting for a subscriber of {} (up to {:.0} s)",
            options.detections_topic,
            timeout.as_secs_f64()
        );
        if !wait_until(timeout, || {
            self.det.matched() > 0 || stop.load(Ordering::Relaxed)
        }) {
            return Err(LiveError::Timeout(format!(
                "no subscriber of {} appeared",
                options.detections_topic
            )));
        }
        // The node's other readers are found by the same discovery round, or soon after.
        let others_ready = || {
            self.odom.as_ref().is_none_or(|w| w.matched() > 0)
                && self.info.as_ref().is_none_or(|w| w.matched() > 0)
        };
        if !wait_until(Duration::from_secs(2), others_ready) {
            warn!("odometry or camera info has no subscriber: publishing it anyway");
        }
        Ok(())
    }
}

/// Publishes `options.malformed` messages on the detection topic that do not decode as
/// detections (one byte each), acknowledged.
fn publish_malformed(
    node: &mut Node,
    publisher: &rustdds::Publisher,
    options: &PlayOptions,
    qos: &QosProfile,
    timeout: Duration,
) -> Result<(), LiveError> {
    let junk = Writer::<u8>::new(
        node,
        publisher,
        &options.detections_topic,
        DETECTIONS_TYPE,
        qos,
    )?;
    if !wait_until(timeout, || junk.matched() > 0) {
        warn!("the malformed messages have no subscriber");
    }
    // This writer matches at once (its participant already knows the node's reader), but
    // the node learns of the writer only from the next discovery message, and a DDS
    // reader drops data from writers it has not discovered: give discovery a moment.
    // (In CI the node once logged 0 malformed messages of 3 written and acknowledged.)
    std::thread::sleep(Duration::from_millis(500));
    for i in 0..options.malformed {
        junk.write(i as u8)?;
    }
    junk.wait_acked(timeout)?;
    info!("published {} malformed messages", options.malformed);
    Ok(())
}

/// The CSV of the regions received in lockstep, with its header written.
fn regions_csv(
    options: &PlayOptions,
) -> Result<Option<std::io::BufWriter<std::fs::File>>, LiveError> {
    let Some(path) = &options.regions_csv else {
        return Ok(None);
    };
    let file = std::fs::File::create(path).map_err(|source| LiveError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "frame,region").map_err(|source| io_err(options, source))?;
    Ok(Some(w))
}

/// Plays a log's messages through the writers, paced as the options say.
struct Player<'a> {
    options: &'a PlayOptions,
    writers: &'a Writers,
    region_sub: Option<&'a Subscription<StringMsg>>,
    stop: &'a AtomicBool,
    timeout: Duration,
    csv: Option<std::io::BufWriter<std::fs::File>>,
    /// Swap each pair of detection messages (their order over DDS is not the log's).
    swap: bool,
    /// The first of a pair, held back when swapping.
    held: Option<Detection2DArray>,
    start: Instant,
    first_log_ns: Option<u64>,
}

impl Player<'_> {
    /// Sleeps until the log time `log_time` is due, at `Pace::Speed`.
    fn pace(&mut self, log_time: u64) {
        if let Pace::Speed(speed) = self.options.pace
            && speed > 0.0
        {
            let t0 = *self.first_log_ns.get_or_insert(log_time);
            let due = Duration::from_secs_f64(log_time.saturating_sub(t0) as f64 * 1e-9 / speed);
            sleep_until(self.start, due);
        }
    }

    /// Publishes one message of `role` (a message type) from `topic`.
    fn send(
        &mut self,
        role: &str,
        topic: &str,
        data: &[u8],
        summary: &mut PlaySummary,
    ) -> Result<(), LiveError> {
        let lockstep = self.options.pace == Pace::Lockstep;
        let w = self.writers;
        if role == DETECTIONS_TYPE {
            let Ok(m) = decode::<Detection2DArray>(data) else {
                warn!("{topic}: a detection message does not decode; skipped");
                return Ok(());
            };
            if self.swap && self.held.is_none() {
                self.held = Some(m);
                return Ok(());
            }
            w.det.write(m)?;
            summary.detections_sent += 1;
            if let Some(h) = self.held.take() {
                w.det.write(h)?;
                summary.detections_sent += 1;
            }
            if lockstep && let Some(sub) = self.region_sub {
                let region = take_one(sub, self.timeout, self.stop).ok_or_else(|| {
                    LiveError::Timeout(format!(
                        "no region for detection message {} within {:.1} s",
                        summary.detections_sent,
                        self.timeout.as_secs_f64()
                    ))
                })?;
                summary.regions_received += 1;
                if let Some(csv) = self.csv.as_mut() {
                    writeln!(csv, "{},{}", summary.detections_sent - 1, region.data)
                        .map_err(|source| io_err(self.options, source))?;
                }
            }
        } else if role == ODOMETRY_TYPE {
            if let (Some(o), Ok(m)) = (&w.odom, decode::<Odometry>(data)) {
                o.write_state(m, lockstep, self.timeout)?;
                summary.other_sent += 1;
            }
        } else if let (Some(i), Ok(m)) = (&w.info, decode::<CameraInfo>(data)) {
            i.write_state(m, lockstep, self.timeout)?;
            summary.other_sent += 1;
        }
        Ok(())
    }

    /// Plays the log to its end (or until `stop`); the first channel of each type is played.
    fn play_log<R: std::io::Read>(
        &mut self,
        log: R,
        summary: &mut PlaySummary,
    ) -> Result<(), LiveError> {
        let mut reader = LogReader::new(log);
        let mut played = PlayedChannels::default();
        let mut fault: Option<LiveError> = None;
        let walked = reader.visit(|record, _| {
            if self.stop.load(Ordering::Relaxed) {
                return false;
            }
            let LogRecord::Message {
                channel,
                log_time,
                data,
                ..
            } = record
            else {
                return true;
            };
            let Some(role) = played.role(&channel) else {
                return true;
            };
            self.pace(log_time);
            match self.send(role, &channel.topic, data, summary) {
                Ok(()) => true,
                Err(e) => {
                    fault = Some(e);
                    false
                }
            }
        });
        if let Some(e) = fault {
            return Err(e);
        }
        walked.map_err(LiveError::Log)?;
        if let Some(csv) = self.csv.as_mut() {
            csv.flush().map_err(|source| io_err(self.options, source))?;
        }
        Ok(())
    }
}

/// Plays `log` (an MCAP file's bytes, streamed) as `options` say. `stop` ends it early.
pub fn play<R: std::io::Read>(
    log: R,
    options: &PlayOptions,
    stop: &AtomicBool,
) -> Result<PlaySummary, LiveError> {
    let ctx = context(options.network)?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", &options.node_name).map_err(|e| LiveError::Name {
                name: options.node_name.clone(),
                why: format!("{e:?}"),
            })?,
            NodeOptions::new(),
        )
        .map_err(LiveError::dds)?;
    let qos = reliable_qos(1000);
    let publisher = ctx
        .domain_participant()
        .create_publisher(&QosPolicies::from(&qos))
        .map_err(LiveError::dds)?;
    let writers = Writers::new(&mut node, &publisher, options, &qos)?;
    let bench = matches!(options.pace, Pace::Bench { .. });
    let listen = !matches!(options.pace, Pace::Speed(_));
    let region_sub: Option<Subscription<StringMsg>> = if listen {
        let q = QosProfile {
            history: ros2_client::qos::History::KeepLast { depth: 100_000 },
            ..latched_qos()
        };
        Some(subscribe(&mut node, &options.region_topic, STRING_TYPE, q)?)
    } else {
        None
    };
    let pose_sub: Option<Subscription<PoseWithCovarianceStamped>> = if bench {
        Some(subscribe(
            &mut node,
            &options.pose_topic,
            POSE_COV_TYPE,
            reliable_qos(100_000),
        )?)
    } else {
        None
    };

    let timeout = Duration::from_secs_f64(options.timeout_s.max(0.1));
    writers.wait_for_readers(options, timeout, stop)?;
    if options.malformed > 0 {
        publish_malformed(&mut node, &publisher, options, &qos, timeout)?;
    }

    let mut summary = PlaySummary::default();
    if let Pace::Bench {
        rate_hz,
        duration_s,
    } = options.pace
    {
        let dets = detections_of(log)?;
        bench_run(
            &writers.det,
            region_sub,
            pose_sub,
            &dets,
            rate_hz,
            duration_s,
            stop,
            &mut summary,
        )?;
        return Ok(summary);
    }

    let mut player = Player {
        options,
        writers: &writers,
        region_sub: region_sub.as_ref(),
        stop,
        timeout,
        csv: regions_csv(options)?,
        swap: options.swap_pairs && options.pace != Pace::Lockstep,
        held: None,
        start: Instant::now(),
        first_log_ns: None,
    };
    player.play_log(log, &mut summary)?;
    // Let the readers have everything before the writers go.
    writers.det.wait_acked(timeout)?;
    info!(
        "played {} detection and {} other messages",
        summary.detections_sent, summary.other_sent
    );
    Ok(summary)
}

fn io_err(options: &PlayOptions, source: std::io::Error) -> LiveError {
    LiveError::Io {
        path: options
            .regions_csv
            .as_ref()
            .map_or(String::new(), |p| p.display().to_string()),
        source,
    }
}

/// The next message of `sub`, waiting up to `timeout`.
fn take_one<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    timeout: Duration,
    stop: &AtomicBool,
) -> Option<M> {
    let start = Instant::now();
    loop {
        match sub.take() {
            Ok(Some((m, _))) => return Some(m),
            Ok(None) => {}
            Err(e) => warn!("reading: {e:?}"),
        }
        if start.elapsed() >= timeout || stop.load(Ordering::Relaxed) {
            return None;
        }
        std::thread::sleep(Duration::from_micros(50));
    }
}

/// Every detection message of a log, in order.
fn detections_of<R: std::io::Read>(log: R) -> Result<Vec<Detection2DArray>, LiveError> {
    let mut reader = LogReader::new(log);
    let mut out = Vec::new();
    let mut played = PlayedChannels::default();
    reader
        .visit(|record, _| {
            if let LogRecord::Message { channel, data, .. } = record
                && played.role(&channel) == Some(DETECTIONS_TYPE)
                && let Ok(m) = decode::<Detection2DArray>(data)
            {
                out.push(m);
            }
            true
        })
        .map_err(LiveError::Log)?;
    if out.is_empty() {
        return Err(LiveError::Dds("the log has no detection messages".into()));
    }
    Ok(out)
}

/// The benchmark: `dets` cycled at `rate_hz`, restamped; regions and poses timed on a
/// second thread.
#[allow(clippy::too_many_arguments)]
fn bench_run(
    det: &Writer<Detection2DArray>,
    region_sub: Option<Subscription<StringMsg>>,
    pose_sub: Option<Subscription<PoseWithCovarianceStamped>>,
    dets: &[Detection2DArray],
    rate_hz: f64,
    duration_s: f64,
    stop: &AtomicBool,
    summary: &mut PlaySummary,
) -> Result<(), LiveError> {
    let n = (rate_hz * duration_s).round().max(0.0) as usize;
    let period = Duration::from_secs_f64(1.0 / rate_hz.max(1e-3));
    let done = Arc::new(AtomicBool::new(false));
    let done_rx = done.clone();
    // (receive time ns, is_pose, pose stamp ns)
    let receiver = std::thread::spawn(move || {
        let mut got: Vec<(u64, bool, u64)> = Vec::with_capacity(n * 2 + 16);
        let region_sub = region_sub;
        let pose_sub = pose_sub;
        futures::executor::block_on(async {
            let mut regions = match &region_sub {
                Some(s) => s.async_stream().boxed_local(),
                None => futures::stream::pending().boxed_local(),
            }
            .fuse();
            let mut poses = match &pose_sub {
                Some(s) => s.async_stream().boxed_local(),
                None => futures::stream::pending().boxed_local(),
            }
            .fuse();
            // Ticks so the loop sees `done` when no message comes.
            let (tick_tx, mut ticks) = futures::channel::mpsc::unbounded::<()>();
            let done_tick = done_rx.clone();
            let ticker = std::thread::spawn(move || {
                while !done_tick.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(50));
                    if tick_tx.unbounded_send(()).is_err() {
                        break;
                    }
                }
            });
            while !done_rx.load(Ordering::Relaxed) {
                futures::select_biased! {
                    r = regions.next() => if let Some(Ok(_)) = r { got.push((now_ns(), false, 0)); },
                    p = poses.next() => if let Some(Ok((m, _))) = p {
                        got.push((now_ns(), true, m.header.stamp.to_nanos()));
                    },
                    _ = ticks.next() => {},
                }
            }
            drop(ticks);
            let _ = ticker.join();
        });
        got
    });

    let mut sent: Vec<u64> = Vec::with_capacity(n);
    let start = Instant::now();
    for i in 0..n {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        sleep_until(start, period.mul_f64(i as f64));
        let mut m = dets[i % dets.len()].clone();
        let t = now_ns();
        m.header.stamp = Time::from_nanos(t);
        det.write(m)?;
        sent.push(t);
    }
    let elapsed = start.elapsed().as_secs_f64();
    let _ = det.wait_acked(Duration::from_secs(5));
    // Stragglers.
    std::thread::sleep(Duration::from_millis(500));
    done.store(true, Ordering::Relaxed);
    let got = receiver
        .join()
        .map_err(|_| LiveError::Dds("the receiving thread panicked".into()))?;

    summary.detections_sent = sent.len() as u64;
    summary.sent_rate_hz = Some(sent.len() as f64 / elapsed.max(1e-9));
    let region_times: Vec<u64> = got.iter().filter(|g| !g.1).map(|g| g.0).collect();
    summary.regions_received = region_times.len() as u64;
    summary.lost = summary
        .detections_sent
        .saturating_sub(summary.regions_received);
    let mut region_ms: Vec<f64> = region_times
        .iter()
        .zip(&sent)
        .map(|(r, s)| r.saturating_sub(*s) as f64 * 1e-6)
        .collect();
    summary.region_latency_ms = Percentiles::of(&mut region_ms);
    let sent_set: std::collections::HashSet<u64> = sent.iter().copied().collect();
    let mut pose_ms: Vec<f64> = got
        .iter()
        .filter(|g| g.1 && sent_set.contains(&g.2))
        .map(|g| g.0.saturating_sub(g.2) as f64 * 1e-6)
        .collect();
    summary.pose_latency_ms = Percentiles::of(&mut pose_ms);
    Ok(())
}
