//! Temporal filtering of the contact evidence: the ablation "instantaneous vs fast/slow" (paper,
//! Fig. ablation (g) and §Ablation Study, "Prediction design").
//!
//! The paper's detector scores each sample on its own (instantaneous: `s_t = ‖v_t‖` of the score
//! vector `v_t`, which is the fitted force f̂_t for the Jacobian scores). The two filtered
//! variants of the ablation, causal and first-order:
//!
//! - **fast transient**: subtract an exponentially smoothed reference (τ = 0.35 s) from the
//!   vector, smooth the squared deviation over 0.1 s, take its square root:
//!   `r_t = EMA_0.35(v)_t`, `e_t = EMA_0.1(‖v − r‖²)_t`, `s_t = √e_t`;
//! - **slow sustained**: smooth the vector over 0.3 s before its norm: `s_t = ‖EMA_0.3(v)_t‖`.
//!
//! Both are divided by their 99th percentile on contact-free training data ([`fit_scale`]), so
//! the filtered evidence is dimensionless; the instantaneous score is left as it is (scale 1).
//! Calibration then sets γ on the normalised evidence as on any score.
//!
//! Each EMA is the exact discretisation of `τ ẏ = x − y` for a sample held over the step:
//! `y ← y + (1 − e^(−Δt/τ)) (x − y)`, with Δt taken from the sample timestamps, so irregular
//! sample periods (ARX: 32 ± 3 ms) are handled and the time constants are in seconds, not
//! samples. A filter starts at its first sample (`r` = `v`, the vector EMA = `v`, `e` = 0), so a
//! stream opens without a start-up transient. Nothing here looks ahead: the output at t uses
//! samples up to t only.
//!
//! This module is pure signal processing on score vectors; it knows nothing of predictors or
//! the streaming detector, which feeds it.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The fast variant's reference time constant, s (paper: 0.35 s).
pub const FAST_REFERENCE_TAU_SECS: f64 = 0.35;
/// The fast variant's deviation-smoothing time constant, s (paper: 0.1 s).
pub const FAST_DEVIATION_TAU_SECS: f64 = 0.1;
/// The slow variant's time constant, s (paper: 0.3 s).
pub const SLOW_TAU_SECS: f64 = 0.3;
/// The percentile of contact-free training evidence that normalises a filtered variant (99).
pub const NORMALIZATION_PERCENTILE: f64 = 99.0;

/// How per-sample score vectors become the scalar evidence. Serialised with a `kind` tag:
/// `{"kind": "instantaneous"}`, `{"kind": "fast", "reference_tau_secs": 0.35,
/// "deviation_tau_secs": 0.1}`, `{"kind": "slow", "tau_secs": 0.3}`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TemporalFilter {
    /// `s_t = ‖v_t‖`, the paper's default.
    #[default]
    Instantaneous,
    /// Fast transient evidence: `√EMA_dev(‖v − EMA_ref(v)‖²)`.
    Fast {
        /// Time constant of the reference, s.
        reference_tau_secs: f64,
        /// Time constant of the squared-deviation smoothing, s.
        deviation_tau_secs: f64,
    },
    /// Slow sustained evidence: `‖EMA(v)‖`.
    Slow {
        /// Time constant of the vector smoothing, s.
        tau_secs: f64,
    },
}

impl TemporalFilter {
    /// The paper's fast variant (0.35 s reference, 0.1 s deviation smoothing).
    pub fn paper_fast() -> Self {
        Self::Fast {
            reference_tau_secs: FAST_REFERENCE_TAU_SECS,
            deviation_tau_secs: FAST_DEVIATION_TAU_SECS,
        }
    }

    /// The paper's slow variant (0.3 s).
    pub fn paper_slow() -> Self {
        Self::Slow {
            tau_secs: SLOW_TAU_SECS,
        }
    }

    /// A short name for reports: `instantaneous`, `fast` or `slow`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Instantaneous => "instantaneous",
            Self::Fast { .. } => "fast",
            Self::Slow { .. } => "slow",
        }
    }

    /// Checks that every time constant is finite and positive.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the time constant.
    pub fn validate(&self) -> Result<()> {
        let taus: &[(&'static str, f64)] = match self {
            Self::Instantaneous => &[],
            Self::Fast {
                reference_tau_secs,
                deviation_tau_secs,
            } => &[
                ("temporal.reference_tau_secs", *reference_tau_secs),
                ("temporal.deviation_tau_secs", *deviation_tau_secs),
            ],
            Self::Slow { tau_secs } => &[("temporal.tau_secs", *tau_secs)],
        };
        for &(field, tau) in taus {
            if !(tau.is_finite() && tau > 0.0) {
                return Err(Error::InvalidConfig {
                    field,
                    message: format!(
                        "a time constant must be a positive number of seconds, got {tau}"
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The weight `1 − e^(−Δt/τ)` of a new sample in an exponential moving average.
fn ema_weight(dt_secs: f64, tau_secs: f64) -> f64 {
    -(-dt_secs / tau_secs).exp_m1()
}

/// One stream's filter state: feed it every scored sample in time order with
/// [`Self::push`]; [`Self::reset`] it where the score stream breaks (a fault, a new run).
#[derive(Clone, Debug, PartialEq)]
pub struct TemporalFilterState {
    filter: TemporalFilter,
    last_t_secs: Option<f64>,
    /// The fast variant's reference, or the slow variant's smoothed vector.
    smoothed: Vec<f64>,
    /// The fast variant's smoothed squared deviation.
    deviation_sq: f64,
}

impl TemporalFilterState {
    /// A filter that has seen no sample.
    ///
    /// # Errors
    /// As [`TemporalFilter::validate`].
    pub fn new(filter: TemporalFilter) -> Result<Self> {
        filter.validate()?;
        Ok(Self {
            filter,
            last_t_secs: None,
            smoothed: Vec::new(),
            deviation_sq: 0.0,
        })
    }

    /// The filter.
    pub fn filter(&self) -> TemporalFilter {
        self.filter
    }

    /// Forgets every sample: the next one starts the filter afresh.
    pub fn reset(&mut self) {
        self.last_t_secs = None;
        self.smoothed.clear();
        self.deviation_sq = 0.0;
    }

    /// The raw (not yet normalised) evidence at the sample taken at `t_secs` with score vector
    /// `v` (N for the fitted force f̂). The width of `v` is fixed by the first sample after a
    /// reset.
    ///
    /// # Errors
    /// [`Error::Data`] for a timestamp that does not follow the previous one (Δt ≤ 0) or is not
    /// finite, or a non-finite vector entry; [`Error::DimensionMismatch`] for a vector of
    /// another width. The state is left unchanged by a refused sample.
    pub fn push(&mut self, t_secs: f64, v: &[f64]) -> Result<f64> {
        if !t_secs.is_finite() || v.iter().any(|x| !x.is_finite()) {
            return Err(Error::Data {
                path: Default::default(),
                message: format!(
                    "temporal filter: non-finite sample at t = {t_secs} s: [{}]",
                    v.iter().map(f64::to_string).collect::<Vec<_>>().join(", ")
                ),
            });
        }
        let Some(last) = self.last_t_secs else {
            self.last_t_secs = Some(t_secs);
            self.smoothed.clear();
            self.smoothed.extend_from_slice(v);
            self.deviation_sq = 0.0;
            return Ok(match self.filter {
                TemporalFilter::Fast { .. } => 0.0,
                TemporalFilter::Instantaneous | TemporalFilter::Slow { .. } => norm(v),
            });
        };
        if v.len() != self.smoothed.len() {
            return Err(Error::DimensionMismatch {
                what: "temporal filter score vector",
                expected: self.smoothed.len(),
                got: v.len(),
            });
        }
        let dt_secs = t_secs - last;
        if dt_secs <= 0.0 {
            return Err(Error::Data {
                path: Default::default(),
                message: format!(
                    "temporal filter: sample at t = {t_secs} s does not follow t = {last} s"
                ),
            });
        }
        self.last_t_secs = Some(t_secs);
        Ok(match self.filter {
            TemporalFilter::Instantaneous => norm(v),
            TemporalFilter::Fast {
                reference_tau_secs,
                deviation_tau_secs,
            } => {
                let a = ema_weight(dt_secs, reference_tau_secs);
                let mut dev_sq = 0.0;
                for (r, x) in self.smoothed.iter_mut().zip(v) {
                    *r += a * (x - *r);
                    dev_sq += (x - *r) * (x - *r);
                }
                let b = ema_weight(dt_secs, deviation_tau_secs);
                self.deviation_sq += b * (dev_sq - self.deviation_sq);
                self.deviation_sq.max(0.0).sqrt()
            }
            TemporalFilter::Slow { tau_secs } => {
                let a = ema_weight(dt_secs, tau_secs);
                for (s, x) in self.smoothed.iter_mut().zip(v) {
                    *s += a * (x - *s);
                }
                norm(&self.smoothed)
            }
        })
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A filter with its normalisation: the evidence is `raw / scale`, `scale` being the 99th
/// percentile of the raw evidence on contact-free training data (1 for instantaneous).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemporalEvidence {
    /// The filter.
    pub filter: TemporalFilter,
    /// The divisor of the raw evidence (its units: N for force vectors).
    pub scale: f64,
}

impl Default for TemporalEvidence {
    fn default() -> Self {
        Self {
            filter: TemporalFilter::Instantaneous,
            scale: 1.0,
        }
    }
}

impl TemporalEvidence {
    /// The normalised evidence of a raw value.
    pub fn normalize(&self, raw: f64) -> f64 {
        raw / self.scale
    }

    /// Checks the filter and that the scale is finite and positive.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.filter.validate()?;
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(Error::InvalidConfig {
                field: "temporal.scale",
                message: format!("must be a positive number, got {}", self.scale),
            });
        }
        Ok(())
    }
}

/// The `p`-th percentile (0–100) of `values`, interpolating linearly between order statistics
/// (NumPy's default), or `None` for no values. NaNs sort last.
pub fn percentile(values: &mut [f64], p: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let pos = (p / 100.0).clamp(0.0, 1.0) * (values.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(values[lo] + (pos - lo as f64) * (values[hi] - values[lo]))
}

/// Fits the normalisation of `filter` on contact-free training data: `runs` yields runs, each a
/// time-ordered sequence of `(t_secs, score vector)`. Each run goes through a fresh filter; a run
/// whose score stream breaks (warm-up, a fault) should be passed as separate runs. For
/// [`TemporalFilter::Instantaneous`] the scale is 1 and the data are not read.
///
/// # Errors
/// As [`TemporalFilterState::push`]; [`Error::Data`] when there is no sample, or when the 99th
/// percentile is not positive (evidence that is zero almost everywhere cannot be normalised).
pub fn fit_scale<'a, R, S>(filter: TemporalFilter, runs: R) -> Result<TemporalEvidence>
where
    R: IntoIterator<Item = S>,
    S: IntoIterator<Item = (f64, &'a [f64])>,
{
    filter.validate()?;
    if filter == TemporalFilter::Instantaneous {
        return Ok(TemporalEvidence::default());
    }
    let mut raw = Vec::new();
    for run in runs {
        let mut state = TemporalFilterState::new(filter)?;
        for (t_secs, v) in run {
            raw.push(state.push(t_secs, v)?);
        }
    }
    let n = raw.len();
    let scale = percentile(&mut raw, NORMALIZATION_PERCENTILE).ok_or_else(|| Error::Data {
        path: Default::default(),
        message: format!(
            "no contact-free samples to normalise the {} filter",
            filter.name()
        ),
    })?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Data {
            path: Default::default(),
            message: format!(
                "the {} filter's 99th percentile over {n} contact-free samples is {scale}, \
                 not a positive scale",
                filter.name()
            ),
        });
    }
    Ok(TemporalEvidence { filter, scale })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `f(t)` sampled every `dt` s for `n` samples; returns `(t, raw evidence)`.
    fn run(
        filter: TemporalFilter,
        dt: f64,
        n: usize,
        f: impl Fn(f64) -> [f64; 3],
    ) -> Vec<(f64, f64)> {
        let mut s = TemporalFilterState::new(filter).unwrap();
        (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                (t, s.push(t, &f(t)).unwrap())
            })
            .collect()
    }

    /// The time after the step at which `out` first reaches `level`, interpolated.
    fn crossing(out: &[(f64, f64)], t_step: f64, level: f64) -> f64 {
        let k = out
            .iter()
            .position(|&(t, y)| t >= t_step && y >= level)
            .unwrap();
        let ((t0, y0), (t1, y1)) = (out[k - 1], out[k]);
        t0 + (level - y0) / (y1 - y0) * (t1 - t0) - t_step
    }

    #[test]
    fn instantaneous_is_the_norm_of_each_sample() {
        let mut s = TemporalFilterState::new(TemporalFilter::Instantaneous).unwrap();
        for (i, v) in [
            [3.0, 4.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, -2.0, 2.0],
            [0.0, 5.0, 12.0],
        ]
        .iter()
        .enumerate()
        {
            let want = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert_eq!(s.push(0.03 * i as f64, v).unwrap(), want);
        }
        let id = fit_scale(TemporalFilter::Instantaneous, [[(0.0, &[7.0][..])]]).unwrap();
        assert_eq!(id, TemporalEvidence::default());
        assert_eq!(id.normalize(2.5), 2.5);
    }

    /// A unit step of the vector at t = 1 s: the slow variant rises as 1 − e^(−t/0.3), reaching
    /// 1 − 1/e one time constant after the step; irregular sample times do not change that.
    #[test]
    fn the_slow_variant_has_its_time_constant_at_any_sample_rate() {
        let step = |t: f64| if t >= 1.0 { [0.0, 0.6, 0.8] } else { [0.0; 3] };
        for dt in [0.002, 0.02, 0.032] {
            let out = run(TemporalFilter::paper_slow(), dt, (4.0 / dt) as usize, step);
            // The first sample at or after the step sits up to one period late.
            let t_first = out.iter().find(|&&(t, _)| t >= 1.0).unwrap().0;
            let t63 = crossing(&out, t_first, 1.0 - (-1.0f64).exp());
            assert!(
                (t63 - SLOW_TAU_SECS).abs() < 0.02 * SLOW_TAU_SECS + dt,
                "dt {dt}: {t63}"
            );
            assert!((out.last().unwrap().1 - 1.0).abs() < 1e-3);
        }
        // Irregular sampling (ARX-like 32 ± 3 ms): the value one τ after the step is 1 − 1/e.
        let mut s = TemporalFilterState::new(TemporalFilter::paper_slow()).unwrap();
        s.push(0.0, &[0.0]).unwrap();
        let mut t = 0.0;
        let mut y = 0.0;
        for k in 0..10 {
            t += 0.03 + 0.003 * (k % 3) as f64;
            y = s.push(t, &[1.0]).unwrap();
        }
        // The step was seen at the first sample after 0: it holds over (0, t_first].
        assert!(
            (y - (1.0 - (-t / SLOW_TAU_SECS).exp())).abs() < 1e-12,
            "{y} at {t}"
        );
    }

    /// A unit step: the fast variant's reference decays the deviation as e^(−t/0.35) while the
    /// 0.1 s smoothing builds up its square; the output is the closed form of the two cascaded
    /// first-order filters, and returns to zero long after the step (transient evidence only).
    #[test]
    fn the_fast_variant_follows_its_two_time_constants() {
        let (ta, tb) = (FAST_REFERENCE_TAU_SECS, FAST_DEVIATION_TAU_SECS);
        let dt = 0.001;
        let out = run(TemporalFilter::paper_fast(), dt, 5000, |t| {
            if t >= 1.0 - 1e-9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0; 3]
            }
        });
        // Continuous response to a unit step at 0: deviation d = e^(−t/ta), squared input
        // d² = e^(−2t/ta) into the tb filter: e(t) = (e^(−2t/ta) − e^(−t/tb)) / (1 − 2 tb/ta).
        let c = 2.0 / ta;
        for &(t, y) in &out {
            if t < 1.0 {
                assert_eq!(y, 0.0);
                continue;
            }
            let s = t - 1.0 + dt; // the sample at the step holds over the period before it
            let e = ((-c * s).exp() - (-s / tb).exp()) / (1.0 - c * tb);
            assert!((y - e.sqrt()).abs() < 0.02, "t {t}: {y} vs {}", e.sqrt());
        }
        let peak = out.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!(peak > 0.5 && peak < 1.0, "peak {peak}");
        assert!(
            out.last().unwrap().1 < 1e-3,
            "a held step is no transient evidence"
        );
        // A constant vector gives no fast evidence at all, and a constant offset none either.
        let flat = run(TemporalFilter::paper_fast(), 0.02, 100, |_| {
            [2.0, -1.0, 0.5]
        });
        assert!(flat.iter().all(|p| p.1 == 0.0));
    }

    #[test]
    fn the_filters_are_causal_and_restart_on_reset() {
        let f = |t: f64| [t.sin(), (2.0 * t).cos(), 0.3];
        let full = run(TemporalFilter::paper_slow(), 0.02, 200, f);
        // Changing the future does not change the past.
        let g = |t: f64| if t > 2.0 { [9.0, 9.0, 9.0] } else { f(t) };
        let other = run(TemporalFilter::paper_slow(), 0.02, 200, g);
        let cut = full.iter().position(|p| p.0 > 2.0).unwrap();
        assert_eq!(full[..cut], other[..cut]);
        assert_ne!(full[cut..], other[cut..]);
        let mut s = TemporalFilterState::new(TemporalFilter::paper_fast()).unwrap();
        let first = s.push(5.0, &[1.0, 2.0, 3.0]).unwrap();
        s.push(5.02, &[4.0, 2.0, 3.0]).unwrap();
        s.reset();
        assert_eq!(s.push(0.0, &[1.0, 2.0, 3.0]).unwrap(), first);
    }

    /// The scale is the 99th percentile of the raw evidence over all runs (NumPy's linear
    /// interpolation), so the normalised evidence exceeds 1 on 1 % of contact-free samples.
    #[test]
    fn normalisation_divides_by_the_99th_percentile_of_training_evidence() {
        let mut v: Vec<f64> = (1..=101).map(f64::from).rev().collect();
        assert_eq!(percentile(&mut v, 99.0), Some(100.0));
        assert_eq!(percentile(&mut [1.0, 2.0], 50.0), Some(1.5));
        assert_eq!(percentile(&mut [], 99.0), None);

        let runs: Vec<Vec<(f64, [f64; 3])>> = (0..3)
            .map(|r| {
                (0..400)
                    .map(|i| {
                        let t = i as f64 * 0.02;
                        let x = (1.3 * t + r as f64).sin() + 0.2 * (7.1 * t).cos();
                        (t, [x, 0.5 * x, (0.7 * t).cos()])
                    })
                    .collect()
            })
            .collect();
        for filter in [TemporalFilter::paper_fast(), TemporalFilter::paper_slow()] {
            let ev = fit_scale(
                filter,
                runs.iter().map(|r| r.iter().map(|(t, v)| (*t, &v[..]))),
            )
            .unwrap();
            ev.validate().unwrap();
            let mut normalised = Vec::new();
            for r in &runs {
                let mut s = TemporalFilterState::new(filter).unwrap();
                for (t, v) in r {
                    normalised.push(ev.normalize(s.push(*t, v).unwrap()));
                }
            }
            let above = normalised.iter().filter(|&&x| x > 1.0).count();
            // 1 % of 1200 samples, give or take the interpolated order statistic.
            assert!(
                (11..=12).contains(&above),
                "{}: {above} above 1",
                filter.name()
            );
            let max = normalised.iter().copied().fold(0.0, f64::max);
            assert!(max > 1.0, "{}", filter.name());
        }
        let flat = [[(0.0, &[1.0][..]), (0.02, &[1.0][..])]];
        assert!(matches!(
            fit_scale(TemporalFilter::paper_fast(), flat),
            Err(Error::Data { .. })
        ));
    }

    #[test]
    fn bad_samples_and_settings_are_refused() {
        let mut s = TemporalFilterState::new(TemporalFilter::paper_slow()).unwrap();
        s.push(1.0, &[1.0, 0.0, 0.0]).unwrap();
        assert!(matches!(
            s.push(1.0, &[1.0, 0.0, 0.0]),
            Err(Error::Data { .. })
        ));
        assert!(matches!(
            s.push(0.5, &[1.0, 0.0, 0.0]),
            Err(Error::Data { .. })
        ));
        assert!(matches!(
            s.push(1.1, &[f64::NAN, 0.0, 0.0]),
            Err(Error::Data { .. })
        ));
        assert!(matches!(
            s.push(1.1, &[1.0, 0.0]),
            Err(Error::DimensionMismatch { .. })
        ));
        // A refused sample leaves the state as it was.
        let mut fresh = TemporalFilterState::new(TemporalFilter::paper_slow()).unwrap();
        fresh.push(1.0, &[1.0, 0.0, 0.0]).unwrap();
        assert_eq!(s, fresh);
        assert!(matches!(
            TemporalFilterState::new(TemporalFilter::Slow { tau_secs: 0.0 }),
            Err(Error::InvalidConfig {
                field: "temporal.tau_secs",
                ..
            })
        ));
        let bad = TemporalEvidence {
            scale: f64::NAN,
            ..TemporalEvidence::default()
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn filters_round_trip_through_json_with_a_kind_tag() {
        for f in [
            TemporalFilter::Instantaneous,
            TemporalFilter::paper_fast(),
            TemporalFilter::paper_slow(),
        ] {
            let text = serde_json::to_string(&TemporalEvidence {
                filter: f,
                scale: 2.5,
            })
            .unwrap();
            assert!(
                text.contains(&format!(r#""kind":"{}""#, f.name())),
                "{text}"
            );
            let back: TemporalEvidence = serde_json::from_str(&text).unwrap();
            assert_eq!(back.filter, f);
            assert_eq!(back.scale, 2.5);
        }
        let slow: TemporalFilter =
            serde_json::from_str(r#"{"kind":"slow","tau_secs":0.3}"#).unwrap();
        assert_eq!(slow, TemporalFilter::paper_slow());
    }
}
