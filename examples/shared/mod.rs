//! What the examples share: the parameters file, the figures' font and axis ranges, and the
//! robustness studies' draw of the conditions (a module of the examples, not an example of
//! its own).

#![allow(dead_code)] // each example uses what it needs

use std::fs;
use std::path::Path;
use terrain_observer::sim::ground::slip_params;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrain_observer::DriveParams;
use terrain_observer::sim::{Ground, SensorParams, WheelScales};

/// The `p` quantile of sorted values (the nearest rank).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// A robustness study's first seed and the draws it can take exactly instead (its command
/// line's `--first`, `--ideal-motors`, `--ideal-drivers`, `--ideal-sensors`,
/// `--ideal-wheels`).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct StudyDraws {
    /// The first case (its seed); the cases are K, K+1, …
    #[arg(long, value_name = "K", default_value_t = 0,
          value_parser = clap::value_parser!(u64).range(..=u64::from(u32::MAX)))]
    pub first: u64,
    /// Take the motors as their datasheet instead of drawing them
    #[arg(long)]
    pub ideal_motors: bool,
    /// Take the drivers as exact instead of drawing them
    #[arg(long)]
    pub ideal_drivers: bool,
    /// Take the default sensors (16384 counts/rev, 5 mA) instead of drawing them
    #[arg(long)]
    pub ideal_sensors: bool,
    /// Take every plant wheel's radius and normal load as nominal instead of drawing them
    #[arg(long)]
    pub ideal_wheels: bool,
}

impl StudyDraws {
    /// Whether the motors, the drivers, the sensors and the wheels are taken exactly.
    pub fn exact(&self) -> [bool; 4] {
        [
            self.ideal_motors,
            self.ideal_drivers,
            self.ideal_sensors,
            self.ideal_wheels,
        ]
    }
}

/// The stream the studies draw the plant's wheels from for the case `seed`: the case's
/// seed on stream 1 of ChaCha8 (the case's other draws come from stream 0), so drawing the
/// wheels, or not, leaves every other draw what it was.
pub fn wheel_stream(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    rng
}

/// A plant's wheels as a real robot's differ from the nominal ones the controller assumes,
/// drawn from `rng` (a [`wheel_stream`]): per wheel, axle-major and left before right, its
/// normal-load factor uniform in [0.9, 1.1] (±10 %: an uneven load split), then its radius
/// factor uniform in [0.99, 1.01] (±1 %: tyre wear, tolerance).
pub fn draw_wheels<const N: usize, R: Rng + ?Sized>(rng: &mut R) -> WheelScales<N> {
    let mut w = WheelScales::NOMINAL;
    for k in 0..N {
        for s in 0..2 {
            w.normal_load_scale[k][s] = rng.random_range(0.9..=1.1);
            w.radius_scale[k][s] = rng.random_range(0.99..=1.01);
        }
    }
    w
}

/// One mode's row in a study's summary: the reductions' 10 %, median and 90 % quantiles;
/// the shares (%) of runs better than without the algorithm, at least 5x and at least 10x;
/// the runs lost; the drift on uniform cement (m), its median and 90 % quantile, and the
/// share (%) of cases no worse there than without (`cement_ok`, the caller's count).
pub struct ModeStats {
    /// The reductions' 10 %, median and 90 % quantiles.
    pub reductions: [f64; 3],
    /// The shares (%) above 1x, at least 5x and at least 10x.
    pub shares: [f64; 3],
    /// The runs that never arrive.
    pub lost: usize,
    /// The uniform-cement drift's median and 90 % quantile, m.
    pub cement: [f64; 2],
    /// The share (%) of cases no worse on cement than without the algorithm.
    pub cement_ok: f64,
}

impl ModeStats {
    /// The row of the reductions `r` (a lost run counted as 0x), `lost` runs lost, the
    /// uniform-cement drifts `cement` and their share no worse than without, `cement_ok`.
    pub fn of(mut r: Vec<f64>, lost: usize, mut cement: Vec<f64>, cement_ok: f64) -> Self {
        r.sort_by(f64::total_cmp);
        cement.sort_by(f64::total_cmp);
        let n = r.len() as f64;
        let share =
            |f: &dyn Fn(f64) -> bool| 100.0 * r.iter().filter(|&&x| f(x)).count() as f64 / n;
        Self {
            reductions: [quantile(&r, 0.1), quantile(&r, 0.5), quantile(&r, 0.9)],
            shares: [
                share(&|x| x > 1.0),
                share(&|x| x >= 5.0),
                share(&|x| x >= 10.0),
            ],
            lost,
            cement: [quantile(&cement, 0.5), quantile(&cement, 0.9)],
            cement_ok,
        }
    }

    /// The header of [`columns`](Self::columns) with the same widths.
    pub fn header(lost_width: usize, ok_width: usize) -> String {
        format!(
            "{:>6} {:>7} {:>6} {:>8} {:>6} {:>6} {:>lost_width$}   {:>13} {:>w$}",
            "10 %",
            "median",
            "90 %",
            "better",
            ">=5x",
            ">=10x",
            "lost",
            "cement med/90",
            "cement ok",
            w = ok_width + 1
        )
    }

    /// The printed columns after the row's labels, the lost runs `lost_width` wide and the
    /// cement share `ok_width`.
    pub fn columns(&self, lost_width: usize, ok_width: usize) -> String {
        let ([p10, med, p90], [b, f5, f10], [cm, c9]) = (self.reductions, self.shares, self.cement);
        format!(
            "{p10:>5.1}x {med:>6.1}x {p90:>5.1}x {b:>7.1}% {f5:>5.1}% {f10:>5.1}% {:>lost_width$}   {cm:>6.3}/{c9:<6.3} {:>ok_width$.1}%",
            self.lost, self.cement_ok
        )
    }

    /// The reductions' CSV fields: 10 %, median, 90 %, better, at least 5x, at least 10x.
    pub fn reduction_fields(&self) -> String {
        let [p10, med, p90] = self.reductions;
        let [b, f5, f10] = self.shares;
        format!("{p10},{med},{p90},{b},{f5},{f10}")
    }
}

/// The median of `r` and how many values it is over (NaN and 0 for none).
pub fn median_count(mut r: Vec<f64>) -> (f64, usize) {
    r.sort_by(f64::total_cmp);
    if r.is_empty() {
        (f64::NAN, 0)
    } else {
        (quantile(&r, 0.5), r.len())
    }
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
    mut median: impl FnMut(f64, f64) -> (f64, usize),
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

/// The studies' figures: plotters' result.
pub type Plot = Result<(), Box<dyn std::error::Error>>;

/// A panel of a study's figure.
pub type Panel<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Eight colours told apart in print and by most colour-blind readers (Okabe–Ito, with a
/// grey and a dark red beside them).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
    RGBColor(0, 0, 0),
    RGBColor(160, 20, 40),
    RGBColor(140, 200, 60),
];

/// The smallest reduction the figures show: a run that never arrives (0x) sits there.
pub const FLOOR: f64 = 0.1;

/// The top of a log axis over `values`: the next power of ten above the largest.
pub fn decade_above(values: impl Iterator<Item = f64>) -> f64 {
    let hi = values.fold(1.0_f64, f64::max);
    10f64.powf(hi.log10().ceil().max(1.0))
}

/// Draws on `area` the empirical distribution (CDF) of each series' reductions: x the
/// reduction (log scale from [`FLOOR`], where the runs that never arrive sit, to `hi`), y
/// the share of cases with at most that reduction, a dashed line at 1x (no better than
/// without the algorithm).
pub fn cdf_panel(
    area: &Panel,
    caption: &str,
    hi: f64,
    series: &[(&str, Vec<f64>, RGBColor)],
) -> Plot {
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .margin_right(36)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d((FLOOR..hi).log_scale(), 0.0..100.0)?;
    c.configure_mesh()
        .x_desc("reduction of max|y| = max|y| without / with the algorithm (log scale; a run that never arrives: 0.1x)")
        .y_desc("cases with at most this reduction [%]")
        .x_label_formatter(&|x| format!("{x}x"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 16))
        .draw()?;
    c.draw_series(DashedLineSeries::new(
        [(1.0, 0.0), (1.0, 100.0)],
        6,
        4,
        BLACK.stroke_width(1),
    ))?;
    for (label, values, color) in series {
        let mut v: Vec<f64> = values.iter().map(|&x| x.clamp(FLOOR, hi)).collect();
        v.sort_by(f64::total_cmp);
        let n = v.len().max(1) as f64;
        let mut points = vec![(FLOOR, 0.0)];
        for (i, &x) in v.iter().enumerate() {
            points.push((x, 100.0 * i as f64 / n));
            points.push((x, 100.0 * (i + 1) as f64 / n));
        }
        points.push((hi, 100.0));
        let color = *color;
        c.draw_series(LineSeries::new(points, color.stroke_width(3)))?
            .label(*label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Draws on `area` each case's reduction (log scale from [`FLOOR`] to `hi`, a run that never
/// arrives at [`FLOOR`] as a cross) against the true slip of its sand over the slip the
/// traction model assumes (from 0 to `x_hi`), and per band [lo, hi) of that ratio its median
/// as a horizontal bar, listed with the band's cases in the upper right corner.
pub fn slip_panel(
    area: &Panel,
    caption: &str,
    (x_hi, hi): (f64, f64),
    cases: &[(f64, f64)],
    bands: &[(f64, f64)],
    color: RGBColor,
) -> Plot {
    let x_lo = 0.0;
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x_lo..x_hi, (FLOOR..hi).log_scale())?;
    c.configure_mesh()
        .x_desc("true slip / slip the preset sand's curve assumes")
        .y_desc("reduction of max|y| (log)")
        .y_label_formatter(&|y| format!("{y}x"))
        .x_label_formatter(&|x| format!("{x:.1}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 16))
        .draw()?;
    c.draw_series(DashedLineSeries::new(
        [(x_lo, 1.0), (x_hi, 1.0)],
        6,
        4,
        BLACK.stroke_width(1),
    ))?;
    for &(lo, _) in bands.iter().skip(1) {
        c.draw_series(std::iter::once(PathElement::new(
            vec![(lo, FLOOR), (lo, hi)],
            RGBColor(180, 180, 180).stroke_width(1),
        )))?;
    }
    c.draw_series(
        cases
            .iter()
            .filter(|c| c.1 >= FLOOR)
            .map(|&(x, y)| Circle::new((x, y.min(hi)), 3, color.mix(0.55).filled())),
    )?;
    c.draw_series(
        cases
            .iter()
            .filter(|c| c.1 < FLOOR)
            .map(|&(x, _)| Cross::new((x, FLOOR), 5, BLACK.stroke_width(2))),
    )?;
    let mut lines = vec!["band: median (cases)".to_string()];
    for &(lo, band_hi) in bands {
        let mut r: Vec<f64> = cases
            .iter()
            .filter(|c| c.0 >= lo && c.0 < band_hi)
            .map(|c| c.1)
            .collect();
        if r.is_empty() {
            continue;
        }
        r.sort_by(f64::total_cmp);
        let median = quantile(&r, 0.5);
        let m = median.clamp(FLOOR, hi);
        let (a, b) = (lo.max(x_lo), band_hi.min(x_hi));
        c.draw_series(std::iter::once(PathElement::new(
            vec![(a, m), (b, m)],
            BLACK.stroke_width(3),
        )))?;
        let band = if band_hi >= x_hi {
            format!("≥ {lo:.1}")
        } else {
            format!("{lo:.1}-{band_hi:.1}")
        };
        lines.push(format!("{band}: {median:.1}x ({})", r.len()));
    }
    lines.push("×: never arrives".to_string());
    let corner = (x_lo + 0.6 * (x_hi - x_lo), hi);
    c.draw_series(std::iter::once(
        EmptyElement::at(corner)
            + Rectangle::new(
                [(-6, 4), (170, 12 + 20 * lines.len() as i32)],
                WHITE.mix(0.85).filled(),
            ),
    ))?;
    c.draw_series(lines.iter().enumerate().map(|(i, line)| {
        EmptyElement::at(corner)
            + Text::new(
                line.clone(),
                (0, 8 + 20 * i as i32),
                ("sans-serif", 16).into_font(),
            )
    }))?;
    Ok(())
}

/// The usual IMU stack as a peer of the crate's gyro modes: the drive `p` (the paper's law)
/// with the speed loops `speed` and the heading loop `heading` on the integrated gyro (its
/// bias from the standstill alone, no odometry, no fault checks of the gyro), no
/// torque-difference law (its gains 0), and no fault checks of the motors (with them a drawn
/// motor can hold the loop back as faulty); the baselines, side memory and slip model are
/// `p`'s (none for the paper's law).
pub fn gyro_loop_alone(
    p: DriveParams<f64>,
    speed: terrain_observer::SpeedTuning<f64>,
    heading: Option<terrain_observer::HeadingParams<f64>>,
) -> DriveParams<f64> {
    use terrain_observer::gyro::GyroParams;
    // the slip's lead is the estimated slips' heading: no lag for it without a slip model
    let heading = heading.map(|h| terrain_observer::HeadingParams {
        lead_lag: if p.slip.is_some() { h.lead_lag } else { None },
        ..h
    });
    DriveParams {
        speed,
        heading,
        gyro: Some(GyroParams {
            track_odometry: false,
            jump_threshold: 1e9,
            stuck_samples: u32::MAX,
            ..p.gyro_default()
        }),
        torque: terrain_observer::TorqueDiffParams {
            kp: 0.0,
            kd: 0.0,
            ..p.torque
        },
        fault: terrain_observer::FaultParams {
            speed_residual_limit: None,
            torque_limit: None,
            ..p.fault
        },
        ..p
    }
}

/// The gyro mode's loops on robust settings `robust`: `DriveParams::robust_gyro`'s speed
/// loops (designed on `robust`'s motors at 14 rad/s, ζ 1.5) and heading bandwidth (10 rad/s),
/// `robust`'s other heading settings, and `gyro` (the gyro mode's default where `None`).
pub fn with_gyro_loops(
    robust: DriveParams<f64>,
    gyro: Option<terrain_observer::gyro::GyroParams<f64>>,
) -> DriveParams<f64> {
    let designed = robust.robust_gyro(slip_params());
    DriveParams {
        speed: designed.speed,
        heading: robust.heading.zip(designed.heading).map(|(h, d)| {
            terrain_observer::HeadingParams {
                bandwidth: d.bandwidth,
                ..h
            }
        }),
        gyro: gyro.or(designed.gyro),
        ..robust
    }
}

/// The plant's motors of `sc` identified by commissioning: the platform manoeuvre with the
/// wheels lifted, logged through the scenario's sensors and its first axle's drivers.
pub fn identified(
    sc: &terrain_observer::sim::Scenario,
) -> Result<[terrain_observer::MotorParams<f64>; 2], terrain_observer::Error> {
    use terrain_observer::ident::{IdentParams, Manoeuvre, identify};
    let man = Manoeuvre::platform();
    let [l, r] =
        terrain_observer::sim::rig::record(&sc.robot, &man, sc.sensors, &sc.drivers[0], 1)?;
    let p = IdentParams::new(man.sample_time);
    Ok([identify(p, l)?.motor, identify(p, r)?.motor])
}

/// The speed references' difference ω*_R − ω*_L (motor rad/s) through the ringing band: a
/// 2nd-order Butterworth high-pass at 1 Hz, then a 2nd-order low-pass at 20 Hz, sampled at
/// `fs` Hz, from rest.
pub fn band_1_20(x: &[f64], fs: f64) -> Vec<f64> {
    biquad(&biquad(x, fs, 1.0, true), fs, 20.0, false)
}

/// A 2nd-order Butterworth (Q = 1/√2) high-pass (`high`) or low-pass at `f0` Hz, sampled at
/// `fs` Hz, over `x` from rest (a causal biquad, bilinear transform).
pub fn biquad(x: &[f64], fs: f64, f0: f64, high: bool) -> Vec<f64> {
    let w0 = 2.0 * std::f64::consts::PI * f0 / fs;
    let (cw, alpha) = (w0.cos(), w0.sin() / std::f64::consts::SQRT_2);
    let (b0, b1) = if high {
        ((1.0 + cw) / 2.0, -(1.0 + cw))
    } else {
        ((1.0 - cw) / 2.0, 1.0 - cw)
    };
    let (a0, a1, a2) = (1.0 + alpha, -2.0 * cw, 1.0 - alpha);
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    x.iter()
        .map(|&x0| {
            let y0 = (b0 * x0 + b1 * x1 + b0 * x2 - a1 * y1 - a2 * y2) / a0;
            (x2, x1, y2, y1) = (x1, x0, y1, y0);
            y0
        })
        .collect()
}

/// The RMS of `x` over the samples `keep` takes (0 for none).
pub fn rms_where(x: &[f64], keep: impl Fn(usize) -> bool) -> f64 {
    let (sum, n) = x
        .iter()
        .enumerate()
        .filter(|(k, _)| keep(*k))
        .fold((0.0, 0usize), |(s, n), (_, v)| (s + v * v, n + 1));
    (sum / n.max(1) as f64).sqrt()
}
