//! `DriveController::step` (both wheels, one control period) beside a raw scalar baseline of
//! the same arithmetic written by hand, in the same run. 4096 control periods per iteration
//! with seeded measurements near an operating point; reported per control period.
//!
//! The measurements are not those of one motor driven by the voltages the drive commands:
//! its fault detection finds the currents inconsistent with them and holds the correction
//! back from the start (the fallback path, which the raw baseline computes as well). The
//! drive's cost with its correction acting, in the paper's mode and in the robust mode (with
//! and without the slope probe), is timed on its own closed loop's measurements in
//! `closed_loop.rs` (`drive_in_loop_f64`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use terrain_observer::{DriveController, DriveParams, Real, TwoWheelInput};

mod common;
use common::{BUF, uniform};

/// Measurements near an operating point: a slow sway of the load (one wheel meets more
/// resistance for part of the 4.1 s window, so the torque controller enters and leaves its
/// dead band) plus sensor noise (±5 mA, ±0.5 rad/s uniform).
fn inputs<T: Real>() -> Vec<TwoWheelInput<T>> {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let n = |seed| uniform(BUF, -1.0, 1.0, seed);
    let (nl, nr, sl, sr) = (n(1), n(2), n(3), n(4));
    (0..BUF)
        .map(|k| {
            let phase = 2.0 * core::f64::consts::PI * k as f64 / BUF as f64;
            TwoWheelInput {
                speed_reference: c(0.2),
                yaw_rate_reference: T::zero(),
                left_current: c(0.3 + 0.1 * phase.sin().max(0.0) + 0.005 * nl[k]),
                right_current: c(0.3 + 0.005 * nr[k]),
                left_speed: c(40.0 - 3.0 * phase.sin().max(0.0) + 0.5 * sl[k]),
                right_speed: c(40.0 + 0.5 * sr[k]),
                supply_voltage: None,
                yaw_rate: None,
            }
        })
        .collect()
}

#[inline(never)]
fn library<T: Real>(d: &mut DriveController<T>, inputs: &[TwoWheelInput<T>]) -> T {
    let mut cs = T::zero();
    for input in inputs {
        if let Ok(out) = d.step(&input.into()) {
            let [[vl, vr]] = out.voltages();
            cs += vl + vr;
        }
    }
    cs
}

/// The same arithmetic by hand on scalars: two rolling torque observers (Tustin, viscous and
/// Coulomb), the torque-difference PD with its split, the references, two PI loops with
/// conditional integration and feedforward, and two terrain classifiers with dwell.
#[derive(Clone, Copy)]
struct Raw<T> {
    // observers: -a, b0, b1, kt, jg, B, C, 1/eps; state y, u_prev
    na: [T; 2],
    b0: [T; 2],
    b1: [T; 2],
    kt: [T; 2],
    jg: [T; 2],
    bv: [T; 2],
    cc: [T; 2],
    eps: [T; 2],
    y: [T; 2],
    up: [T; 2],
    // torque controller
    delta: T,
    kp: T,
    d_pole: T,
    d_gain: T,
    umax: T,
    kh: T,
    kl: T,
    d: T,
    m_prev: T,
    // references and the speed scheduling of the correction (1/ω₀)
    gain: T,
    half_track: T,
    inv_w0: T,
    // PI
    pkp: [T; 2],
    kits: [T; 2],
    ff: [T; 2],
    vmin: T,
    vmax: T,
    integ: [T; 2],
    // fault detection: R, 1/Kv, residual filter (−a, b0) and state, limits, hold
    fr: [T; 2],
    fkv_inv: [T; 2],
    rna: T,
    rb0: T,
    res: [T; 2],
    last_v: [T; 2],
    rlim: T,
    tlim: T,
    hold_n: u32,
    hold: u32,
    // terrain
    to_f: T,
    firm: T,
    loose: T,
    min_speed: T,
    dwell: u32,
    class: [u8; 2],
    pending: [u8; 2],
    count: [u32; 2],
}

impl<T: Real> Raw<T> {
    fn new(p: &DriveParams<T>) -> Self {
        let d = DriveController::<T>::new(*p).unwrap();
        let _ = d;
        let ts = p.sample_time;
        let (a, b0, b1) = terrain_observer::LowPass::new(p.observer.cutoff, ts, p.observer.method)
            .unwrap()
            .coefficients();

        let t = &p.torque;
        let den = t.derivative_time_constant + ts;
        let tp = &p.terrain;
        let wheel = &p.geometry.wheel;
        let [ml, mr] = &p.motors;
        let eps = T::one() / p.observer.friction_epsilon;
        Raw {
            na: [-a, -a],
            b0: [b0, b0],
            b1: [b1, b1],
            kt: [ml.torque_constant, mr.torque_constant],
            jg: [
                ml.inertia * p.observer.cutoff,
                mr.inertia * p.observer.cutoff,
            ],
            bv: [ml.viscous_friction, mr.viscous_friction],
            cc: [ml.coulomb_friction, mr.coulomb_friction],
            eps: [eps, eps],
            y: [T::zero(); 2],
            up: [T::zero(); 2],
            delta: t.dead_band,
            kp: t.kp,
            d_pole: t.derivative_time_constant / den,
            d_gain: t.kd / den,
            umax: t.output_limit,
            kh: t.k_high,
            kl: t.k_low,
            d: T::zero(),
            m_prev: T::zero(),
            gain: wheel.gear_ratio / wheel.radius,
            half_track: p.geometry.half_track,
            inv_w0: p
                .correction_reference_speed
                .map_or(T::zero(), |w0| T::one() / w0),
            pkp: [p.speed.kp, p.speed.kp],
            kits: [p.speed.ki * ts, p.speed.ki * ts],
            ff: [
                ml.resistance / ml.torque_constant,
                mr.resistance / mr.torque_constant,
            ],
            vmin: p.speed.voltage_min,
            vmax: p.speed.voltage_max,
            integ: [T::zero(); 2],
            fr: [ml.resistance, mr.resistance],
            fkv_inv: [
                T::one() / ml.back_emf_constant,
                T::one() / mr.back_emf_constant,
            ],
            rna: -terrain_observer::LowPass::new(
                p.fault.residual_cutoff,
                ts,
                terrain_observer::Discretisation::ZeroOrderHold,
            )
            .unwrap()
            .coefficients()
            .0,
            rb0: terrain_observer::LowPass::new(
                p.fault.residual_cutoff,
                ts,
                terrain_observer::Discretisation::ZeroOrderHold,
            )
            .unwrap()
            .coefficients()
            .1,
            res: [T::zero(); 2],
            last_v: [T::zero(); 2],
            rlim: p.fault.speed_residual_limit.unwrap_or(T::zero()),
            tlim: p.fault.torque_limit.unwrap_or(T::zero()),
            hold_n: 500,
            hold: 0,
            to_f: wheel.gear_ratio / (wheel.radius * wheel.normal_load),
            firm: tp.firm_below,
            loose: tp.loose_above,
            min_speed: tp.min_speed,
            dwell: 100,
            class: [0; 2],
            pending: [0; 2],
            count: [0; 2],
        }
    }

    #[inline(always)]
    fn step(&mut self, inp: &TwoWheelInput<T>) -> (T, T) {
        let cur = [inp.left_current, inp.right_current];
        let spd = [inp.left_speed, inp.right_speed];
        let mut tq = [T::zero(); 2];
        for s in 0..2 {
            let w = spd[s];
            let jw = self.jg[s] * w;
            let x = w * self.eps[s];
            let sg = if x > T::one() {
                T::one()
            } else if x < -T::one() {
                -T::one()
            } else {
                x
            };
            let u = self.kt[s] * cur[s] + (jw - (self.bv[s] * w + self.cc[s] * sg));
            let y = (self.b1[s] * self.up[s] + self.b0[s] * u) - self.na[s] * self.y[s];
            self.y[s] = y;
            self.up[s] = u;
            tq[s] = y - jw;
        }
        let diff = tq[0] - tq[1];
        let m = diff.abs();
        self.d = self.d_pole * self.d + self.d_gain * (m - self.m_prev);
        self.m_prev = m;
        let active = m > self.delta;
        let out = if active {
            clamp(self.kp * m + self.d, T::zero(), self.umax)
        } else {
            T::zero()
        };
        let mut fault = false;
        for s in 0..2 {
            let emf = (self.last_v[s] - self.fr[s] * cur[s]) * self.fkv_inv[s];
            self.res[s] = self.rb0 * (emf - spd[s]) - self.rna * self.res[s];
            fault |= self.res[s].abs() > self.rlim || tq[s].abs() > self.tlim;
        }
        let fallback = fault || self.hold > 0;
        self.hold = if fault {
            self.hold_n
        } else {
            self.hold.saturating_sub(1)
        };
        let v = inp.speed_reference * self.gain;
        let k = if fallback {
            T::zero()
        } else {
            v.abs() * self.inv_w0
        };
        let (hi, lo) = (k * (self.kh * out), k * (self.kl * out));
        let red = if diff > T::zero() { [lo, hi] } else { [hi, lo] };
        let turn = inp.yaw_rate_reference * self.half_track * self.gain;
        let base = [v - turn, v + turn];
        let mut volt = [T::zero(); 2];
        for s in 0..2 {
            let a = base[s].abs();
            let r = if red[s] < a { red[s] } else { a };
            let rf = if base[s] >= T::zero() {
                base[s] - r
            } else {
                base[s] + r
            };
            let e = rf - spd[s];
            let p = self.pkp[s] * e;
            let ff = self.ff[s] * tq[s];
            let adv = clamp(self.integ[s] + self.kits[s] * e, self.vmin, self.vmax);
            let trial = p + adv + ff;
            let wind = (trial > self.vmax && e > T::zero()) || (trial < self.vmin && e < T::zero());
            if !wind {
                self.integ[s] = adv;
            }
            volt[s] = clamp(p + self.integ[s] + ff, self.vmin, self.vmax);
            self.last_v[s] = volt[s];
            // terrain
            let f = tq[s] * self.to_f;
            let cand = if f > self.loose {
                2
            } else if f < self.firm {
                1
            } else {
                self.class[s]
            };
            if spd[s].abs() < self.min_speed || cand == self.class[s] {
                self.pending[s] = self.class[s];
                self.count[s] = 0;
            } else {
                if cand != self.pending[s] {
                    self.pending[s] = cand;
                    self.count[s] = 0;
                }
                self.count[s] += 1;
                if self.count[s] >= self.dwell {
                    self.class[s] = cand;
                    self.count[s] = 0;
                }
            }
        }
        (volt[0], volt[1])
    }
}

#[inline(always)]
fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    if x > hi {
        hi
    } else if x < lo {
        lo
    } else {
        x
    }
}

#[inline(never)]
fn raw<T: Real>(r: &mut Raw<T>, inputs: &[TwoWheelInput<T>]) -> T {
    let mut cs = T::zero();
    for input in inputs {
        let (vl, vr) = r.step(input);
        cs += vl + vr;
    }
    cs
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let inputs = inputs::<T>();
    let p = DriveParams::<T>::platform();
    let mut d = DriveController::new(p).unwrap();
    let mut r = Raw::new(&p);
    // the two agree (same arithmetic) before timing
    let (mut d2, mut r2) = (d, r);
    for inp in &inputs[..64] {
        let [[a, b]] = d2.step(&inp.into()).unwrap().voltages();
        let (x, y) = r2.step(inp);
        assert!(
            (a - x).abs() <= nalgebra::convert(1e-6) && (b - y).abs() <= nalgebra::convert(1e-6)
        );
    }
    let mut g = c.benchmark_group(format!("drive_step_{name}"));
    g.throughput(Throughput::Elements(BUF as u64));
    g.bench_function("library", |b| {
        b.iter(|| black_box(library(&mut d, black_box(&inputs))))
    });
    g.bench_function("raw_scalar", |b| {
        b.iter(|| black_box(raw(&mut r, black_box(&inputs))))
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(benches_group, benches);
criterion_main!(benches_group);
