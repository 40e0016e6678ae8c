//! Every method of the benchmark through the model folder: train → save → load (bit for bit) →
//! calibrate → batch evaluation equal to streaming; the learned predictors learn a known dynamic;
//! the model-based baselines recover a known external force on a simulated nominal arm.
//!
//! The data are the nominal ARX L5 chain simulated here (semi-implicit Euler at 1 ms, sampled
//! every 20 ms): joint PD tracking of smooth sinusoids with gravity compensation
//! (`τ = K_p (q_ref − q) − K_d q̇ + g(q)`, so the torque is a function of what every predictor
//! sees, NEXT's `[q, q̇, q_cmd − q]` included), the measured torque being the motor torque,
//! optionally under a constant tool force. The command carries q_ref and q̇_ref.

use std::collections::BTreeMap;
use std::path::PathBuf;

use copre_detector::baselines::dynamics::{DynamicsPredictor, NominalArchitecture};
use copre_detector::baselines::momentum::{MomentumPredictor, ObserverArchitecture};
use copre_detector::baselines::nominal::{JointFriction, default_gravity};
use copre_detector::calibrate::CalibrationRule;
use copre_detector::dataset::RunData;
use copre_detector::score::{Damping, weighted_force};
use copre_detector::{
    Method, MethodConfig, ModelArtifact, StreamingDetector, TorquePredictor, evaluate_run,
    train_method,
};
use copre_robot::math::Vector3;
use copre_robot::recording::RecordingMeta;
use copre_robot::{Chain, JointCommand, JointState, Sample, Wrench, models};

const SAMPLE_SECS: f64 = 0.02;
const SIM_SECS: f64 = 0.001;

/// Simulates `n` samples of the nominal ARX under PD tracking of run `seed`'s sinusoids, with a
/// constant tool force `force_n` (base frame).
fn simulate(chain: &Chain, seed: u64, n: usize, speed: f64, force_n: Vector3) -> Vec<Sample> {
    let d = chain.dof();
    let g = copre_robot::math::default_gravity();
    let home = [0.0, 1.2, 1.0, -0.3, 0.0, 0.0];
    let kp = [40.0, 60.0, 50.0, 15.0, 10.0, 8.0];
    let kd = [2.0, 3.0, 2.5, 0.6, 0.4, 0.3];
    let s = seed as f64;
    let reference = |t: f64| -> (Vec<f64>, Vec<f64>) {
        let mut q = vec![0.0; d];
        let mut qd = vec![0.0; d];
        for j in 0..d {
            let jf = j as f64;
            let w = speed * (0.9 + 0.23 * jf) * (1.0 + 0.15 * (1.7 * s + jf).sin());
            let a = 0.25 + 0.05 * ((s + jf) * 1.7).sin();
            let ph = 0.8 * s + 1.3 * jf;
            q[j] = home[j] + a * (w * t + ph).sin();
            qd[j] = a * w * (w * t + ph).cos();
        }
        (q, qd)
    };
    let (mut q, mut qd) = reference(0.0);
    let wrench = Wrench {
        force_n,
        torque_nm: Vector3::zeros(),
    };
    let per = (SAMPLE_SECS / SIM_SECS).round() as usize;
    let mut out = Vec::with_capacity(n);
    let mut t = 0.0;
    for k in 0..n * per {
        let (qr, qdr) = reference(t);
        let grav = chain.gravity_torques(&q, &g);
        let tau: Vec<f64> = (0..d)
            .map(|j| kp[j] * (qr[j] - q[j]) - kd[j] * qd[j] + grav[j])
            .collect();
        if k % per == 0 {
            out.push(Sample {
                state: JointState {
                    t_secs: t,
                    q_rad: q.clone(),
                    qd_rad_s: qd.clone(),
                    tau_nm: tau.clone(),
                },
                command: JointCommand {
                    qd_rad_s: qdr.clone(),
                    ..JointCommand::hold(qr.clone(), kp.to_vec(), kd.to_vec())
                },
            });
        }
        let qdd = chain
            .forward_dynamics(&q, &qd, &tau, &g, Some(&wrench))
            .unwrap();
        for ((qj, vj), aj) in q.iter_mut().zip(&mut qd).zip(qdd.iter()) {
            *vj += SIM_SECS * aj;
            *qj += SIM_SECS * *vj;
        }
        t += SIM_SECS;
    }
    out
}

fn run_data(chain: &Chain, name: &str, samples: Vec<Sample>) -> RunData {
    RunData {
        path: PathBuf::from(name),
        kind: Some("synthetic".into()),
        meta: RecordingMeta {
            robot: "arx_l5".into(),
            joint_names: chain.joint_names(),
            sample_period_secs: SAMPLE_SECS,
            producer: "methods test".into(),
            extra: BTreeMap::new(),
        },
        urdf_text: Some(chain.urdf_text().to_owned()),
        samples,
        bad_intervals: Vec::new(),
    }
}

/// Small, fast settings of every method (the paper's structure, smaller widths, few epochs).
fn small_config() -> MethodConfig {
    let d = MethodConfig::default();
    MethodConfig {
        train: copre_detector::TrainConfig {
            max_epochs: 3,
            patience: 3,
            d_model: 16,
            heads: 2,
            ff: 32,
            layers: 1,
            lr: 3e-3,
            ..d.train
        },
        next: copre_detector::baselines::next::NextSettings {
            hidden: 16,
            head: 16,
            history: Some(12),
            ..d.next
        },
        mlp_hidden: 32,
        gru: copre_detector::families::gru::GruSettings {
            hidden: 16,
            layers: 1,
        },
        ..d
    }
}

struct Data {
    chain: Chain,
    train: Vec<RunData>,
    val: Vec<RunData>,
    calib: Vec<RunData>,
}

fn data() -> &'static Data {
    static DATA: std::sync::OnceLock<Data> = std::sync::OnceLock::new();
    DATA.get_or_init(|| {
        let chain = models::arx_l5().unwrap();
        let zero = Vector3::zeros();
        let mk = |seed, n| simulate(&chain, seed, n, 1.5, zero);
        Data {
            train: (0..3)
                .map(|s| run_data(&chain, &format!("train{s}.mcap"), mk(s, 300)))
                .collect(),
            val: vec![run_data(&chain, "val.mcap", mk(10, 200))],
            calib: vec![run_data(&chain, "calib.mcap", mk(11, 160))],
            chain,
        }
    })
}

#[test]
fn every_method_round_trips_calibrates_and_streams_like_the_batch() {
    let f = data();
    let cfg = small_config();
    let dir = tempfile::tempdir().unwrap();
    for method in Method::ALL {
        let artifact = train_method(method, &f.train, &f.val, &cfg, &f.chain, &mut |_| {}).unwrap();
        assert_eq!(artifact.config.method, method);
        assert_eq!(artifact.config.aggregation, method.aggregation());
        let model_dir = dir.path().join(method.name());
        artifact.save(&model_dir).unwrap();
        let mut back = ModelArtifact::load(&model_dir).unwrap();
        assert_eq!(back.config, artifact.config, "{method}");
        let bits = |a: &ModelArtifact| {
            a.predictor
                .params()
                .map(|p| p.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>())
        };
        assert_eq!(bits(&back), bits(&artifact), "{method}");
        if method == Method::Copre {
            // A folder written before there were other methods has no `method` field.
            let cfg_path = model_dir.join(copre_detector::artifact::CONFIG_FILE);
            let mut json: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&cfg_path).unwrap()).unwrap();
            json.as_object_mut().unwrap().remove("method").unwrap();
            let old = dir.path().join("old-copre");
            artifact.save(&old).unwrap();
            std::fs::write(
                old.join(copre_detector::artifact::CONFIG_FILE),
                json.to_string(),
            )
            .unwrap();
            assert_eq!(ModelArtifact::load(&old).unwrap().config, artifact.config);
        }
        let set = vec![("synthetic".to_owned(), f.calib.iter().collect::<Vec<_>>())];
        back.calibrate(&f.chain, &set, CalibrationRule::ZeroAlarm)
            .unwrap();
        let samples = &f.val[0].samples;
        let batch = evaluate_run(&back, &f.chain, samples).unwrap();
        let mut stream = StreamingDetector::new(back.clone(), f.chain.clone()).unwrap();
        let streamed: Vec<_> = samples.iter().map(|s| stream.push(s).unwrap()).collect();
        assert_eq!(streamed, batch, "{method}");
        let span = back.config.window.span();
        assert!(
            batch[span - 1].score.is_some() && batch[span - 2].score.is_none(),
            "{method}"
        );
        assert!(
            batch.iter().flat_map(|o| o.score).all(f64::is_finite),
            "{method}"
        );
    }
}

/// The final-step torque RMSE (N·m) of a predictor on a run's windows, and the torque's RMS
/// about its mean there.
fn rmse_and_spread(p: &dyn TorquePredictor, run: &RunData) -> (f64, f64) {
    let span = p.window_spec().span();
    let ends: Vec<usize> = (span - 1..run.samples.len()).collect();
    let pred = p.predict_torque_batch(&run.samples, &ends).unwrap();
    let d = p.joints();
    let (mut se, mut n) = (0.0, 0.0);
    let mut mean = vec![0.0; d];
    for &t in &ends {
        for (m, tau) in mean.iter_mut().zip(&run.samples[t].state.tau_nm) {
            *m += tau / ends.len() as f64;
        }
    }
    let mut var = 0.0;
    for (k, &t) in ends.iter().enumerate() {
        for j in 0..d {
            let tau = run.samples[t].state.tau_nm[j];
            se += (tau - pred[k][j]).powi(2);
            var += (tau - mean[j]).powi(2);
            n += 1.0;
        }
    }
    ((se / n).sqrt(), (var / n).sqrt())
}

/// The learned predictors must explain most of the torque of unseen runs of the same dynamic:
/// RMSE at most 30 % of the torque's spread (a predictor of the mean scores 100 %) for the
/// families, which predict `x_{t_a} + Δ`; at most 50 % for NEXT, which predicts the torque from
/// scratch (no anchor state) and, with this test's 16-unit LSTM and 15 epochs, reached 37 %.
#[test]
fn the_learned_predictors_learn_the_simulated_arm() {
    let f = data();
    let mut cfg = small_config();
    cfg.train.max_epochs = 15;
    cfg.train.patience = 15;
    cfg.train.batch_size = 32;
    let mut report = Vec::new();
    for method in [Method::Next, Method::Gru, Method::Mlp, Method::Ridge] {
        let start = std::time::Instant::now();
        let a = train_method(method, &f.train, &f.val, &cfg, &f.chain, &mut |_| {}).unwrap();
        let (rmse, spread) = rmse_and_spread(&a.predictor, &f.calib[0]);
        let secs = start.elapsed().as_secs_f64();
        eprintln!("{method}: RMSE {rmse:.4} N·m, torque spread {spread:.4} N·m, {secs:.1} s");
        report.push((method, rmse, spread));
    }
    for (method, rmse, spread) in report {
        let bound = if method == Method::Next { 0.5 } else { 0.3 };
        assert!(
            rmse < bound * spread,
            "{method}: RMSE {rmse:.4} N·m vs torque spread {spread:.4} N·m"
        );
    }
}

/// On a slow simulated motion under a constant tool force f, the momentum observer's residual
/// `−r` and the inverse-dynamics residual both equal `−Jᵀf` after the window (1 s, 20 observer
/// time constants), within 3 % of ‖Jᵀf‖ plus 5 mN·m, and the unweighted fit gives `−f` within
/// 5 % of ‖f‖. (The error sources: trapezoidal integration at 20 ms, the 0.1 s filter's lag on
/// q̈ times M, the 1 ms integration of the simulation.)
#[test]
fn the_model_based_baselines_recover_a_known_tool_force() {
    let chain = models::arx_l5().unwrap();
    let force = Vector3::new(3.0, -2.0, 4.0);
    let samples = simulate(&chain, 3, 200, 0.6, force);
    let none = vec![JointFriction::NONE; 6];
    let mut observer = MomentumPredictor::new(
        ObserverArchitecture {
            joints: 6,
            history: 51,
            gain_per_s: 20.0,
            friction: none.clone(),
            gravity_m_s2: default_gravity(),
        },
        &chain,
    )
    .unwrap();
    let dynamics = DynamicsPredictor::new(
        NominalArchitecture {
            joints: 6,
            history: 51,
            filter_tau_secs: 0.1,
            friction: none,
            gravity_m_s2: default_gravity(),
        },
        &chain,
    )
    .unwrap();
    let ends: Vec<usize> = (60..200).step_by(7).collect();
    let by_dynamics = dynamics.predict_torque_batch(&samples, &ends).unwrap();
    for (k, &t) in ends.iter().enumerate() {
        let s = &samples[t];
        let j = chain.jacobian_translational(&s.state.q_rad);
        let jtf: Vec<f64> = (j.transpose() * force).iter().copied().collect();
        let scale: f64 = jtf.iter().map(|v| v * v).sum::<f64>().sqrt();
        let observed = observer.predict_torque_one(&samples[..=t]).unwrap();
        for (name, tau_hat) in [("observer", &observed), ("dynamics", &by_dynamics[k])] {
            let r: Vec<f64> = s
                .state
                .tau_nm
                .iter()
                .zip(tau_hat)
                .map(|(m, e)| m - e)
                .collect();
            let err: f64 = r
                .iter()
                .zip(&jtf)
                .map(|(a, b)| (a + b).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                err < 0.03 * scale + 0.005,
                "{name} at {t}: ‖r + Jᵀf‖ = {err:.4}, ‖Jᵀf‖ = {scale:.3}"
            );
            let f_hat = weighted_force(&j, &r, &[1.0; 6], Damping::default());
            assert!(
                (f_hat + force).norm() < 0.05 * force.norm(),
                "{name} at {t}: f̂ = {f_hat:?}"
            );
        }
    }
}

/// Trains every method on the train/validation roles of a recording folder named by the
/// environment variable `COPRE_METHODS_DATA` (for example a `copre sim record --profile quick`
/// folder), saves and reloads each model and prints the training time. A measurement, not a
/// CI test: `cargo test --release -p copre_detector --test it -- --ignored --nocapture
/// methods::train_every_method_on_a_recording_folder`.
#[test]
#[ignore = "needs a recording folder in COPRE_METHODS_DATA"]
fn train_every_method_on_a_recording_folder() {
    use copre_detector::dataset::{Role, resolve_inputs};
    let dir = PathBuf::from(std::env::var("COPRE_METHODS_DATA").unwrap());
    let (mut train, mut val) = (Vec::new(), Vec::new());
    for (path, role, kind) in resolve_inputs(&[dir]).unwrap() {
        match role {
            Some(Role::Train) => train.push(RunData::read(&path, kind).unwrap()),
            Some(Role::Validation) => val.push(RunData::read(&path, kind).unwrap()),
            _ => {}
        }
    }
    let robot = &train[0].meta.robot;
    let chain = if robot.starts_with("g1") {
        models::g1_right_arm().unwrap()
    } else {
        models::arx_l5().unwrap()
    };
    let mut cfg = MethodConfig::default();
    if let Ok(e) = std::env::var("COPRE_METHODS_EPOCHS") {
        cfg.train.max_epochs = e.parse().unwrap();
    }
    let out = tempfile::tempdir().unwrap();
    for method in Method::ALL {
        let start = std::time::Instant::now();
        let a = train_method(method, &train, &val, &cfg, &chain, &mut |_| {}).unwrap();
        let secs = start.elapsed().as_secs_f64();
        let s = &a.config.training;
        a.save(&out.path().join(method.name())).unwrap();
        ModelArtifact::load(&out.path().join(method.name())).unwrap();
        eprintln!(
            "{method}: {secs:.1} s, {} train windows, {} epochs (best {}), val loss {:.4}",
            s.train_windows, s.epochs, s.best_epoch, s.best_val_loss
        );
    }
}

/// Regression: one torque of 1e39 in a training log made the loss infinite, training went on to
/// its last epoch and returned a model with `best validation loss inf`, which was saved and
/// could not be read back (`invalid type: null`). Training now stops at the first non-finite
/// loss with [`copre_detector::Error::Diverged`] naming the epoch, so nothing is saved; the
/// shared epoch loop of the other learned families does the same.
#[test]
fn a_diverging_training_stops_naming_the_epoch() {
    let f = data();
    let mut train = f.train.clone();
    train[0].samples[40].state.tau_nm[1] = 1e39;
    for method in [Method::Copre, Method::Mlp] {
        let e = train_method(
            method,
            &train,
            &f.val,
            &small_config(),
            &f.chain,
            &mut |_| {},
        )
        .unwrap_err();
        assert!(
            matches!(e, copre_detector::Error::Diverged { epoch: 1, .. }),
            "{method}: {e:?}"
        );
        assert!(e.to_string().contains("epoch 1"), "{e}");
    }
}

/// Regression: `--epochs 0` trained nothing and wrote the initial weights as a model. The epoch
/// loops now refuse `max_epochs` = 0 naming the field.
#[test]
fn zero_epochs_are_refused() {
    let f = data();
    let mut cfg = small_config();
    cfg.train.max_epochs = 0;
    for method in [Method::Copre, Method::Mlp, Method::Next] {
        let e = train_method(method, &f.train, &f.val, &cfg, &f.chain, &mut |_| {}).unwrap_err();
        assert!(
            matches!(
                e,
                copre_detector::Error::InvalidConfig {
                    field: "max_epochs",
                    ..
                }
            ),
            "{method}: {e:?}"
        );
    }
}
