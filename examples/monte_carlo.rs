//! Monte Carlo over the sand scenario on every core (rayon): randomised sand strips, speeds,
//! nominal-model errors and sensor noise, each case run with and without the algorithm.
//! Prints the distribution of the reduction of the largest lateral deviation (without and
//! with a calibration of the torque-difference offset on the cement before the strip), the
//! runs per second, and the scaling from 1 thread to all.
//!
//! ```sh
//! cargo run --release --example monte_carlo               # 15,000 runs (5,000 cases)
//! cargo run --release --example monte_carlo -- --runs 2000
//! ```

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_observer::sim::{Ground, Patch, Scenario, SensorParams};

/// Case `k`'s scenario and map, drawn from its own seeded stream (the same on any thread).
fn case(k: u64) -> (Scenario, Patch) {
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    let mut sc = Scenario::platform();
    sc.speed = rng.random_range(0.15..0.3);
    sc.sensors = SensorParams {
        counts_per_rev: [4096, 16384, 65536][rng.random_range(0..3)],
        current_noise: rng.random_range(1e-3..20e-3),
        seed: k,
        ..SensorParams::default()
    };
    // the controller's nominal motors: every constant of each off by up to ±20 %
    for m in &mut sc.controller.motors {
        *m = m.map(|x| x * rng.random_range(0.8..1.2));
    }
    // the strip starts after 0.6 m, so 1.0–1.6 s (0.3–0.4 m at 0.3 m/s) is on cement
    let from = rng.random_range(0.6..1.2);
    let len = rng.random_range(0.5..2.0);
    let map = if rng.random_bool(0.5) {
        Patch::left_strip(Ground::CEMENT, Ground::SAND, from, from + len)
    } else {
        Patch::right_strip(Ground::CEMENT, Ground::SAND, from, from + len)
    };
    (sc, map)
}

/// The reduction of max|y| for case `k`, without and with calibration (three runs).
fn reduction(k: u64) -> (f64, f64) {
    let (sc, map) = case(k);
    let max_y = |s: Scenario| s.run(&map, false).map(|r| r.metrics.max_lateral_m);
    let without = max_y(Scenario {
        correction: false,
        ..sc
    });
    let with = max_y(sc);
    let calibrated = max_y(Scenario {
        calibration: Some((1.0, 1.6)),
        ..sc
    });
    match (without, with, calibrated) {
        (Ok(a), Ok(b), Ok(c)) => (a / b.max(1e-6), a / c.max(1e-6)),
        _ => (f64::NAN, f64::NAN),
    }
}

fn timed(threads: usize, cases: u64) -> (Vec<(f64, f64)>, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let t = Instant::now();
    let r: Vec<(f64, f64)> = pool.install(|| (0..cases).into_par_iter().map(reduction).collect());
    (r, t.elapsed().as_secs_f64())
}

fn summary(label: &str, mut r: Vec<f64>) {
    let failed = r.iter().filter(|x| x.is_nan()).count();
    r.retain(|x| !x.is_nan());
    r.sort_by(f64::total_cmp);
    let q = |p: f64| r[((r.len() - 1) as f64 * p).round() as usize];
    println!(
        "{label}: reduction of the largest lateral deviation 10 % {:.1}x, median {:.1}x, 90 % {:.1}x; better than without in {:.1} % of cases, at least 5x in {:.1} %; {failed} refused",
        q(0.1),
        q(0.5),
        q(0.9),
        100.0 * r.iter().filter(|&&x| x > 1.0).count() as f64 / r.len() as f64,
        100.0 * r.iter().filter(|&&x| x >= 5.0).count() as f64 / r.len() as f64
    );
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut runs = 15_000u64;
    while let Some(a) = args.next() {
        if a == "--runs" {
            runs = args.next().and_then(|s| s.parse().ok()).expect("--runs N");
        }
    }
    let cases = (runs / 3).max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let probe = cases.min(300);
    let (_, t1) = timed(1, probe);
    let (_, tn) = timed(cores, probe);
    println!(
        "scaling on {probe} cases ({} runs): 1 thread {:.0} runs/s, {cores} threads {:.0} runs/s ({:.2}x)",
        3 * probe,
        3.0 * probe as f64 / t1,
        3.0 * probe as f64 / tn,
        t1 / tn
    );
    let (r, t) = timed(cores, cases);
    println!(
        "{} runs ({cases} cases) in {t:.2} s on {cores} threads: {:.0} runs/s",
        3 * cases,
        3.0 * cases as f64 / t
    );
    summary("no calibration", r.iter().map(|x| x.0).collect());
    summary(
        "calibrated on cement, 1.0-1.6 s",
        r.iter().map(|x| x.1).collect(),
    );
}
