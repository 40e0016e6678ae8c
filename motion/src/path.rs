//! Cartesian paths of the tool (the arm's tip frame, base frame coordinates).
//!
//! A [`CartesianPath`] is a sequence of segments from pose to pose, each with a time scaling:
//! minimum jerk (`10τ³ − 15τ⁴ + 6τ⁵`, rest to rest) for free moves, or a trapezoid (constant
//! speed between short acceleration ramps) for the push. Orientation is interpolated by slerp,
//! so the angular velocity is about a fixed world axis within a segment. Named marks (push start,
//! push end) label instants for the ground truth.

use copre_robot::math::{Isometry3, Vector3};
use nalgebra::Translation3;

/// How a segment moves along its way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeScaling {
    /// Minimum jerk, at rest at both ends.
    MinJerk,
    /// Constant speed, reached and left with constant acceleration over `ramp_secs` each.
    Trapezoid {
        /// Duration of each ramp, s.
        ramp_secs: f64,
    },
}

impl TimeScaling {
    /// Progress `s ∈ [0, 1]` and its rate `ds/dt` (1/s) at `t_secs` of a segment of `span_secs`.
    pub fn progress(&self, t_secs: f64, span_secs: f64) -> (f64, f64) {
        if span_secs <= 0.0 {
            return (1.0, 0.0);
        }
        let t = t_secs.clamp(0.0, span_secs);
        match *self {
            Self::MinJerk => {
                let u = t / span_secs;
                let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / span_secs;
                (s, ds)
            }
            Self::Trapezoid { ramp_secs } => {
                let r = ramp_secs.clamp(0.0, span_secs / 2.0);
                let v = 1.0 / (span_secs - r);
                if r > 0.0 && t < r {
                    (0.5 * v * t * t / r, v * t / r)
                } else if r > 0.0 && t > span_secs - r {
                    let d = span_secs - t;
                    (1.0 - 0.5 * v * d * d / r, v * d / r)
                } else {
                    (v * (t - 0.5 * r), v)
                }
            }
        }
    }
}

/// One segment of a path.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Start time, s.
    pub t0_secs: f64,
    /// End time, s.
    pub t1_secs: f64,
    /// Pose at the start.
    pub from: Isometry3,
    /// Pose at the end.
    pub to: Isometry3,
    /// Time scaling.
    pub scaling: TimeScaling,
}

/// A path of the tool through time.
#[derive(Clone, Debug, PartialEq)]
pub struct CartesianPath {
    start: Isometry3,
    segments: Vec<Segment>,
    marks: Vec<(String, f64)>,
}

impl CartesianPath {
    /// A path that starts (and, until segments are added, stays) at `start`.
    pub fn new(start: Isometry3) -> Self {
        Self {
            start,
            segments: Vec::new(),
            marks: Vec::new(),
        }
    }

    /// The start pose.
    pub fn start(&self) -> &Isometry3 {
        &self.start
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Total duration, s.
    pub fn duration_secs(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.t1_secs)
    }

    /// The pose at the end.
    pub fn end_pose(&self) -> Isometry3 {
        self.segments.last().map_or(self.start, |s| s.to)
    }

    /// Stays at the end pose for `secs`.
    pub fn hold(&mut self, secs: f64) -> &mut Self {
        let p = self.end_pose();
        self.move_to(p, secs, TimeScaling::MinJerk)
    }

    /// Moves from the end pose to `to` in `secs` with `scaling`.
    pub fn move_to(&mut self, to: Isometry3, secs: f64, scaling: TimeScaling) -> &mut Self {
        let t0 = self.duration_secs();
        let from = self.end_pose();
        self.segments.push(Segment {
            t0_secs: t0,
            t1_secs: t0 + secs.max(0.0),
            from,
            to,
            scaling,
        });
        self
    }

    /// Moves in a straight line to `to` at `speed_m_s` between ramps of `ramp_secs`.
    pub fn move_at_speed(&mut self, to: Isometry3, speed_m_s: f64, ramp_secs: f64) -> &mut Self {
        let d = (to.translation.vector - self.end_pose().translation.vector).norm();
        let secs = d / speed_m_s.max(1e-9) + ramp_secs;
        self.move_to(to, secs, TimeScaling::Trapezoid { ramp_secs })
    }

    /// Names the current end time `name`.
    pub fn mark(&mut self, name: &str) -> &mut Self {
        let t = self.duration_secs();
        self.marks.push((name.to_string(), t));
        self
    }

    /// The time of the mark `name`, s.
    pub fn mark_secs(&self, name: &str) -> Option<f64> {
        self.marks.iter().find(|(n, _)| n == name).map(|(_, t)| *t)
    }

    /// All marks in order.
    pub fn marks(&self) -> &[(String, f64)] {
        &self.marks
    }

    fn segment_at(&self, t_secs: f64) -> Option<&Segment> {
        if self.segments.is_empty() {
            return None;
        }
        let i = self.segments.partition_point(|s| s.t1_secs < t_secs);
        self.segments.get(i.min(self.segments.len() - 1))
    }

    /// The pose at `t_secs` (the start before 0, the end after the last segment).
    pub fn pose_at(&self, t_secs: f64) -> Isometry3 {
        let Some(seg) = self.segment_at(t_secs) else {
            return self.start;
        };
        let (s, _) = seg
            .scaling
            .progress(t_secs - seg.t0_secs, seg.t1_secs - seg.t0_secs);
        let p = seg
            .from
            .translation
            .vector
            .lerp(&seg.to.translation.vector, s);
        let r = seg.from.rotation.slerp(&seg.to.rotation, s);
        Isometry3::from_parts(Translation3::from(p), r)
    }

    /// Linear (m/s) and angular (rad/s) velocity of the tool at `t_secs`, base frame.
    pub fn velocity_at(&self, t_secs: f64) -> (Vector3, Vector3) {
        let Some(seg) = self.segment_at(t_secs) else {
            return (Vector3::zeros(), Vector3::zeros());
        };
        if t_secs < seg.t0_secs || t_secs > seg.t1_secs {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let (_, ds) = seg
            .scaling
            .progress(t_secs - seg.t0_secs, seg.t1_secs - seg.t0_secs);
        let dp = seg.to.translation.vector - seg.from.translation.vector;
        let dr = (seg.to.rotation * seg.from.rotation.inverse()).scaled_axis();
        (dp * ds, dr * ds)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalings_start_and_end_at_rest_or_at_speed() {
        let (s, ds) = TimeScaling::MinJerk.progress(0.0, 2.0);
        assert_eq!((s, ds), (0.0, 0.0));
        let (s, ds) = TimeScaling::MinJerk.progress(2.0, 2.0);
        assert!((s - 1.0).abs() < 1e-12 && ds.abs() < 1e-12);
        let (s, ds) = TimeScaling::MinJerk.progress(1.0, 2.0);
        assert!((s - 0.5).abs() < 1e-12 && (ds - 0.9375).abs() < 1e-12);
        let tr = TimeScaling::Trapezoid { ramp_secs: 0.2 };
        // 1 m in 2.2 s with 0.2 s ramps: cruise speed 1/2.0.
        let (_, ds) = tr.progress(1.0, 2.2);
        assert!((ds - 0.5).abs() < 1e-12);
        assert!((tr.progress(2.2, 2.2).0 - 1.0).abs() < 1e-12);
        // Progress is the integral of its rate.
        let mut s = 0.0;
        let dt = 1e-4;
        for k in 0..22000 {
            s += tr.progress((k as f64 + 0.5) * dt, 2.2).1 * dt;
        }
        assert!((s - 1.0).abs() < 1e-6, "{s}");
    }

    #[test]
    fn path_velocity_is_the_derivative_of_its_pose() {
        let a = Isometry3::new(Vector3::new(0.2, 0.0, 0.1), Vector3::new(0.0, 0.3, 0.0));
        let b = Isometry3::new(Vector3::new(0.3, 0.1, 0.15), Vector3::new(0.2, 0.1, -0.1));
        let mut path = CartesianPath::new(a);
        path.hold(0.5)
            .move_to(b, 1.5, TimeScaling::MinJerk)
            .mark("there")
            .move_at_speed(a, 0.05, 0.15);
        assert!((path.mark_secs("there").unwrap() - 2.0).abs() < 1e-12);
        for &t in &[0.2, 0.9, 1.4, 2.5, 3.1] {
            let h = 1e-5;
            let p1 = path.pose_at(t + h);
            let p0 = path.pose_at(t - h);
            let v_num = (p1.translation.vector - p0.translation.vector) / (2.0 * h);
            let w_num = (p1.rotation * p0.rotation.inverse()).scaled_axis() / (2.0 * h);
            let (v, w) = path.velocity_at(t);
            assert!((v - v_num).norm() < 1e-6, "t {t}: {v} vs {v_num}");
            assert!((w - w_num).norm() < 1e-5, "t {t}: {w} vs {w_num}");
        }
        // Before the start and after the end the path rests at its ends.
        for t in [-1.0, 100.0] {
            let p = path.pose_at(t);
            assert!((p.translation.vector - a.translation.vector).norm() < 1e-12);
            assert!(p.rotation.angle_to(&a.rotation) < 1e-9);
            assert_eq!(path.velocity_at(t), (Vector3::zeros(), Vector3::zeros()));
        }
    }
}
