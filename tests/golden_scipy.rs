//! The crate against scipy: `cont2discrete` for both Table 1 motors (all four methods, two
//! sample times) and the exact continuous step response. Data: `tests/data/cont2discrete.json`,
//! written by `tests/data/gen_golden.py`.

use approx::assert_relative_eq;
use nalgebra::Matrix2;
use serde_json::Value;
use terrain_observer::{Discretisation, Motor, MotorParams};

fn golden() -> Value {
    serde_json::from_str(include_str!("data/cont2discrete.json")).unwrap()
}

fn mat(v: &Value) -> Matrix2<f64> {
    let e = |r: usize, c: usize| v[r][c].as_f64().unwrap();
    Matrix2::new(e(0, 0), e(0, 1), e(1, 0), e(1, 1))
}

fn scipy_name(m: Discretisation) -> &'static str {
    match m {
        Discretisation::ZeroOrderHold => "zoh",
        Discretisation::Tustin => "bilinear",
        Discretisation::ForwardEuler => "euler",
        Discretisation::BackwardEuler => "backward_diff",
    }
}

fn motors() -> [(&'static str, MotorParams<f64>); 2] {
    [
        ("paper_motor_1", MotorParams::paper_motor_1()),
        ("paper_motor_2", MotorParams::paper_motor_2()),
    ]
}

#[test]
fn presets_are_the_parameters_the_golden_data_were_made_for() {
    let g = golden();
    for (name, p) in motors() {
        let m = &g["motors"][name];
        assert_eq!(p.resistance, m["R"].as_f64().unwrap());
        assert_eq!(p.inductance, m["L"].as_f64().unwrap());
        assert_eq!(p.back_emf_constant, m["Kv"].as_f64().unwrap());
        assert_eq!(p.torque_constant, m["Kt"].as_f64().unwrap());
        assert_eq!(p.viscous_friction, m["B"].as_f64().unwrap());
        assert_eq!(p.coulomb_friction, m["C"].as_f64().unwrap());
        assert_eq!(p.inertia, m["J"].as_f64().unwrap());
    }
}

/// All 16 discrete models match scipy to 1e-12 relative (entries that scipy gives as exact
/// zeros to 1e-15 absolute).
#[test]
fn every_method_matches_scipy_cont2discrete_to_1e_12() {
    let g = golden();
    let mut worst = 0.0_f64;
    for (name, p) in motors() {
        for ts in ["0.001", "0.0001"] {
            for method in Discretisation::ALL {
                let d = p
                    .continuous()
                    .discretise(ts.parse().unwrap(), method)
                    .unwrap();
                let r = &g["discrete"][name][ts][scipy_name(method)];
                for (ours, key) in [(d.a, "Ad"), (d.b, "Bd"), (d.c, "Cd"), (d.d, "Dd")] {
                    let theirs = mat(&r[key]);
                    assert_relative_eq!(ours, theirs, epsilon = 1e-15, max_relative = 1e-12);
                    for (o, t) in ours.iter().zip(theirs.iter()) {
                        if *t != 0.0 {
                            worst = worst.max(((o - t) / t).abs());
                        }
                    }
                }
            }
        }
    }
    // the figure quoted in docs/models.md
    assert!(worst < 1e-12, "worst relative difference {worst:e}");
}

/// Stepping the ZOH model reproduces the exact continuous solution (scipy's `expm` of the
/// augmented matrix) at 10 ms, 50 ms and 200 ms.
#[test]
fn zoh_step_response_is_the_exact_continuous_solution() {
    let g = golden();
    let times: Vec<f64> = g["step"]["t"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    for (name, p) in motors() {
        for ts in [1e-3, 1e-4] {
            let mut m = Motor::new(p, ts, Discretisation::ZeroOrderHold).unwrap();
            let mut k = 0usize;
            for (j, &t) in times.iter().enumerate() {
                let target = (t / ts).round() as usize;
                while k < target {
                    m.step(12.0, 0.05).unwrap();
                    k += 1;
                }
                let x = &g["step"][name][j];
                assert_relative_eq!(
                    m.state().current,
                    x[0].as_f64().unwrap(),
                    max_relative = 1e-11
                );
                assert_relative_eq!(
                    m.state().speed,
                    x[1].as_f64().unwrap(),
                    max_relative = 1e-11
                );
            }
        }
    }
}

#[test]
fn the_closed_form_steady_state_is_reached() {
    for (_, p) in motors() {
        let mut m = Motor::new(p, 1e-4, Discretisation::ZeroOrderHold).unwrap();
        for _ in 0..20_000 {
            m.step(12.0, 0.05).unwrap();
        }
        let ss = m.steady_state(12.0, 0.05);
        assert_relative_eq!(m.state().current, ss.current, max_relative = 1e-12);
        assert_relative_eq!(m.state().speed, ss.speed, max_relative = 1e-12);
    }
}
