//! The observers' tuning rule ([`CutoffTuningParams::tune`]) against a brute-force search over
//! the cut-off G in the simulator, for four sensor qualities; and its dead band on uniform
//! cement.
//!
//! ```text
//! runs      Scenario::platform (0.3 m/s over 3 m, 1 kHz, Tustin rolling torque observers,
//!           correction on) with the sensors' CPR and σ_i set, on two maps: sand from
//!           x = 0.5 m to 2.5 m under the left wheel, and the same under the right wheel;
//!           noise seeds 101–104: 8 runs per cut-off
//! error     RMS of (estimate − true load torque) over both wheels after the first second
//!           (Metrics::torque_rms_error_nm), pooled over the 8 runs
//! search    20 cut-offs log-spaced from 1 to 316 rad/s; the best of them is "best G"
//! rule      the sensors and the nominal motor (Kt_n, J_n, B_n), and the torque signal from
//!           the scenario's physics, not from these runs: ΔT = r·N·(f_sand − f_cement)/n, two
//!           transitions per run shared by two observers over the window from 1 s to
//!           t_end = ramp/2 + distance/speed, so T_step = t_end − 1 s; no settling
//!           requirement, k = 3; nothing fitted
//! wheels    per wheel, the left strip, seed 101, 16384 counts/rev and 5 mA, at the grid's
//!           smallest G and at the rule's G
//! band      on uniform cement (seeds 201–204) with the rule's G and dead band δ: the
//!           measured σ of T̂_L − T̂_R after 1 s, and the share of samples with |T̂_L − T̂_R| > δ
//! ```
//!
//! Run with `cargo run --release --example tune_observer`; it fails if the rule's RMS error
//! is more than 10 % above the best G's for any sensor quality. Besides the printout it
//! writes into the output folder (`--out DIR`, default `target/tune_observer`): `search.csv`
//! (per sensor quality and cut-off the measured and predicted RMS error, N·m, the rule's G
//! marked), `summary.csv` (the first table) and `dead_band.csv` (the second).

use std::fmt::Write as _;
use std::path::PathBuf;

use terrain_observer::observer::{CutoffTuning, CutoffTuningParams};
use terrain_observer::sim::{Ground, Patch, Scenario, SensorParams, Uniform};
use terrain_observer::{Discretisation, Error};

mod cli;

/// The observers' tuning rule against a brute-force search over the cut-off G in the
/// simulator, for four sensor qualities, and its dead band on uniform cement.
#[derive(clap::Parser)]
#[command(name = "tune_observer", version)]
struct Args {
    /// Where search.csv, summary.csv and dead_band.csv go
    #[arg(long, value_name = "DIR", default_value = "target/tune_observer")]
    out: PathBuf,
}

/// (counts per revolution, current noise σ_i in A)
const QUALITIES: [(u32, f64); 4] = [(1024, 50e-3), (4096, 20e-3), (16384, 5e-3), (65536, 1e-3)];
const SEARCH_SEEDS: [u64; 4] = [101, 102, 103, 104];
const BAND_SEEDS: [u64; 4] = [201, 202, 203, 204];
/// The metric's window starts here, s.
const WINDOW_FROM: f64 = 1.0;

fn scenario(cpr: u32, sigma: f64, seed: u64, cutoff: f64) -> Scenario {
    let mut s = Scenario::platform();
    s.sensors = SensorParams {
        counts_per_rev: cpr,
        current_noise: sigma,
        seed,
        ..SensorParams::default()
    };
    s.controller.observer.cutoff = cutoff;
    s
}

/// The rule's inputs for a sensor quality on the platform scenario.
fn rule(cpr: u32, sigma: f64) -> CutoffTuningParams<f64> {
    let s = Scenario::platform();
    let motor = s.controller.motors[0];
    let wheel = s.controller.geometry.wheel;
    let step = wheel.radius
        * s.robot.normal_load()
        * (Ground::SAND.rolling_resistance - Ground::CEMENT.rolling_resistance)
        / wheel.gear_ratio;
    let t_end = s.ramp_time / 2.0 + s.distance / s.speed;
    CutoffTuningParams {
        sample_time: s.controller.sample_time,
        counts_per_rev: cpr,
        encoder_ratio: 1.0,
        current_noise: sigma,
        torque_constant: motor.torque_constant,
        inertia: motor.inertia,
        viscous_friction: motor.viscous_friction,
        method: s.controller.observer.method,
        torque_step: step,
        step_interval: t_end - WINDOW_FROM,
        settling_time: None,
        band_factor: 3.0,
    }
}

/// The pooled RMS torque error over both wheels of the search runs at `cutoff`.
fn search_rms(cpr: u32, sigma: f64, cutoff: f64, maps: &[Patch]) -> Result<f64, Error> {
    let (mut sum, mut n) = (0.0, 0.0);
    for &seed in &SEARCH_SEEDS {
        for map in maps {
            let m = scenario(cpr, sigma, seed, cutoff).run(map, false)?.metrics;
            sum += m.torque_rms_error_nm[0].powi(2) + m.torque_rms_error_nm[1].powi(2);
            n += 2.0;
        }
    }
    Ok((sum / n).sqrt())
}

/// On uniform cement with the rule's G and δ: (σ of T̂_L − T̂_R, share outside ±δ).
fn band_check(cpr: u32, sigma: f64, tuned: &CutoffTuning<f64>) -> Result<(f64, f64), Error> {
    let (mut s1, mut s2, mut out, mut n) = (0.0, 0.0, 0.0, 0.0);
    for &seed in &BAND_SEEDS {
        let mut s = scenario(cpr, sigma, seed, tuned.observer.cutoff);
        s.controller.torque.dead_band = tuned.dead_band;
        let r = s.run(&Uniform(Ground::CEMENT), true)?;
        for row in r.trace.iter().filter(|r| r.t_s > WINDOW_FROM) {
            let d = row.left_torque_est_nm - row.right_torque_est_nm;
            s1 += d;
            s2 += d * d;
            if d.abs() > tuned.dead_band {
                out += 1.0;
            }
            n += 1.0;
        }
    }
    let mean = s1 / n;
    Ok(((s2 / n - mean * mean).sqrt(), out / n))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    assert_eq!(
        Scenario::platform().controller.observer.method,
        Discretisation::Tustin
    );
    let maps = [
        Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5),
        Patch::right_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5),
    ];
    let grid: Vec<f64> = (0..20).map(|k| 10f64.powf(k as f64 * 2.5 / 19.0)).collect();
    let r0 = rule(16384, 5e-3);
    println!(
        "torque signal: ΔT = {:.2} mN·m, T_step = {:.2} s",
        r0.torque_step * 1e3,
        r0.step_interval
    );
    let bar = cli::progress((QUALITIES.len() * (grid.len() + 2)) as u64, "tune_observer");
    let mut search = String::from(
        "counts_per_rev,current_noise_a,cutoff_rad_s,rms_measured_nm,rms_predicted_nm,rule\n",
    );
    let mut summary = Vec::new();
    for (cpr, sigma) in QUALITIES {
        let p = rule(cpr, sigma);
        let tuned = p.tune()?;
        let g_rule = tuned.observer.cutoff;
        bar.suspend(|| {
            println!("\nCPR {cpr}, σ_i = {} mA", sigma * 1e3);
            println!("  G (rad/s)   RMS measured (mN·m)   RMS predicted (mN·m)");
        });
        let mut best = (f64::NAN, f64::INFINITY);
        for &g in &grid {
            let rms = search_rms(cpr, sigma, g, &maps)?;
            bar.inc(1);
            if rms < best.1 {
                best = (g, rms);
            }
            let predicted = p.predict(g)?.rms_error;
            let _ = writeln!(search, "{cpr},{sigma},{g},{rms},{predicted},false");
            bar.suspend(|| println!("  {g:9.2}   {:19.3}   {:20.3}", rms * 1e3, predicted * 1e3));
        }
        let rule_rms = search_rms(cpr, sigma, g_rule, &maps)?;
        bar.inc(1);
        let _ = writeln!(
            search,
            "{cpr},{sigma},{g_rule},{rule_rms},{},true",
            tuned.prediction.rms_error
        );
        bar.suspend(|| {
            println!(
                "  {g_rule:9.2}   {:19.3}   {:20.3}   (the rule)",
                rule_rms * 1e3,
                tuned.prediction.rms_error * 1e3
            )
        });
        let (sd, outside) = band_check(cpr, sigma, &tuned)?;
        bar.inc(1);
        summary.push((cpr, sigma, tuned, best, rule_rms, sd, outside));
    }
    bar.finish_and_clear();

    println!(
        "\n| CPR | σ_i (mA) | best G (rad/s) | best RMS (mN·m) | rule's G (rad/s) | \
         rule's RMS (mN·m) | ratio | within 10 % | predicted RMS (mN·m) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut table = String::from(
        "counts_per_rev,current_noise_a,best_cutoff_rad_s,best_rms_nm,rule_cutoff_rad_s,rule_rms_nm,ratio,within_10_percent,predicted_rms_nm\n",
    );
    let mut all_within = true;
    for (cpr, sigma, tuned, best, rule_rms, _, _) in &summary {
        let ratio = rule_rms / best.1;
        let within = ratio <= 1.1;
        all_within &= within;
        let _ = writeln!(
            table,
            "{cpr},{sigma},{},{},{},{rule_rms},{ratio},{within},{}",
            best.0, best.1, tuned.observer.cutoff, tuned.prediction.rms_error
        );
        println!(
            "| {cpr} | {} | {:.2} | {:.3} | {:.2} | {:.3} | {ratio:.3} | {} | {:.3} |",
            sigma * 1e3,
            best.0,
            best.1 * 1e3,
            tuned.observer.cutoff,
            rule_rms * 1e3,
            if within { "yes" } else { "no" },
            tuned.prediction.rms_error * 1e3
        );
    }
    println!(
        "\n| CPR | σ_i (mA) | rule's G (rad/s) | settling (s) | σ_Δ predicted (mN·m) | \
         σ_Δ on cement (mN·m) | δ = 3σ_Δ (mN·m) | share outside ±δ |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut band = String::from(
        "counts_per_rev,current_noise_a,rule_cutoff_rad_s,settling_time_s,difference_noise_predicted_nm,difference_noise_on_cement_nm,dead_band_nm,share_outside\n",
    );
    for (cpr, sigma, tuned, _, _, sd, outside) in &summary {
        let _ = writeln!(
            band,
            "{cpr},{sigma},{},{},{},{sd},{},{outside}",
            tuned.observer.cutoff,
            tuned.prediction.settling_time,
            tuned.prediction.difference_noise,
            tuned.dead_band
        );
        println!(
            "| {cpr} | {} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} % |",
            sigma * 1e3,
            tuned.observer.cutoff,
            tuned.prediction.settling_time,
            tuned.prediction.difference_noise * 1e3,
            sd * 1e3,
            tuned.dead_band * 1e3,
            outside * 100.0
        );
    }
    let (cpr, sigma) = (16384, 5e-3);
    let g_rule = rule(cpr, sigma).tune()?.observer.cutoff;
    println!(
        "\nper wheel, sand strip under the left wheel, seed {}, CPR {cpr}, σ_i = 5 mA:",
        SEARCH_SEEDS[0]
    );
    for g in [grid[0], g_rule] {
        let m = scenario(cpr, sigma, SEARCH_SEEDS[0], g)
            .run(&maps[0], false)?
            .metrics;
        println!(
            "  G = {g:.2} rad/s: RMS error sand wheel {:.3} mN·m, cement wheel {:.3} mN·m",
            m.torque_rms_error_nm[0] * 1e3,
            m.torque_rms_error_nm[1] * 1e3
        );
    }
    std::fs::create_dir_all(&args.out)?;
    std::fs::write(args.out.join("search.csv"), search)?;
    std::fs::write(args.out.join("summary.csv"), table)?;
    std::fs::write(args.out.join("dead_band.csv"), band)?;
    eprintln!(
        "search.csv, summary.csv and dead_band.csv written to {}",
        args.out.display()
    );
    assert!(
        all_within,
        "the rule's RMS error is more than 10 % above the best G's"
    );
    Ok(())
}
