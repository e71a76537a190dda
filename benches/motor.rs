//! `Motor::step` (f64 and f32) beside a raw scalar 2×2 baseline of the same arithmetic, in
//! the same run. Motor 1, Ts = 1e-4 s, ZOH; 4096 dependent steps per iteration (latency-bound,
//! like the C peer's `motor_seq_cache`), reported per step.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use terrain_observer::{Discretisation, Motor, MotorParams, Real};

mod common;
use common::{BUF, uniform};

fn inputs<T: Real>() -> (Vec<T>, Vec<T>) {
    let v = uniform(BUF, -12.0, 12.0, 0x9E3779B97F4A7C15);
    let t = uniform(BUF, -0.05, 0.05, 0x2545F4914F6CDD1D);
    (
        v.into_iter().map(nalgebra::convert).collect(),
        t.into_iter().map(nalgebra::convert).collect(),
    )
}

#[inline(never)]
fn library<T: Real>(m: &mut Motor<T>, v: &[T], tl: &[T]) -> T {
    let mut cs = T::zero();
    for (&v, &t) in v.iter().zip(tl) {
        if let Ok(s) = m.step(v, t) {
            cs += s.current + s.speed;
        }
    }
    cs
}

/// The same arithmetic written by hand on scalars, in the order `Motor::step` uses.
#[inline(never)]
fn raw<T: Real>(ad: [T; 4], bd: [T; 4], x: &mut [T; 2], v: &[T], tl: &[T]) -> T {
    let [a00, a01, a10, a11] = ad;
    let [b00, b01, b10, b11] = bd;
    let (mut x0, mut x1) = (x[0], x[1]);
    let mut cs = T::zero();
    for (&v, &t) in v.iter().zip(tl) {
        let n0 = (a00 * x0 + a01 * x1) + (b00 * v + b01 * t);
        let n1 = (a10 * x0 + a11 * x1) + (b10 * v + b11 * t);
        x0 = n0;
        x1 = n1;
        cs += x0 + x1;
    }
    *x = [x0, x1];
    cs
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let (v, tl) = inputs::<T>();
    let params: MotorParams<T> = MotorParams::<f64>::paper_motor_1().map(nalgebra::convert);
    let mut m = Motor::new(
        params,
        nalgebra::convert(1e-4),
        Discretisation::ZeroOrderHold,
    )
    .unwrap();
    let d = *m.model();
    let ad = [d.a.m11, d.a.m12, d.a.m21, d.a.m22];
    let bd = [d.b.m11, d.b.m12, d.b.m21, d.b.m22];
    let mut x = [T::zero(); 2];
    let mut g = c.benchmark_group(format!("motor_step_{name}"));
    g.throughput(Throughput::Elements(BUF as u64));
    g.bench_function("library", |b| {
        b.iter(|| black_box(library(&mut m, black_box(&v), black_box(&tl))))
    });
    g.bench_function("raw_scalar", |b| {
        b.iter(|| {
            black_box(raw(
                black_box(ad),
                black_box(bd),
                &mut x,
                black_box(&v),
                black_box(&tl),
            ))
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
