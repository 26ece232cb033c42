//! Odometry: poses in, the distance and heading change between frames out.

/// A jump longer than this between two odometry poses (an odometry reset, a new run) is not
/// motion, m.
const MAX_STEP_M: f64 = 2.0;

/// How far odometry is extrapolated past its last pose to a frame's time, s.
const MAX_AHEAD_S: f64 = 0.2;

/// The odometry integrated so far: distance and heading change along the path, and the
/// rates of the last step for frames between poses.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Odometer {
    /// Distance travelled up to the last pose, m.
    total: f64,
    /// The last pose: time (ns), x, y (m).
    last_pose: Option<(u64, f64, f64)>,
    /// Speed between the last two poses, m/s.
    speed: f64,
    /// Heading change up to the last pose, rad.
    turn_total: f64,
    /// The last heading, rad.
    last_yaw: Option<f64>,
    /// Turn rate between the last two poses, rad/s.
    turn_rate: f64,
    /// Distance and heading change at the last frame.
    at_last_frame: (f64, f64),
}

impl Odometer {
    /// Takes the pose `(x, y)` m, `yaw` rad at `time_ns`; false (and nothing changes) when
    /// the position is not finite. A non-finite yaw counts the distance but not the turn.
    #[must_use]
    pub fn on_pose(&mut self, time_ns: u64, x: f64, y: f64, yaw: f64) -> bool {
        if !(x.is_finite() && y.is_finite()) {
            return false;
        }
        if let Some((t0, x0, y0)) = self.last_pose {
            let ds = ((x - x0).powi(2) + (y - y0).powi(2)).sqrt();
            let dt = time_ns.saturating_sub(t0) as f64 * 1e-9;
            let dyaw = self
                .last_yaw
                .map_or(0.0, |y0| roc_core::angle::wrap(yaw - y0));
            if ds < MAX_STEP_M && dyaw.is_finite() {
                self.total += ds;
                self.turn_total += dyaw;
                self.speed = if dt > 0.0 { ds / dt } else { 0.0 };
                self.turn_rate = if dt > 0.0 { dyaw / dt } else { 0.0 };
            }
        }
        self.last_pose = Some((time_ns, x, y));
        self.last_yaw = yaw.is_finite().then_some(yaw);
        true
    }

    /// Distance and heading change at `time_ns`, extrapolated from the last pose at its speed
    /// and turn rate (for at most 0.2 s); `None` before the first pose.
    pub fn at(&self, time_ns: u64) -> Option<(f64, f64)> {
        let (t0, _, _) = self.last_pose?;
        let ahead = (time_ns.saturating_sub(t0) as f64 * 1e-9).min(MAX_AHEAD_S);
        Some((
            self.total + self.speed * ahead,
            self.turn_total + self.turn_rate * ahead,
        ))
    }

    /// A frame at `time_ns`: the motion `(distance m ≥ 0, turn rad)` since the last frame when
    /// `continues` (the frame follows one of the same run) and odometry is known; the frame
    /// becomes the last one either way.
    pub fn frame_motion(&mut self, time_ns: u64, continues: bool) -> Option<(f64, f64)> {
        let now = self.at(time_ns);
        let motion = now.filter(|_| continues).map(|(d, t)| {
            (
                (d - self.at_last_frame.0).max(0.0),
                t - self.at_last_frame.1,
            )
        });
        if let Some(now) = now {
            self.at_last_frame = now;
        }
        motion
    }
}

#[cfg(test)]
mod tests {
    use super::Odometer;

    #[test]
    fn motion_between_frames_is_the_path_travelled() {
        let mut o = Odometer::default();
        assert_eq!(o.frame_motion(0, false), None);
        for (i, x) in [0.0, 0.1, 0.2, 0.3].into_iter().enumerate() {
            assert!(o.on_pose(i as u64 * 100_000_000, x, 0.0, 0.0));
        }
        let (d, turn) = o.frame_motion(300_000_000, true).expect("odometry known");
        assert!((d - 0.3).abs() < 1e-12, "{d}");
        assert_eq!(turn, 0.0);
        // Extrapolated at 1 m/s for 0.05 s past the last pose.
        let (d, _) = o.frame_motion(350_000_000, true).expect("odometry known");
        assert!((d - 0.05).abs() < 1e-9, "{d}");
    }

    #[test]
    fn a_jump_is_not_motion_and_a_nan_position_is_refused() {
        let mut o = Odometer::default();
        assert!(o.on_pose(0, 0.0, 0.0, 0.0));
        let _ = o.frame_motion(0, false);
        assert!(o.on_pose(100_000_000, 5.0, 0.0, 0.0));
        assert!(!o.on_pose(200_000_000, f64::NAN, 0.0, 0.0));
        assert_eq!(o.frame_motion(100_000_000, true), Some((0.0, 0.0)));
    }
}
