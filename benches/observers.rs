//! Observer step cost, each beside a raw scalar baseline of the same arithmetic in the same
//! run. Motor 1, Ts = 1e-4 s, G = 500 rad/s, ZOH low-pass (the C peer's kernel).
//!
//! - `*_seq`: one observer, 4096 dependent steps per iteration (latency-bound), per step;
//! - `dob_bank_1024`: 1024 observers in lockstep over 4 cycled input rows, per observer-step;
//! - with the `fma` feature, `dob_seq_*/fma_floor`: a chain of one fused multiply-add per step
//!   (`y = a·y + u[k]`), the latency floor of any observer step on the machine at hand.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use terrain_observer::{
    Discretisation, DisturbanceObserver, DisturbanceObserverBank, Friction, MotorParams,
    ObserverParams, Real, RollingTorqueObserver,
};

mod common;
use common::{BUF, uniform};

const LANES: usize = 1024;
const ROWS: usize = 4;

fn conv<T: Real>(v: Vec<f64>) -> Vec<T> {
    v.into_iter().map(nalgebra::convert).collect()
}

fn params<T: Real>() -> (ObserverParams<T>, MotorParams<T>) {
    let m: MotorParams<T> = MotorParams::<f64>::paper_motor_1().map(nalgebra::convert);
    (
        ObserverParams::from_motor(&m, nalgebra::convert(500.0), Discretisation::ZeroOrderHold),
        m,
    )
}

#[inline(never)]
fn dob_library<T: Real>(o: &mut DisturbanceObserver<T>, i: &[T], w: &[T]) -> T {
    let mut cs = T::zero();
    for (&i, &w) in i.iter().zip(w) {
        if let Ok(out) = o.step(i, w) {
            cs += out.torque;
        }
    }
    cs
}

#[inline(never)]
fn rtob_library<T: Real>(o: &mut RollingTorqueObserver<T>, i: &[T], w: &[T]) -> T {
    let mut cs = T::zero();
    for (&i, &w) in i.iter().zip(w) {
        if let Ok(out) = o.step(i, w) {
            cs += out.torque;
        }
    }
    cs
}

/// The C peer's `dob_seq_cache` loop: `y = a y + b (kt i + jg w); cs += y − jg w`.
/// With `jgb = jg` it is the DOB; with `jgb = jg − B` the viscous-only rolling torque observer.
#[inline(never)]
fn raw<T: Real>(c: [T; 4], y: &mut T, i: &[T], w: &[T]) -> T {
    let [a, b, kt, jg] = c;
    let mut yy = *y;
    let mut cs = T::zero();
    for (&i, &w) in i.iter().zip(w) {
        let jw = jg * w;
        yy = a * yy + b * (kt * i + jw);
        cs += yy - jw;
    }
    *y = yy;
    cs
}

/// One fused multiply-add on the loop-carried chain per step, `y = a·y + u[k]`: what one
/// observer step cannot beat on the machine at hand (one FMA's latency).
#[cfg(feature = "fma")]
#[inline(never)]
fn fma_floor<T: Real>(a: T, y: &mut T, u: &[T]) -> T {
    let mut yy = *y;
    let mut cs = T::zero();
    for &u in u {
        yy = a.mul_add(yy, u);
        cs += yy;
    }
    *y = yy;
    cs
}

#[inline(never)]
fn raw_rtob<T: Real>(c: [T; 5], y: &mut T, i: &[T], w: &[T]) -> T {
    let [a, b, kt, jg, bv] = c;
    let mut yy = *y;
    let mut cs = T::zero();
    for (&i, &w) in i.iter().zip(w) {
        let jw = jg * w;
        yy = a * yy + b * (kt * i + (jw - bv * w));
        cs += yy - jw;
    }
    *y = yy;
    cs
}

#[inline(never)]
fn bank_library<T: Real>(
    bank: &mut DisturbanceObserverBank<T, LANES>,
    i: &[[T; LANES]],
    w: &[[T; LANES]],
    out: &mut [T; LANES],
) {
    for r in 0..ROWS {
        black_box(bank.step(&i[r], &w[r], out));
    }
}

#[repr(C)]
struct RawLanes<T> {
    y: [T; LANES],
}

#[inline(never)]
fn bank_raw<T: Real>(
    c: [T; 4],
    s: &mut RawLanes<T>,
    i: &[[T; LANES]],
    w: &[[T; LANES]],
    out: &mut [T; LANES],
) {
    let [a, b, kt, jg] = c;
    for r in 0..ROWS {
        for m in 0..LANES {
            let jw = jg * w[r][m];
            let y = a * s.y[m] + b * (kt * i[r][m] + jw);
            s.y[m] = y;
            out[m] = y - jw;
        }
        black_box(&mut *out);
    }
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let i: Vec<T> = conv(uniform(BUF, -2.0, 2.0, 0x9E3779B97F4A7C15));
    let w: Vec<T> = conv(uniform(BUF, -50.0, 50.0, 0x2545F4914F6CDD1D));
    let (p, m) = params::<T>();
    let ts: T = nalgebra::convert(1e-4);
    let mut dob = DisturbanceObserver::new(p, ts).unwrap();
    let mut rtob =
        RollingTorqueObserver::new(p, Friction::viscous(m.viscous_friction), ts).unwrap();
    let (a, b, _) = dob.filter().coefficients();
    let jg = p.inertia * p.cutoff;
    let coeffs = [a, b, p.torque_constant, jg];
    let mut y = T::zero();

    let mut g = c.benchmark_group(format!("dob_seq_{name}"));
    g.throughput(Throughput::Elements(BUF as u64));
    g.bench_function("library", |bch| {
        bch.iter(|| black_box(dob_library(&mut dob, black_box(&i), black_box(&w))))
    });
    g.bench_function("raw_scalar", |bch| {
        bch.iter(|| black_box(raw(black_box(coeffs), &mut y, black_box(&i), black_box(&w))))
    });
    #[cfg(feature = "fma")]
    g.bench_function("fma_floor", |bch| {
        bch.iter(|| black_box(fma_floor(black_box(a), &mut y, black_box(&i))))
    });
    g.finish();

    let mut g = c.benchmark_group(format!("rtob_seq_{name}"));
    g.throughput(Throughput::Elements(BUF as u64));
    let rc = [a, b, p.torque_constant, jg, m.viscous_friction];
    g.bench_function("library", |bch| {
        bch.iter(|| black_box(rtob_library(&mut rtob, black_box(&i), black_box(&w))))
    });
    g.bench_function("raw_scalar", |bch| {
        bch.iter(|| {
            black_box(raw_rtob(
                black_box(rc),
                &mut y,
                black_box(&i),
                black_box(&w),
            ))
        })
    });
    g.finish();

    let rows_i: Vec<[T; LANES]> = (0..ROWS)
        .map(|r| core::array::from_fn(|m| i[r * LANES + m]))
        .collect();
    let rows_w: Vec<[T; LANES]> = (0..ROWS)
        .map(|r| core::array::from_fn(|m| w[r * LANES + m]))
        .collect();
    let mut bank = Box::new(DisturbanceObserverBank::<T, LANES>::new(p, ts).unwrap());
    let mut lanes = Box::new(RawLanes {
        y: [T::zero(); LANES],
    });
    let mut out = Box::new([T::zero(); LANES]);
    let mut g = c.benchmark_group(format!("dob_bank_1024_{name}"));
    g.throughput(Throughput::Elements((ROWS * LANES) as u64));
    g.bench_function("library", |bch| {
        bch.iter(|| bank_library(&mut bank, black_box(&rows_i), black_box(&rows_w), &mut out))
    });
    g.bench_function("raw_scalar", |bch| {
        bch.iter(|| {
            bank_raw(
                black_box(coeffs),
                &mut lanes,
                black_box(&rows_i),
                black_box(&rows_w),
                &mut out,
            )
        })
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(benches_group, benches);
criterion_main!(benches_group);
