//! What the examples share: the parameters file, the figures' font and axis ranges, and the
//! robustness studies' draw of the conditions (a module of the examples, not an example of
//! its own).

#![allow(dead_code)] // each example uses what it needs

use std::fs;
use std::path::Path;

use plotters::style::FontStyle;
use rand::Rng;
use terrain_observer::DriveParams;
use terrain_observer::sim::{Ground, SensorParams};

/// The `p` quantile of sorted values (the nearest rank).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Prints which of the parts `names` a study takes exactly (`given`, in the same order), if
/// any: `exact (not drawn): motors, sensors`.
pub fn print_exact(names: &[&str], given: &[bool]) {
    let exact: Vec<&str> = names
        .iter()
        .zip(given)
        .filter_map(|(&n, &g)| g.then_some(n))
        .collect();
    if !exact.is_empty() {
        println!("exact (not drawn): {}", exact.join(", "));
    }
}

/// The studies' breakdown line: per band [lo, hi) the median reduction and the case count
/// `median(lo, hi)` gives, as `lo-hi<unit>: 2.0x (36)` with `decimals` on the bounds (`- (0)`
/// for a band without cases).
pub fn by_bands(
    bands: &[(f64, f64)],
    decimals: usize,
    unit: &str,
    median: impl Fn(f64, f64) -> (f64, usize),
) -> String {
    bands
        .iter()
        .map(|&(lo, hi)| {
            let (m, n) = median(lo, hi);
            if n == 0 {
                format!("{lo:.decimals$}-{hi:.decimals$}{unit}: - (0)")
            } else {
                format!("{lo:.decimals$}-{hi:.decimals$}{unit}: {m:.1}x ({n})")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A study's `--cases N` and `--first K` (defaults given) and which of the switches `flags`
/// were given, or a usage error naming `name`.
pub fn study_args(name: &str, cases: u64, first: u64, flags: &[&str]) -> (u64, u64, Vec<bool>) {
    study_args_from(std::env::args().collect(), name, cases, first, flags)
}

/// [`study_args`] from `args` (the program's name first).
pub fn study_args_from(
    args: Vec<String>,
    name: &str,
    cases: u64,
    first: u64,
    flags: &[&str],
) -> (u64, u64, Vec<bool>) {
    let mut args = args.into_iter().skip(1);
    let (mut cases, mut first) = (cases, first);
    let mut given = vec![false; flags.len()];
    while let Some(a) = args.next() {
        match a.as_str() {
            "--cases" => cases = args.next().and_then(|s| s.parse().ok()).expect("--cases N"),
            "--first" => first = args.next().and_then(|s| s.parse().ok()).expect("--first K"),
            flag => match flags.iter().position(|f| *f == flag) {
                Some(i) => given[i] = true,
                None => panic!("usage: {name} [--cases N] [--first K] {}", flags.join(" ")),
            },
        }
    }
    (cases, first, given)
}

/// What a robustness study draws for a case besides the robot: the speed, the sensors and
/// the grounds.
#[derive(Debug, Clone, Copy)]
pub struct Conditions {
    /// The speed reference, m/s: 0.15–0.3.
    pub speed: f64,
    /// 4096, 16384 or 65536 counts per revolution, 1–20 mA of current noise, the noise seeded
    /// with the case's seed.
    pub sensors: SensorParams,
    /// The sand: f 0.15–0.35, c1 0.4–0.7, c2 2–8.
    pub sand: Ground,
    /// The cement: f 0.01–0.03.
    pub cement: Ground,
}

impl Conditions {
    /// Draws them from `rng`, in this order, for the case `seed`.
    pub fn draw<R: Rng + ?Sized>(rng: &mut R, seed: u64) -> Self {
        let speed = rng.random_range(0.15..0.3);
        let sensors = SensorParams {
            counts_per_rev: [4096, 16384, 65536][rng.random_range(0..3)],
            current_noise: rng.random_range(1e-3..20e-3),
            seed,
            ..SensorParams::default()
        };
        let sand = Ground {
            rolling_resistance: rng.random_range(0.15..0.35),
            c1: rng.random_range(0.4..0.7),
            c2: rng.random_range(2.0..8.0),
            ..Ground::SAND
        };
        let cement = Ground {
            rolling_resistance: rng.random_range(0.01..0.03),
            ..Ground::CEMENT
        };
        Self {
            speed,
            sensors,
            sand,
            cement,
        }
    }
}

/// A parameters file: `DriveParams<f64>` as JSON, validated.
pub fn load_params(path: &Path) -> Result<DriveParams<f64>, String> {
    let text =
        fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let p: DriveParams<f64> = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a parameters file: {e}", path.display()))?;
    p.validate()
        .map_err(|e| format!("{}: refused setting: {e}", path.display()))?;
    Ok(p)
}

/// Registers DejaVu Sans, embedded by the `dejavu` crate, as plotters' "sans-serif", so the
/// figures do not depend on the machine's fonts.
pub fn register_font() -> Result<(), &'static str> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "the embedded DejaVu Sans font could not be parsed")
}

/// The range of `values` with 5 % of it as a margin on each side.
pub fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}
