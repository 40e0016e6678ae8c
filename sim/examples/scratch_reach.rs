use copre_robot::math::{Isometry3, Vector3, UnitQuaternion};
use copre_robot::models::{arx_l5, g1_right_arm};
use copre_sim::ik::{IkConfig, IkSolver};
use nalgebra::{Matrix3, Rotation3};

fn rot_from_cols(x: Vector3, y: Vector3, z: Vector3) -> UnitQuaternion {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let robot = args.get(1).map(|s| s.as_str()).unwrap_or("arx");
    let chain = if robot == "arx" { arx_l5().unwrap() } else { g1_right_arm().unwrap() };
    let solver = IkSolver::new(&chain, IkConfig::default());
    let n = chain.dof();
    // seeds grid
    let lim = chain.limits();
    let mut seeds = Vec::new();
    let mut rng = 12345u64;
    for _ in 0..400 {
        let q: Vec<f64> = lim.joints.iter().map(|j| {
            rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
            let u = (rng % 10000) as f64 / 10000.0;
            let lo = j.lower_rad.max(-3.0); let hi = j.upper_rad.min(3.0);
            lo + u * (hi - lo)
        }).collect();
        seeds.push(q);
    }
    let tilts: Vec<f64> = args.get(2).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0.0, 10.0, 15.0, 20.0]);
    let zs: Vec<f64> = args.get(3).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0.03]);
    let xs: Vec<f64> = args.get(4).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0.25]);
    let y: f64 = args.get(5).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let sign: f64 = args.get(6).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    for &tilt_deg in &tilts {
        let th = tilt_deg.to_radians();
        // tool x pointing down with tips leading
        let (tx, ty, tz) = if robot == "arx" {
            let tx = Vector3::new(th.sin(), 0.0, -th.cos());
            let tz = Vector3::new(th.cos(), 0.0, th.sin());
            (tx, tz.cross(&tx), tz)
        } else {
            // hand x down, hand y = sign * push dir
            let tx = Vector3::new(th.sin(), 0.0, -th.cos());
            let tyv = Vector3::new(th.cos(), 0.0, th.sin()) * sign;
            (tx, tyv, tx.cross(&tyv))
        };
        let rot = rot_from_cols(tx, ty, tz);
        for &z in &zs {
            for &x in &xs {
                let target = Isometry3::from_parts(Vector3::new(x, y, z).into(), rot);
                let best = solver.solve_best_of(&target, &seeds, 1e-5, 1e-4);
                match best {
                    Some(s) => {
                        // follow the push path
                        let mut q = s.q_rad.clone();
                        let mut worst: f64 = 0.5;
                        let mut ok = true;
                        for k in 0..=40 {
                            let xx = x - 0.03 + 0.13 * k as f64 / 40.0;
                            let t = Isometry3::from_parts(Vector3::new(xx, y, z).into(), rot);
                            let s2 = solver.solve(&t, &q);
                            if !s2.within(1e-5, 1e-4) { ok = false; }
                            q = s2.q_rad;
                            worst = worst.min(solver.limit_margin(&q));
                        }
                        // lift path
                        for k in 0..=20 {
                            let zz = z + 0.1 * k as f64 / 20.0;
                            let t = Isometry3::from_parts(Vector3::new(x, y, zz).into(), rot);
                            let s2 = solver.solve(&t, &q);
                            if !s2.within(1e-5, 1e-4) { ok = false; }
                            q = s2.q_rad;
                            worst = worst.min(solver.limit_margin(&q));
                        }
                        println!("tilt {tilt_deg} z {z} x {x}: q {:?} margin {:.3} path ok {ok} worst margin {worst:.3}", s.q_rad.iter().map(|v| (v*1000.0).round()/1000.0).collect::<Vec<_>>(), solver.limit_margin(&s.q_rad));
                    }
                    None => println!("tilt {tilt_deg} z {z} x {x}: unreachable"),
                }
            }
        }
    }
    let _ = n;
}
