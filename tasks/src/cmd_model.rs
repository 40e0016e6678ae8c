//! `copre model ...`: inspect a URDF model.

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Subcommand;
use copre_robot::math::default_gravity;
use copre_robot::{Chain, ChainOptions};

/// Subcommands of `copre model`.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Load a URDF and print its joints, limits, mass, tool pose and gravity torques.
    Check {
        /// The URDF file.
        urdf: std::path::PathBuf,
        /// Base link of the chain (default: the URDF's root link).
        #[arg(long)]
        base: Option<String>,
        /// Tip link of the chain (default: the single leaf below the base).
        #[arg(long)]
        tip: Option<String>,
        /// Joint positions in rad, comma separated (default: all zero).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Option<Vec<f64>>,
        /// Accept inertials and joint limits that are not physical (negative or
        /// non-positive-definite inertia, zero masses, infinite limits) on purpose.
        #[arg(long)]
        allow_nonphysical: bool,
    },
}

/// Runs a `copre model` subcommand.
pub fn run(cmd: ModelCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        ModelCommand::Check {
            urdf,
            base,
            tip,
            q,
            allow_nonphysical,
        } => {
            let options = ChainOptions::default().with_allow_nonphysical(allow_nonphysical);
            let report = check(&urdf, base.as_deref(), tip.as_deref(), q, options)?;
            print!("{report}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Loads the chain and writes the report. Every failure here is the user's input: exit code 2.
fn check(
    urdf: &Path,
    base: Option<&str>,
    tip: Option<&str>,
    q: Option<Vec<f64>>,
    options: ChainOptions,
) -> anyhow::Result<String> {
    let chain = Chain::from_urdf_file_with(urdf, base, tip, options).map_err(|e| {
        // Read and parse errors already name the file; the others get it as context.
        let named = matches!(
            e,
            copre_robot::Error::Io { .. }
                | copre_robot::Error::TooLarge { .. }
                | copre_robot::Error::Urdf { .. }
                | copre_robot::Error::Nonphysical { .. }
        );
        let e = copre_tasks::cli::nonphysical_hint(anyhow::Error::new(e));
        crate::usage(if named {
            e
        } else {
            e.context(urdf.display().to_string())
        })
    })?;
    let q = q.unwrap_or_else(|| vec![0.0; chain.dof()]);
    chain
        .check_dof("--q", q.len())
        .with_context(|| format!("{}: --q must give one position per joint", urdf.display()))
        .map_err(crate::usage)?;
    if let Some(bad) = q.iter().find(|v| !v.is_finite()) {
        return Err(crate::usage(anyhow::anyhow!(
            "{}: --q has a non-finite value ({bad})",
            urdf.display()
        )));
    }
    let mut text = report(urdf, &chain, &q);
    for (j, (v, lim)) in q.iter().zip(&chain.limits().joints).enumerate() {
        if !(lim.lower_rad..=lim.upper_rad).contains(v) {
            let _ = writeln!(
                text,
                "note: --q gives joint {} ({}) {v} rad, outside its limits [{}, {}] rad; the \
                 pose above is one the arm cannot reach",
                j + 1,
                lim.name,
                lim.lower_rad,
                lim.upper_rad
            );
        }
    }
    Ok(text)
}

fn report(urdf: &Path, chain: &Chain, q: &[f64]) -> String {
    let mut out = String::new();
    let limits = chain.limits();
    // Writing to a String cannot fail.
    let _ = writeln!(out, "robot: {} ({})", chain.robot_name(), urdf.display());
    let _ = writeln!(
        out,
        "chain: {} -> {}, {} joints",
        chain.base_link(),
        chain.tip_link(),
        chain.dof()
    );
    let _ = writeln!(
        out,
        "  {:<28} {:<10} {:<24} {:>10} {:>10} {:>12} {:>10}",
        "joint", "type", "axis", "lower_rad", "upper_rad", "vel_rad_s", "effort_nm"
    );
    for (joint, lim) in chain.joints().iter().zip(&limits.joints) {
        let a = joint.axis();
        let axis = format!("({:.4}, {:.4}, {:.4})", a.x, a.y, a.z);
        let _ = writeln!(
            out,
            "  {:<28} {:<10} {:<24} {:>10.4} {:>10.4} {:>12.3} {:>10.3}",
            joint.name(),
            joint.kind().as_str(),
            axis,
            lim.lower_rad,
            lim.upper_rad,
            lim.velocity_rad_s,
            lim.effort_nm
        );
    }
    let moving: f64 = chain.links().iter().map(|l| l.inertia().mass_kg).sum();
    let _ = writeln!(
        out,
        "total mass: {:.4} kg (moving links {:.4} kg + base body {:.4} kg)",
        chain.total_mass_kg(),
        moving,
        chain.base().inertia().mass_kg
    );
    let _ = writeln!(out, "q_rad: {}", join(q, 4));
    let pose = chain.tool_pose(q);
    let p = pose.translation.vector;
    let (roll, pitch, yaw) = pose.rotation.euler_angles();
    let _ = writeln!(
        out,
        "tool pose ({} in {}):",
        chain.tip_link(),
        chain.base_link()
    );
    let _ = writeln!(out, "  xyz_m:   ({:.5}, {:.5}, {:.5})", p.x, p.y, p.z);
    let _ = writeln!(out, "  rpy_rad: ({roll:.5}, {pitch:.5}, {yaw:.5})");
    let g = default_gravity();
    let tau = chain.gravity_torques(q, &g);
    let _ = writeln!(
        out,
        "gravity torques at q (g = ({}, {}, {}) m/s² in the base frame), N·m:",
        g.x, g.y, g.z
    );
    for (name, t) in chain.joint_names().iter().zip(tau.iter()) {
        let _ = writeln!(out, "  {name:<28} {t:>9.4}");
    }
    out
}

fn join(v: &[f64], digits: usize) -> String {
    v.iter()
        .map(|x| format!("{x:.digits$}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(file: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../robot/models")
            .join(file)
    }

    #[test]
    fn report_lists_joints_mass_pose_and_torques() {
        let r = check(
            &model("arx_l5.urdf"),
            None,
            None,
            Some(vec![0.0, 1.0, 1.0, 0.0, 0.0, 0.0]),
            ChainOptions::default(),
        )
        .unwrap();
        for want in [
            "robot: arx_l5",
            "base_link -> eef_link, 6 joints",
            "joint6",
            "total mass: 3.6611 kg",
            "xyz_m",
            "-1.9532",
        ] {
            assert!(r.contains(want), "missing {want:?} in\n{r}");
        }
    }

    #[test]
    fn wrong_q_length_is_a_usage_error_naming_the_file() {
        let e = check(
            &model("g1_right_arm.urdf"),
            None,
            None,
            Some(vec![0.0; 3]),
            ChainOptions::default(),
        )
        .unwrap_err();
        assert!(e.downcast_ref::<crate::UsageError>().is_some());
        let msg = format!("{e:#}");
        assert!(
            msg.contains("g1_right_arm.urdf") && msg.contains("expected 7 values, got 3"),
            "{msg}"
        );
    }

    #[test]
    fn bad_link_is_a_usage_error() {
        let e = check(
            &model("arx_l5.urdf"),
            None,
            Some("hand"),
            None,
            ChainOptions::default(),
        )
        .unwrap_err();
        assert!(e.downcast_ref::<crate::UsageError>().is_some());
        let msg = format!("{e:#}");
        assert!(
            msg.contains("arx_l5.urdf") && msg.contains("`hand` is not in the model"),
            "{msg}"
        );
    }
}
