//! exploration
use terrain_observer::observer::CutoffTuningParams;
use terrain_observer::sim::{Ground, Patch, Scenario, SensorParams, TerrainMap, Uniform};
use terrain_observer::{Discretisation, Geometry};

fn scenario(cpr: u32, sigma: f64, seed: u64, g: f64) -> Scenario {
    let mut s = Scenario::platform();
    s.sensors = SensorParams {
        counts_per_rev: cpr,
        current_noise: sigma,
        seed,
        ..SensorParams::default()
    };
    s.controller.observer.cutoff = g;
    s
}

/// mean-square error over both wheels from t0 on, and the error's parts
fn mse(s: &Scenario, map: &dyn TerrainMap, t0: f64) -> (f64, f64) {
    let r = s.run(map, true).unwrap();
    let (mut e2, mut n) = (0.0, 0usize);
    for row in r.trace.iter().filter(|r| r.t_s >= t0) {
        e2 += (row.left_torque_est_nm - row.left_torque_true_nm).powi(2)
            + (row.right_torque_est_nm - row.right_torque_true_nm).powi(2);
        n += 2;
    }
    let m = r.metrics.torque_rms_error_nm;
    (e2 / n as f64, 0.5 * (m[0] * m[0] + m[1] * m[1]))
}

fn main() {
    let geo = Geometry::<f64>::platform();
    let p = Scenario::platform();
    let normal = p.robot.normal_load();
    let dt = geo.wheel.radius
        * normal
        * (Ground::SAND.rolling_resistance - Ground::CEMENT.rolling_resistance)
        / geo.wheel.gear_ratio;
    println!("dT = {dt:e}");
    let motor = p.controller.motors[0];
    let maps: Vec<Box<dyn TerrainMap>> = vec![
        Box::new(Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5)),
        Box::new(Patch::right_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5)),
    ];
    let t0 = 1.0;
    let t_step = 9.25;
    for (cpr, sigma) in [(4096u32, 20e-3), (16384, 5e-3), (65536, 1e-3)] {
        let rule = CutoffTuningParams {
            sample_time: 1e-3,
            counts_per_rev: cpr,
            encoder_ratio: 1.0,
            current_noise: sigma,
            torque_constant: motor.torque_constant,
            inertia: motor.inertia,
            viscous_friction: motor.viscous_friction,
            method: Discretisation::Tustin,
            torque_step: dt,
            step_interval: t_step,
            settling_time: None,
            band_factor: 3.0,
        };
        let tuned = rule.tune().unwrap();
        println!(
            "CPR {cpr} σ {sigma}: rule G = {:.2}, δ = {:.2e}",
            tuned.observer.cutoff, tuned.dead_band
        );
        let mut grid: Vec<f64> = (0..20).map(|k| 10f64.powf(k as f64 * 2.5 / 19.0)).collect();
        grid.push(tuned.observer.cutoff);
        for g in grid {
            let (mut a, mut b, mut u) = (0.0, 0.0, 0.0);
            for seed in [11, 12] {
                for map in &maps {
                    let (x, y) = mse(&scenario(cpr, sigma, seed, g), map.as_ref(), t0);
                    a += x / 4.0;
                    b += y / 4.0;
                }
                u += mse(
                    &scenario(cpr, sigma, seed, g),
                    &Uniform(Ground::CEMENT),
                    2.0,
                )
                .0 / 2.0;
            }
            let pr = rule.predict(g).unwrap();
            println!(
                "G {g:8.2}  rms {:.3e}  metric {:.3e}  pred {:.3e} (noise {:.3e} lag {:.3e})  cement rms {:.3e}",
                a.sqrt(),
                b.sqrt(),
                pr.rms_error,
                pr.estimate_noise,
                pr.lag_rms,
                u.sqrt()
            );
        }
    }
}
