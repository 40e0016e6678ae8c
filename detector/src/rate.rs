//! Windows in seconds: the paper's L, H and K (and NEXT's history) are sample counts chosen at
//! its arms' rates (§Experiments: "windows use consecutive samples at typical intervals of 32 ms
//! on ARX and 20 ms on G1"). At another rate the same counts span other times, so a model's
//! defaults are kept in seconds and turned into samples at the recordings' rate, and a model
//! refuses data sampled at another rate than its own.

use std::path::Path;

use crate::method::RobotKind;
use crate::{Error, Result};

/// How far a recording's sample period may lie from its model's before it is refused: the
/// nominal period of a log does not move with its jitter, while 10 % changes every window's
/// length in seconds by a tenth.
pub const RATE_TOLERANCE: f64 = 0.1;

/// A model's windows in seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowTimes {
    /// L · Δt: the history the predictor reads, s.
    pub history_secs: f64,
    /// H · Δt: how far ahead it predicts, s.
    pub horizon_secs: f64,
    /// K · Δt: how long the score must stay at or above γ to confirm a contact, s.
    pub confirm_secs: f64,
    /// NEXT's history, s.
    pub next_history_secs: f64,
}

/// The paper's arms' periods, s.
const ARX_PERIOD_SECS: f64 = 0.032;
const G1_PERIOD_SECS: f64 = 0.020;

impl WindowTimes {
    /// The windows of `kind`: the paper's sample counts at its typical period for the ARX L5
    /// and the G1 arm (L = 20, H = K = 3; NEXT 50 samples on the ARX, 25 on the G1). An arm
    /// the paper does not know gets round values between the two (L 0.5 s, H = K 0.08 s, NEXT
    /// 1 s): an assumption, said so by [`WindowSamples::source`].
    pub fn of(kind: RobotKind) -> Self {
        match kind {
            RobotKind::Arx => Self::paper(ARX_PERIOD_SECS, 50),
            RobotKind::G1 => Self::paper(G1_PERIOD_SECS, 25),
            RobotKind::Other => Self {
                history_secs: 0.5,
                horizon_secs: 0.08,
                confirm_secs: 0.08,
                next_history_secs: 1.0,
            },
        }
    }

    fn paper(period: f64, next_history: usize) -> Self {
        Self {
            history_secs: 20.0 * period,
            horizon_secs: 3.0 * period,
            confirm_secs: 3.0 * period,
            next_history_secs: next_history as f64 * period,
        }
    }

    /// The sample counts at `period_secs` (each at least 1), with where they came from.
    pub fn at(&self, kind: RobotKind, period_secs: f64) -> WindowSamples {
        let n = |secs: f64| ((secs / period_secs).round() as usize).max(1);
        let source = match kind {
            RobotKind::Arx => "the ARX L5's windows in seconds (the paper's)",
            RobotKind::G1 => "the G1 arm's windows in seconds (the paper's)",
            RobotKind::Other => {
                "windows derived from the recordings' rate for an arm copre does not know \
                 (assumed: L 0.5 s, H and K 0.08 s, NEXT's history 1 s, between the paper's two \
                 arms)"
            }
        };
        WindowSamples {
            history: n(self.history_secs),
            horizon: n(self.horizon_secs),
            confirm: n(self.confirm_secs),
            next_history: n(self.next_history_secs),
            period_secs,
            source,
        }
    }
}

/// A model's windows in samples at one rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowSamples {
    /// L.
    pub history: usize,
    /// H.
    pub horizon: usize,
    /// K.
    pub confirm: usize,
    /// NEXT's history.
    pub next_history: usize,
    /// The sample period they were derived at, s.
    pub period_secs: f64,
    /// Where the seconds came from, in words.
    pub source: &'static str,
}

impl WindowSamples {
    /// L, H and K in both units, for a summary line.
    pub fn describe(&self) -> String {
        let s = |n: usize| n as f64 * self.period_secs;
        format!(
            "L = {} samples ({:.3} s), H = {} ({:.3} s), K = {} ({:.3} s) at {:.1} Hz",
            self.history,
            s(self.history),
            self.horizon,
            s(self.horizon),
            self.confirm,
            s(self.confirm),
            1.0 / self.period_secs
        )
    }
}

/// Refuses data at `path` sampled every `data_period_secs` for a model trained at
/// `model_period_secs`.
///
/// # Errors
/// [`Error::Data`] naming the file and both rates.
pub fn check_rate(path: &Path, data_period_secs: f64, model_period_secs: f64) -> Result<()> {
    let ratio = data_period_secs / model_period_secs;
    if ratio.is_finite() && (ratio - 1.0).abs() <= RATE_TOLERANCE {
        return Ok(());
    }
    Err(Error::Data {
        path: path.to_path_buf(),
        message: format!(
            "sampled at {:.2} Hz (period {:.2} ms), but the model was trained at {:.2} Hz \
             (period {:.2} ms); its windows would span other times. Train a model on recordings \
             at this rate, or resample them to the model's",
            1.0 / data_period_secs,
            data_period_secs * 1e3,
            1.0 / model_period_secs,
            model_period_secs * 1e3
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_arms_get_the_paper_samples_at_their_own_rates() {
        let arx = WindowTimes::of(RobotKind::Arx).at(RobotKind::Arx, 0.032);
        assert_eq!(
            (arx.history, arx.horizon, arx.confirm, arx.next_history),
            (20, 3, 3, 50)
        );
        let g1 = WindowTimes::of(RobotKind::G1).at(RobotKind::G1, 0.020);
        assert_eq!(
            (g1.history, g1.horizon, g1.confirm, g1.next_history),
            (20, 3, 3, 25)
        );
        // A real ARX log's 31 Hz (32.26 ms) keeps the same counts.
        let real = WindowTimes::of(RobotKind::Arx).at(RobotKind::Arx, 1.0 / 31.0);
        assert_eq!((real.history, real.horizon, real.confirm), (20, 3, 3));
    }

    #[test]
    fn the_same_arm_at_100_hz_keeps_its_windows_in_seconds() {
        let t = WindowTimes::of(RobotKind::Arx);
        let slow = t.at(RobotKind::Arx, 0.032);
        let fast = t.at(RobotKind::Arx, 0.010);
        assert_eq!(
            (fast.history, fast.horizon, fast.confirm, fast.next_history),
            (64, 10, 10, 160)
        );
        let secs = |w: &WindowSamples, n: usize| n as f64 * w.period_secs;
        for (a, b) in [
            (secs(&slow, slow.history), secs(&fast, fast.history)),
            (secs(&slow, slow.horizon), secs(&fast, fast.horizon)),
            (secs(&slow, slow.confirm), secs(&fast, fast.confirm)),
        ] {
            // Within half a sample of the faster rate.
            assert!((a - b).abs() <= 0.005 + 1e-12, "{a} s against {b} s");
        }
    }

    #[test]
    fn an_unknown_arm_gets_rate_derived_windows_and_says_so() {
        let w = WindowTimes::of(RobotKind::Other).at(RobotKind::Other, 0.01);
        assert_eq!((w.history, w.horizon, w.confirm), (50, 8, 8));
        assert!(w.source.contains("does not know"), "{}", w.source);
        assert!(w.describe().contains("0.500 s"), "{}", w.describe());
    }

    #[test]
    fn data_at_another_rate_is_refused_naming_both() {
        let p = Path::new("log.mcap");
        check_rate(p, 0.0322, 0.032).unwrap();
        let e = check_rate(p, 0.01, 0.032).unwrap_err().to_string();
        assert!(
            e.contains("log.mcap") && e.contains("100.00 Hz") && e.contains("31.25 Hz"),
            "{e}"
        );
        assert!(check_rate(p, f64::NAN, 0.032).is_err());
    }
}
