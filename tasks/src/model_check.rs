//! The check of a log's torque readings against the robot model (`copre import csv --check`,
//! `copre log check`, and the check `copre train` runs first): the fits of [`crate::model_fit`]
//! as a report, a verdict, and the map lines that correct the readings.
//!
//! A joint's fit contradicts the map when its gravity torque determines its gain
//! ([`JointFit::determined`]) and the gain is negative (the torque's sign is the other way
//! round) or off 1 by more than the tolerance; a joint whose gravity torque does not vary
//! (a vertical first axis, a wrist roll) is judged by its friction instead: friction that feeds
//! energy into the motion ([`JointFit::friction_power_w`] < 0, beyond its noise) means the torque
//! reading has the opposite sign to the velocity.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::anyhow;
use copre_robot::math::default_gravity;
use copre_robot::{Chain, JointState};

use crate::import_map::{ImportMap, Signal};
use crate::model_fit::{
    FitSample, JointFit, MIN_GRAVITY_STD_NM, PayloadFit, SlowStretch, fit_joints, fit_payload,
    prepare,
};
use crate::usage;
use crate::velocity_fit::{VelocityFit, fit_velocities, with_position_rate};

/// Radius of the sphere whose inertia a written load gets, m.
const LOAD_SPHERE_RADIUS_M: f64 = 0.02;

/// Largest gain error `--check` accepts, as a fraction (5 %): a reading 5 % off puts 5 % of the
/// gravity torque into the detector's residuals (about 0.17 N·m on the simulated ARX's
/// shoulder, three times its readout noise of 0.06 N·m); smaller errors are reported, not
/// refused.
pub const CHECK_SCALE_TOLERANCE: f64 = 0.05;

/// Largest gain error `copre train` accepts before it warns, as a fraction (25 %).
pub const TRAIN_SCALE_TOLERANCE: f64 = 0.25;

/// Fewest slow samples a check needs.
pub const MIN_SLOW_SAMPLES: usize = 50;

/// Friction power below this is taken as 0 (W): the noise of a fitted friction on a slow joint.
const FRICTION_POWER_NOISE_W: f64 = 1e-3;

/// The fits of one set of logs.
#[derive(Clone, Debug)]
pub struct Check {
    /// Samples in the logs.
    pub total_samples: usize,
    /// The slow, contact-free samples used.
    pub samples: Vec<FitSample>,
    /// The slow-stretch criteria.
    pub criteria: SlowStretch,
    /// Per joint.
    pub fits: Vec<Option<JointFit>>,
    /// The load at the tool, if asked for and identifiable.
    pub load: Option<Result<PayloadFit, String>>,
    /// Per joint, the velocity reading against the position's rate (all samples, contact
    /// included: it is kinematics).
    pub velocity: Vec<Option<VelocityFit>>,
}

/// What the check concludes for one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Sign and scale agree with the model.
    Agrees,
    /// The torque reads the other way round.
    Flipped,
    /// The torque reads `gain` times the model.
    Scale(f64),
    /// Gravity does not determine the gain; friction is consistent with the sign.
    FrictionAgrees,
    /// Gravity does not determine the gain; friction says the sign is flipped.
    FrictionFlipped,
    /// Nothing can be said (the joint neither carries varying gravity nor moves).
    Unknown,
}

impl Check {
    /// Fits the logs' slow stretches; `load` also fits a load at the tool.
    ///
    /// # Errors
    /// A usage error when the logs have fewer than [`MIN_SLOW_SAMPLES`] slow samples.
    pub fn run(
        chain: &Chain,
        states: &[JointState],
        contact: &[bool],
        load: bool,
    ) -> anyhow::Result<Self> {
        let criteria = SlowStretch::default();
        let g = default_gravity();
        let velocity = fit_velocities([states], chain.dof());
        let states = with_position_rate(states, &velocity);
        let samples = prepare(chain, &g, &states, contact, &criteria);
        Self::from_samples(chain, samples, states.len(), criteria, load, velocity)
    }

    /// As [`Check::run`], over several logs (each prepared on its own: no stretch crosses two).
    ///
    /// # Errors
    /// As [`Check::run`].
    pub fn run_many(
        chain: &Chain,
        logs: &[(Vec<JointState>, Vec<bool>)],
        load: bool,
    ) -> anyhow::Result<Self> {
        let criteria = SlowStretch::default();
        let g = default_gravity();
        let velocity = fit_velocities(logs.iter().map(|(s, _)| s.as_slice()), chain.dof());
        let mut samples = Vec::new();
        let mut total = 0;
        for (states, contact) in logs {
            total += states.len();
            let states = with_position_rate(states, &velocity);
            samples.extend(prepare(chain, &g, &states, contact, &criteria));
        }
        Self::from_samples(chain, samples, total, criteria, load, velocity)
    }

    fn from_samples(
        chain: &Chain,
        samples: Vec<FitSample>,
        total_samples: usize,
        criteria: SlowStretch,
        load: bool,
        velocity: Vec<Option<VelocityFit>>,
    ) -> anyhow::Result<Self> {
        if samples.len() < MIN_SLOW_SAMPLES {
            // The velocity readings that Δq/Δt stood in for, said for the user's map.
            let names = chain.joint_names();
            let hint: String = velocity
                .iter()
                .zip(&names)
                .filter_map(|(v, name)| v.filter(|v| v.contradicts()).map(|v| (v, name)))
                .map(|(v, name)| format!("; {name}'s velocity: {}", v.verdict()))
                .collect();
            let hint = if hint.is_empty() {
                String::new()
            } else {
                format!("{hint} (Δq/Δt stood in for it)")
            };
            return Err(usage(anyhow!(
                "{} of {total_samples} samples are slow and contact-free (|q̇| ≤ {} rad/s, |q̈| ≤ \
                 {} rad/s², {} s from a labelled contact); the check needs at least \
                 {MIN_SLOW_SAMPLES}{hint}",
                samples.len(),
                criteria.max_speed_rad_s,
                criteria.max_accel_rad_s2,
                criteria.contact_margin_secs
            )));
        }
        let fits = fit_joints(&samples, chain.dof());
        let load = load.then(|| {
            // The gains are the map's: on one log, gains and a load are hard to tell apart (on a
            // simulated ARX log, fitting both gives a condition number near 700 and a negative
            // mass); check the map first on logs without the load.
            fit_payload(chain, &default_gravity(), &samples, false).ok_or_else(|| {
                "not identifiable: the slow stretches do not turn the tool enough".to_owned()
            })
        });
        Ok(Self {
            total_samples,
            samples,
            criteria,
            fits,
            load,
            velocity,
        })
    }

    /// The verdict on each joint with a gain tolerance `tol` (fraction).
    pub fn verdicts(&self, tol: f64) -> Vec<Verdict> {
        self.fits
            .iter()
            .map(|f| match f {
                None => Verdict::Unknown,
                Some(f) if f.determined() => {
                    if f.gain < 0.0 {
                        Verdict::Flipped
                    } else if (f.gain - 1.0).abs() > tol {
                        Verdict::Scale(f.gain)
                    } else {
                        Verdict::Agrees
                    }
                }
                // Friction judges the sign only where gravity cannot and the joint slides both
                // ways (one way, friction and gravity are not apart).
                Some(f) if f.gravity_std_nm >= MIN_GRAVITY_STD_NM || !f.both_ways => {
                    Verdict::Unknown
                }
                Some(f) if f.friction_power_w < -FRICTION_POWER_NOISE_W => Verdict::FrictionFlipped,
                Some(f) if f.friction_power_w > FRICTION_POWER_NOISE_W => Verdict::FrictionAgrees,
                Some(_) => Verdict::Unknown,
            })
            .collect()
    }

    /// Whether any joint's fit contradicts the map (a flipped sign, or a torque gain off by
    /// more than `tol`, or a velocity reading that is not the position's rate).
    pub fn contradicts(&self, tol: f64) -> bool {
        self.verdicts(tol).iter().any(|v| {
            matches!(
                v,
                Verdict::Flipped | Verdict::Scale(_) | Verdict::FrictionFlipped
            )
        }) || self.velocity_contradicts()
    }

    /// Whether any joint's velocity reading contradicts its position's rate (see
    /// [`VelocityFit::contradicts`]).
    pub fn velocity_contradicts(&self) -> bool {
        self.velocity.iter().flatten().any(VelocityFit::contradicts)
    }

    /// The velocity readings' fits as a table.
    fn write_velocity(&self, s: &mut String, names: &[String]) {
        let _ = writeln!(
            s,
            "
velocity reading against the position's rate, per joint (q̇ = a·Δq/Δt on the \
             samples where |Δq/Δt| ≥ {} rad/s; where it contradicts, the torque fits above used \
             Δq/Δt instead):\n",
            crate::model_fit::SLIDING_SPEED_RAD_S
        );
        let w = names.iter().map(String::len).max().unwrap_or(5).max(5);
        for (j, v) in self.velocity.iter().enumerate() {
            let name = names.get(j).map_or("?", String::as_str);
            let _ = match v {
                Some(v) => writeln!(
                    s,
                    "  {name:<w$} {:>6} a {:>8.4}  {}",
                    v.samples,
                    v.gain,
                    v.verdict()
                ),
                None => writeln!(
                    s,
                    "  {name:<w$} not fitted: fewer than {} samples in which it moves",
                    crate::velocity_fit::MIN_MOVING_SAMPLES
                ),
            };
        }
    }

    /// The report: the criteria, then a table of the per-joint fits and verdicts, and the load.
    pub fn report(&self, names: &[String]) -> String {
        let mut s = String::new();
        let c = &self.criteria;
        let _ = writeln!(
            s,
            "model check: {} of {} samples are slow and contact-free (|q̇| ≤ {} rad/s, |q̈| ≤ {} \
             rad/s², {} s from a labelled contact)",
            self.samples.len(),
            self.total_samples,
            c.max_speed_rad_s,
            c.max_accel_rad_s2,
            c.contact_margin_secs
        );
        let _ = writeln!(
            s,
            "fit per joint, on the samples in which it slides (|q̇| ≥ {} rad/s): τ = a·g(q) + b·q̇ + \
             (c + e·|g|)·sgn(q̇) + d on the URDF's gravity torque g(q)\n",
            crate::model_fit::SLIDING_SPEED_RAD_S
        );
        let w = names.iter().map(String::len).max().unwrap_or(5).max(5);
        let _ = writeln!(
            s,
            "  {:<w$} {:>6} {:>8} {:>7} {:>8} {:>9} {:>7} {:>8} {:>9}  verdict",
            "joint", "n", "a", "±", "d [N·m]", "f(0.1)", "R²", "std g", "left out"
        );
        let verdicts = self.verdicts(CHECK_SCALE_TOLERANCE);
        for (j, (f, v)) in self.fits.iter().zip(&verdicts).enumerate() {
            let name = names.get(j).map_or("?", String::as_str);
            let Some(f) = f else {
                let _ = writeln!(
                    s,
                    "  {name:<w$} not fitted: too few samples in which it slides, or \
                     nothing varies"
                );
                continue;
            };
            let verdict = match v {
                Verdict::Agrees => "agrees with the model".to_owned(),
                Verdict::Flipped => "SIGN FLIPPED: the torque reads against gravity".to_owned(),
                Verdict::Scale(a) => {
                    format!("SCALE: reads {:+.1} % of the model", (a - 1.0) * 100.0)
                }
                Verdict::FrictionAgrees => format!(
                    "gravity varies by {:.3} N·m only; friction takes power out: sign agrees",
                    f.gravity_std_nm
                ),
                Verdict::FrictionFlipped => format!(
                    "gravity varies by {:.3} N·m only; SIGN FLIPPED: the friction fitted feeds \
                     power in",
                    f.gravity_std_nm
                ),
                Verdict::Unknown if !f.both_ways => {
                    "undetermined: the joint slides one way only".into()
                }
                Verdict::Unknown => "undetermined: too little varying gravity or fit".into(),
            };
            // Where gravity does not vary, the gain is noise: not shown.
            let (a, se) = if f.gravity_std_nm >= MIN_GRAVITY_STD_NM {
                (format!("{:.4}", f.gain), format!("{:.4}", f.gain_se))
            } else {
                ("-".to_owned(), "-".to_owned())
            };
            let _ = writeln!(
                s,
                "  {name:<w$} {:>6} {a:>8} {se:>7} {:>8.4} {:>9.4} {:>7.4} {:>8.3} {:>9.4}  {verdict}",
                f.samples,
                f.offset_nm,
                f.friction_at_0_1_nm,
                f.r2,
                f.gravity_std_nm,
                f.neglected_rms_nm,
            );
        }
        let _ = writeln!(
            s,
            "\n  n: samples used; a: the torque reading's gain against the model (sign included); ±: its standard \
             error; d: offset; f(0.1): the friction fitted at 0.1 rad/s (N·m); std g: how much the \
             model's gravity torque varies (N·m; below {MIN_GRAVITY_STD_NM} it cannot tell the \
             gain); left out: RMS of the inertial and Coriolis torque the fit neglects (N·m)"
        );
        self.write_velocity(&mut s, names);
        if let Some(load) = &self.load {
            let _ = writeln!(s, "\nunmodelled load at the tool (tip frame):");
            match load {
                Ok(p) => write_load(&mut s, p, names),
                Err(e) => {
                    let _ = writeln!(s, "  {e}");
                }
            }
        }
        s
    }

    /// The `[signals.*]` lines that make the map's torques agree with the model: each
    /// determined joint's sign, scale and offset corrected by its fit (the others as the map
    /// has them, the sign flipped where friction says so). If the map has `[joints]` lists, the
    /// lines also carry q and q̇ (their values from `[joints]`) and say to remove `[joints]`'s.
    pub fn map_lines(&self, map: &ImportMap, map_path: &Path, n: usize) -> String {
        let mut tau = map.transform(Signal::Tau, n);
        let verdicts = self.verdicts(CHECK_SCALE_TOLERANCE);
        for (j, (f, v)) in self.fits.iter().zip(&verdicts).enumerate() {
            let Some(f) = f else { continue };
            if f.determined() {
                // x = s·k·raw + o reads a·g + d: the corrected reading (x − d)/a is
                // (s·sgn a)·(k/|a|)·raw + (o − d)/a.
                let a = f.gain;
                tau.offset[j] = (tau.offset[j] - f.offset_nm) / a;
                tau.sign[j] *= a.signum();
                tau.scale[j] /= a.abs();
            } else if *v == Verdict::FrictionFlipped {
                tau.sign[j] = -tau.sign[j];
                tau.offset[j] = -tau.offset[j];
            }
        }
        let fmt = |v: &[f64], digits: usize| {
            v.iter()
                .map(|x| {
                    let t = format!("{x:.digits$}");
                    let t = t.trim_end_matches('0').trim_end_matches('.').to_owned();
                    if t == "-0" { "0".to_owned() } else { t }
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut s = String::new();
        let _ = writeln!(
            s,
            "\nmap lines for {} (the torque corrected by the fit):\n",
            map_path.display()
        );
        if map.has_joint_lists() || self.velocity_contradicts() {
            for sig in [Signal::Q, Signal::Qd] {
                let mut t = map.transform(sig, n);
                if sig == Signal::Qd {
                    for (j, v) in self.velocity.iter().enumerate() {
                        if let Some(v) = v.filter(|v| v.contradicts() && v.gain.abs() > 1e-6) {
                            t.sign[j] *= v.gain.signum();
                            t.scale[j] /= v.gain.abs();
                            t.offset[j] /= v.gain;
                        }
                    }
                }
                let _ = writeln!(
                    s,
                    "[signals.{}]\nsign = [{}]\nscale = [{}]",
                    sig.key(),
                    fmt(&t.sign, 0),
                    fmt(&t.scale, 6)
                );
                if t.offset.iter().any(|o| *o != 0.0) {
                    let _ = writeln!(s, "offset = [{}]", fmt(&t.offset, 6));
                }
            }
        }
        let _ = writeln!(
            s,
            "[signals.tau]\nsign = [{}]\nscale = [{}]\noffset = [{}]",
            fmt(&tau.sign, 0),
            fmt(&tau.scale, 4),
            fmt(&tau.offset, 4)
        );
        if map.has_joint_lists() {
            let _ = writeln!(
                s,
                "# and remove `sign` and `scale` from [joints]: each signal now gives its own"
            );
        }
        if let Some(Ok(p)) = &self.load
            && p.mass_kg.abs() > 3.0 * p.mass_se_kg
        {
            let _ = writeln!(
                s,
                "# these gains also carry the load at the tool above: fit the map on logs without it"
            );
        }
        s
    }
}

fn write_load(s: &mut String, p: &PayloadFit, names: &[String]) {
    let c = p.com_in_tip_m;
    let e = p.com_se_m;
    let _ = writeln!(
        s,
        "  mass {:.4} ± {:.4} kg, centre of mass ({:.4}, {:.4}, {:.4}) ± ({:.4}, {:.4}, {:.4}) m",
        p.mass_kg, p.mass_se_kg, c[0], c[1], c[2], e[0], e[1], e[2]
    );
    let _ = writeln!(
        s,
        "  residual RMS {:.4} N·m with the load, {:.4} N·m without; R² {:.5}; condition {:.1}; \
         {} rows (sample, sliding joint), {} iterations",
        p.residual_rms_nm, p.residual_rms_without_nm, p.r2, p.condition, p.rows, p.iterations
    );
    let gains: Vec<String> = p
        .gains
        .iter()
        .zip(names)
        .map(|(g, n)| format!("{n} {g:.4}"))
        .collect();
    let _ = writeln!(
        s,
        "  with the map's torque gains (check the map on logs without the load first): {}",
        gains.join(", ")
    );
    if p.mass_kg <= 0.0 || p.mass_kg <= 2.0 * p.mass_se_kg {
        // A negative or insignificant mass is no load: `--payload` refuses it, and a user
        // should not add what the data do not show.
        let why = if p.mass_kg <= 0.0 {
            "negative (too little slow motion in the logs to fit one)"
        } else {
            "within two standard errors of zero (no load at the tool, or too little slow \
             motion to tell)"
        };
        let _ = writeln!(s, "  no load to add: the fitted mass is {why}");
        return;
    }
    let _ = writeln!(
        s,
        "  to add it to a model: `--payload {:.4},{:.1},{:.1},{:.1}` on copre train (or \
         calibrate, detect, eval), or --write-urdf for a URDF with the load as a link",
        p.mass_kg,
        c[0] * 1e3,
        c[1] * 1e3,
        c[2] * 1e3
    );
}

impl Check {
    /// Writes `urdf` with the fitted load (see [`urdf_with_load`]) to `out`, atomically.
    ///
    /// # Errors
    /// No load fitted, a mass that is not positive, or a write failure.
    pub fn write_urdf_with_load(&self, urdf: &str, tip: &str, out: &Path) -> anyhow::Result<()> {
        let p = match &self.load {
            Some(Ok(p)) => p,
            Some(Err(e)) => return Err(usage(anyhow!("--write-urdf: {e}"))),
            None => return Err(usage(anyhow!("--write-urdf needs --load"))),
        };
        let text = urdf_with_load(urdf, tip, p)?;
        crate::report::write_atomically(out, &text)?;
        println!("wrote {} with the load fixed to {tip}", out.display());
        Ok(())
    }
}

/// The URDF `urdf` with the fitted load added as a link fixed to the tip link `tip`: a solid
/// sphere of 2 cm radius (its inertia keeps the URDF physically valid; a point load's inertia is
/// not identifiable from gravity) of the fitted mass at the fitted centre of mass. copre's chain
/// merges it into the last moving body, so every model built from the URDF (the import's
/// recordings, the model-based baselines) carries the load.
///
/// # Errors
/// A fitted mass that is not positive, or a URDF without `</robot>`.
pub fn urdf_with_load(urdf: &str, tip: &str, p: &PayloadFit) -> anyhow::Result<String> {
    if !(p.mass_kg > 0.0 && p.mass_kg.is_finite()) {
        return Err(usage(anyhow!(
            "the fitted load is {:.4} kg: no load to add to the URDF",
            p.mass_kg
        )));
    }
    let end = urdf.rfind("</robot>").ok_or_else(|| {
        usage(anyhow!(
            "the URDF has no closing </robot>: cannot add the load"
        ))
    })?;
    let i = 0.4 * p.mass_kg * LOAD_SPHERE_RADIUS_M * LOAD_SPHERE_RADIUS_M;
    let c = p.com_in_tip_m;
    let block = format!(
        "  <!-- Added by copre's load fit: {:.4} ± {:.4} kg at ({:.4}, {:.4}, {:.4}) m in \
         {tip}, from {} rows (residual RMS {:.4} N·m, {:.4} without). -->\n  \
         <link name=\"copre_load\">\n    <inertial>\n      <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>\n      \
         <mass value=\"{}\"/>\n      <inertia ixx=\"{i}\" ixy=\"0\" ixz=\"0\" iyy=\"{i}\" iyz=\"0\" izz=\"{i}\"/>\n    \
         </inertial>\n  </link>\n  <joint name=\"copre_load_joint\" type=\"fixed\">\n    \
         <parent link=\"{tip}\"/>\n    <child link=\"copre_load\"/>\n  </joint>\n",
        p.mass_kg,
        p.mass_se_kg,
        c[0],
        c[1],
        c[2],
        p.rows,
        p.residual_rms_nm,
        p.residual_rms_without_nm,
        c[0],
        c[1],
        c[2],
        p.mass_kg,
    );
    Ok(format!("{}{block}{}", &urdf[..end], &urdf[end..]))
}
