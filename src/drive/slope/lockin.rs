//! The lock-in of one wheel: the two-tone dither, the Hann-windowed sums of T̂ and ω at both
//! tones, and each finished window's corrected response handed to the fits (see the
//! [module docs](crate::drive::slope)).

use nalgebra::Complex;

use super::fit::{free_fit, mass_fit};
use super::{SlopeEstimate, SlopeParams, SlopeVerdict};
use crate::drive::slip::slip_from_slope;
use crate::error::{Error, finite};
use crate::observer::lowpass::LowPass;
use crate::real::{Real, c, clamp, finite_fast, samples};
use crate::step::TwoPhase;

/// One period's measurements of the dithered wheel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlopeInput<T> {
    /// The wheel's reaction torque T̂ (the rolling torque observer's), N·m at the motor.
    pub torque: T,
    /// The wheel's encoder speed, motor rad/s.
    pub speed: T,
    /// The dither's gain in [0, 1] (clamped), e.g. to keep within the voltage headroom.
    pub gain: T,
}

/// One period's output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlopeOutput<T> {
    /// The dither to add to the wheel's speed reference this period, motor rad/s.
    pub dither: T,
    /// Whether a window ended this period (then `estimate` is new).
    pub finished: bool,
    /// The last finished window's result (`Unresolved` before the first).
    pub estimate: SlopeEstimate<T>,
}

/// Per tone, what does not change: the rotation per sample and the corrections.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct ToneConst<T> {
    /// e^(jΩ Ts)
    pub(super) step: Complex<T>,
    /// Ω, rad/s
    pub(super) omega: T,
    /// Q(z)
    pub(super) q: Complex<T>,
    /// B_n + J_n D(z)
    pub(super) observer_terms: Complex<T>,
    /// P(z) = (1 − z⁻¹)/(jΩ Ts)
    pub(super) counted: Complex<T>,
    /// B_n + jΩ J_n
    pub(super) plant_terms: Complex<T>,
}

/// The running state of a [`SlopeEstimator`]: the tones' and the window's phases, the
/// window's and the finished windows' sums, and the last estimate (opaque: to compare and
/// copy).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlopeState<T> {
    /// samples since the start
    k: u32,
    /// the tones' phasors e^(jΩ k Ts)
    phase: [Complex<T>; 2],
    /// the window's phasor e^(j 2π n/K), n samples into the window
    window_phase: Complex<T>,
    /// this window's Σ h T̂ e^(−jθ), Σ h ω e^(−jθ) per tone; Σ h, Σ h T̂, Σ h ω
    window: Sums<T>,
    /// samples into the window
    n: u32,
    /// the sums of the finished windows, weighted by λ per window
    total: Sums<T>,
    estimate: SlopeEstimate<T>,
}

/// A window's lock-in sums (or the weighted total of several).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Sums<T> {
    torque: [Complex<T>; 2],
    speed: [Complex<T>; 2],
    weight: T,
    torque_mean: T,
    speed_mean: T,
}

impl<T: Real> Sums<T> {
    /// λ·self + other
    fn blend(self, lambda: T, other: &Sums<T>) -> Self {
        let mix = |a: Complex<T>, b: Complex<T>| a.scale(lambda) + b;
        Self {
            torque: [
                mix(self.torque[0], other.torque[0]),
                mix(self.torque[1], other.torque[1]),
            ],
            speed: [
                mix(self.speed[0], other.speed[0]),
                mix(self.speed[1], other.speed[1]),
            ],
            weight: self.weight * lambda + other.weight,
            torque_mean: self.torque_mean * lambda + other.torque_mean,
            speed_mean: self.speed_mean * lambda + other.speed_mean,
        }
    }
}

/// The slope estimator of one wheel (see the [module docs](crate::drive::slope)).
///
/// ```
/// use terrain_observer::drive::slope::{DitherParams, SlopeEstimator, SlopeInput, SlopeParams, SlopeVerdict};
/// use terrain_observer::{DriveParams, Wheel};
/// let d = DriveParams::<f64>::platform();
/// let p = SlopeParams {
///     sample_time: 1e-3,
///     dither: DitherParams { window: 4.0, contact_mass: Some(1.75), ..DitherParams::platform() },
///     wheel: Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 13.24 },
///     motor: d.motors[0],
///     observer: d.observer,
/// };
/// let mut est = SlopeEstimator::new(p)?;
/// let input = SlopeInput { torque: 0.02, speed: 50.0, gain: 1.0 };
/// // the dither ramps in over `settle` (0.1 s): at the 51st period 0.5 of 15 (sin θ1 + sin θ2)
/// let mut out = est.step(&input)?;
/// for _ in 0..50 { out = est.step(&input)?; }
/// let (t1, t2) = (2.0 * core::f64::consts::PI * 6.0 * 0.05, 2.0 * core::f64::consts::PI * 12.0 * 0.05);
/// approx::assert_relative_eq!(out.dither, 7.5 * (t1.sin() + t2.sin()), max_relative = 1e-9);
/// assert_eq!(out.estimate.verdict, SlopeVerdict::Unresolved);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeEstimator<T> {
    params: SlopeParams<T>,
    pub(super) tones: [ToneConst<T>; 2],
    /// e^(j 2π/K)
    window_step: Complex<T>,
    pub(super) window_samples: u32,
    pub(super) settle_samples: u32,
    /// n / (r N)
    to_slope: T,
    run: SlopeState<T>,
}

impl<T: Real> SlopeEstimator<T> {
    /// Validates the settings; the dither starts at the first step.
    ///
    /// # Errors
    /// See [`SlopeParams::validate`]; the observer filter's errors at the sample time.
    pub fn new(params: SlopeParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let ts = params.sample_time;
        let filter = LowPass::new(params.observer.cutoff, ts, params.observer.method)?;
        let (a, b0, b1) = filter.coefficients();
        let g = params.observer.cutoff;
        let (jn, bn) = (params.motor.inertia, params.motor.viscous_friction);
        let two_pi: T = c(core::f64::consts::TAU);
        let one = Complex::new(T::one(), T::zero());
        let tones = params.dither.frequencies.map(|f| {
            let omega = two_pi * f;
            let x = omega * ts;
            let step = Complex::new(x.cos(), x.sin());
            let back = Complex::new(x.cos(), -x.sin()); // z⁻¹
            let q = (Complex::new(b0, T::zero()) + back.scale(b1)) / (one - back.scale(a));
            let derivative = ((one - q) / q).scale(g);
            ToneConst {
                step,
                omega,
                q,
                observer_terms: Complex::new(bn, T::zero()) + derivative.scale(jn),
                counted: (one - back) / Complex::new(T::zero(), x),
                plant_terms: Complex::new(bn, omega * jn),
            }
        });
        let window_samples = samples(params.dither.window, ts).max(2);
        let k: T = c(f64::from(window_samples));
        let wx = two_pi / k;
        let w = params.wheel;
        let est = Self {
            params,
            tones,
            window_step: Complex::new(wx.cos(), wx.sin()),
            window_samples,
            settle_samples: samples(params.dither.settle, ts),
            to_slope: w.gear_ratio / (w.radius * w.normal_load),
            run: SlopeState::default(),
        };
        Ok(Self {
            run: est.fresh(),
            ..est
        })
    }

    /// The state at the start: phases at 0, no window.
    pub(super) fn fresh(&self) -> SlopeState<T> {
        let one = Complex::new(T::one(), T::zero());
        SlopeState {
            phase: [one; 2],
            window_phase: one,
            ..SlopeState::default()
        }
    }

    /// Back to the start (the dither ramps in again; the windows' sums and the last estimate
    /// are dropped): for new ground.
    pub fn reset(&mut self) {
        self.run = self.fresh();
    }

    /// The settings.
    pub fn params(&self) -> &SlopeParams<T> {
        &self.params
    }

    /// The running state.
    pub fn state(&self) -> SlopeState<T> {
        self.run
    }

    /// One period, all or nothing: the dither for this period's reference, and the lock-in
    /// of this period's torque and speed.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"`, `"speed"` or `"gain"` (not finite, or a sum
    /// of the window's that overflows); no state changes.
    pub fn step(&mut self, input: &SlopeInput<T>) -> Result<SlopeOutput<T>, Error> {
        TwoPhase::step(self, input)
    }

    /// The period's arithmetic of [`step`](Self::step) without its check (`gain` clamped
    /// to [0, 1] here): the output and the state to commit.
    #[inline(always)]
    pub(super) fn compute(&self, torque: T, speed: T, gain: T) -> (SlopeOutput<T>, SlopeState<T>) {
        self.compute_on(self.run, torque, speed, gain)
    }

    /// [`compute`](Self::compute) from the state `run` in place of the present one (the
    /// start's, [`fresh`](Self::fresh), for an estimator a probe starts on).
    #[inline(always)]
    pub(super) fn compute_on(
        &self,
        mut run: SlopeState<T>,
        torque: T,
        speed: T,
        gain: T,
    ) -> (SlopeOutput<T>, SlopeState<T>) {
        let gain = clamp(gain, T::zero(), T::one());
        let settle = self.settle_samples;
        let ramp = if run.k >= settle {
            T::one()
        } else {
            c::<T>(f64::from(run.k)) / c::<T>(f64::from(settle))
        };
        let amplitude = self.params.dither.amplitude * gain * ramp;
        let dither = (run.phase[0].im + run.phase[1].im) * amplitude;
        let mut finished = false;
        if run.k >= settle {
            let half: T = c(0.5);
            let h = half - half * run.window_phase.re;
            let w = &mut run.window;
            for i in 0..2 {
                let e = Complex::new(run.phase[i].re * h, -run.phase[i].im * h);
                w.torque[i] += e.scale(torque);
                w.speed[i] += e.scale(speed);
            }
            w.weight += h;
            w.torque_mean += h * torque;
            w.speed_mean += h * speed;
            run.n += 1;
            run.window_phase = renormalised(run.window_phase * self.window_step);
            finished = run.n >= self.window_samples;
        }
        if finished {
            let total = run.total.blend(self.params.dither.forgetting, &run.window);
            let estimate = self.finish(&total);
            run = SlopeState {
                k: run.k,
                phase: run.phase,
                total,
                estimate,
                ..self.fresh()
            };
        }
        for (p, t) in run.phase.iter_mut().zip(&self.tones) {
            *p = renormalised(*p * t.step);
        }
        run.k = run.k.saturating_add(1);
        let out = SlopeOutput {
            dither,
            finished,
            estimate: run.estimate,
        };
        (out, run)
    }

    /// Takes in a period's state from [`compute`](Self::compute).
    #[inline(always)]
    pub(super) fn commit(&mut self, run: &SlopeState<T>) {
        self.run = *run;
    }

    /// The result of the finished windows' sums.
    fn finish(&self, run: &Sums<T>) -> SlopeEstimate<T> {
        let two: T = c(2.0);
        let inv_weight = T::one() / run.weight;
        let mut response = [[T::zero(); 2]; 2];
        let mut speed_amplitude = [T::zero(); 2];
        let mut real = [T::zero(); 2];
        for i in 0..2 {
            let t = &self.tones[i];
            let measured = run.torque[i] / (t.q * run.speed[i]);
            let h = (measured + t.observer_terms) * t.counted - t.plant_terms;
            response[i] = [h.re, h.im];
            real[i] = h.re;
            // |S_W,i| as √(re² + im²) (not `norm`, whose `hypot` rounds differently)
            speed_amplitude[i] = run.speed[i].norm_sqr().sqrt() * two * inv_weight;
        }
        let speed = run.speed_mean * inv_weight;
        let omega = [self.tones[0].omega, self.tones[1].omega];
        let (verdict, stiffness, mass) = match self.params.dither.contact_mass {
            None => free_fit(real, omega),
            Some(m) => {
                // M = m_e r² (1 − s)/n², s from the previous pass (3 passes)
                let w = &self.params.wheel;
                let m0 = m * w.radius * w.radius / (w.gear_ratio * w.gear_ratio);
                let mut s = T::zero();
                let mut out = (SlopeVerdict::Unresolved, T::zero(), m0);
                for _ in 0..3 {
                    let mm = m0 * (T::one() - s);
                    out = mass_fit(real, omega, mm);
                    s = match out.0 {
                        SlopeVerdict::Measured => {
                            let mu = run.torque_mean * inv_weight * self.to_slope;
                            let d = out.1 * speed.abs() * self.to_slope;
                            // the slip of a curve with a generous peak: only (1 − s) is needed
                            slip_from_slope(mu, d, c(0.6), c(0.9))
                        }
                        _ => T::zero(),
                    };
                }
                out
            }
        };
        let slope = if verdict == SlopeVerdict::Measured {
            stiffness * speed.abs() * self.to_slope
        } else {
            T::zero()
        };
        let estimate = SlopeEstimate {
            response,
            speed_amplitude,
            speed,
            torque: run.torque_mean * inv_weight,
            stiffness,
            reflected_mass: mass,
            slope,
            verdict,
        };
        // a response that is not finite (a speed without the tones: a stalled wheel) or a
        // fit that overflowed resolves nothing
        let [[r0, i0], [r1, i1]] = response;
        let terms = ((r0 + i0) + (r1 + i1))
            + (speed_amplitude[0] + speed_amplitude[1])
            + ((stiffness + mass) + slope);
        if finite_fast(terms) {
            estimate
        } else {
            SlopeEstimate {
                speed: estimate.speed,
                torque: estimate.torque,
                ..SlopeEstimate::default()
            }
        }
    }
}

/// The phasor `p` brought back to unit length (one Newton step: the rotation's rounding
/// would otherwise grow or shrink it).
#[inline(always)]
fn renormalised<T: Real>(p: Complex<T>) -> Complex<T> {
    let r2 = p.re * p.re + p.im * p.im;
    let s = c::<T>(1.5) - c::<T>(0.5) * r2;
    p.scale(s)
}

/// Whether a period's lock-in sums (the window's and the whole probe's, torque and speed)
/// stayed finite: a sum can overflow even where every sample is finite.
///
/// # Errors
/// [`Error::NonFinite`] naming `"torque"` or `"speed"`.
#[inline(always)]
pub(crate) fn sums_finite<T: Real>(run: &SlopeState<T>) -> Result<(), Error> {
    let (w, t) = (&run.window, &run.total);
    let torque = (sum_re_im(&w.torque) + w.torque_mean) + (sum_re_im(&t.torque) + t.torque_mean);
    if !finite_fast(torque) {
        return Err(Error::NonFinite { name: "torque" });
    }
    let speed = (sum_re_im(&w.speed) + w.speed_mean) + (sum_re_im(&t.speed) + t.speed_mean);
    if !finite_fast(speed) {
        return Err(Error::NonFinite { name: "speed" });
    }
    Ok(())
}

/// The estimator's [`step`](SlopeEstimator::step) in [`TwoPhase`] form: input the
/// [`SlopeInput`], evaluation the output and the state after the period, output the
/// [`SlopeOutput`].
///
/// ```text
/// check: T̂, ω, g finite (by name), then the window's and the finished windows' sums of
///        T̂ ("torque") and of ω ("speed") finite
/// ```
///
/// ```
/// use terrain_observer::drive::slope::{DitherParams, SlopeEstimator, SlopeInput, SlopeParams};
/// use terrain_observer::{DriveParams, Error, TwoPhase, Wheel};
/// let d = DriveParams::<f64>::platform();
/// let p = SlopeParams {
///     sample_time: 1e-3,
///     dither: DitherParams::platform(),
///     wheel: Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 13.24 },
///     motor: d.motors[0],
///     observer: d.observer,
/// };
/// let est = SlopeEstimator::new(p)?;
/// let input = SlopeInput { torque: 0.02, speed: 50.0, gain: 1.0 };
/// // the first period: the dither's phases at 0, nothing yet
/// let (out, _) = est.compute(&input);
/// assert_eq!(out.dither, 0.0);
/// let bad = SlopeInput { speed: f64::NAN, ..input };
/// assert_eq!(est.check(&bad, &est.compute(&bad)), Err(Error::NonFinite { name: "speed" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for SlopeEstimator<T> {
    type Input = SlopeInput<T>;
    type Eval = (SlopeOutput<T>, SlopeState<T>);
    type Output = SlopeOutput<T>;
    type State = SlopeState<T>;

    #[inline(always)]
    fn compute(&self, input: &SlopeInput<T>) -> (SlopeOutput<T>, SlopeState<T>) {
        SlopeEstimator::compute(self, input.torque, input.speed, input.gain)
    }

    #[inline(always)]
    fn check(
        &self,
        input: &SlopeInput<T>,
        (_, run): &(SlopeOutput<T>, SlopeState<T>),
    ) -> Result<(), Error> {
        finite(input.torque, "torque")?;
        finite(input.speed, "speed")?;
        finite(input.gain, "gain")?;
        sums_finite(run)
    }

    #[inline(always)]
    fn commit(&mut self, (_, run): &(SlopeOutput<T>, SlopeState<T>)) {
        SlopeEstimator::commit(self, run);
    }

    #[inline(always)]
    fn output((out, _): &(SlopeOutput<T>, SlopeState<T>)) -> SlopeOutput<T> {
        *out
    }

    fn state(&self) -> SlopeState<T> {
        self.run
    }
}

/// Σ (re + im) of both tones' sums.
#[inline(always)]
fn sum_re_im<T: Real>(x: &[Complex<T>; 2]) -> T {
    (x[0].re + x[0].im) + (x[1].re + x[1].im)
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::DitherParams;
    use super::*;
    use crate::drive::params::DriveParams;
    use crate::geometry::Wheel;
    use approx::assert_relative_eq;
    use std::vec::Vec;

    fn params<T: Real>(mass: Option<T>) -> SlopeParams<T> {
        let d = DriveParams::<T>::platform();
        SlopeParams {
            sample_time: c(1e-3),
            dither: DitherParams {
                window: c(2.0),
                contact_mass: mass,
                ..DitherParams::platform()
            },
            wheel: Wheel {
                radius: c(0.05),
                gear_ratio: c(10.0),
                normal_load: c(13.24),
            },
            motor: d.motors[0],
            observer: d.observer,
        }
    }

    /// The signals a wheel with contact stiffness `k` and reflected body `m` (kg·m²) gives:
    /// per tone the true speed W, the counted speed W·P, and the observer's T̂ =
    /// Q ((H + B + jΩJ) W − (B + J D) W P), with the motor's J and B the nominal ones.
    fn run_synthetic<T: Real>(
        est: &mut SlopeEstimator<T>,
        k: f64,
        m: f64,
        windows: u32,
    ) -> SlopeEstimate<T> {
        let n = est.settle_samples + windows * est.window_samples;
        run_synthetic_log(est, k, m, n, &mut Vec::new())
    }

    /// [`run_synthetic`] over `total` samples, each (torque, speed) pushed to `log`.
    pub(in crate::drive::slope) fn run_synthetic_log<T: Real>(
        est: &mut SlopeEstimator<T>,
        k: f64,
        m: f64,
        total: u32,
        log: &mut Vec<(f64, f64)>,
    ) -> SlopeEstimate<T> {
        let tones = est.tones;
        let (w0, t0) = (50.0, 0.02);
        let mut phasors = [(Complex::<f64>::default(), Complex::<f64>::default()); 2];
        for (i, t) in tones.iter().enumerate() {
            let to = |x: Complex<T>| {
                Complex::new(
                    nalgebra::try_convert::<T, f64>(x.re).unwrap(),
                    nalgebra::try_convert::<T, f64>(x.im).unwrap(),
                )
            };
            let omega = nalgebra::try_convert::<T, f64>(t.omega).unwrap();
            let jm = Complex::new(0.0, omega * m);
            let h = Complex::new(k, 0.0) * jm / (Complex::new(k, 0.0) + jm);
            let w = Complex::new(0.5, 0.0); // true speed amplitude, rad/s
            let wm = w * to(t.counted);
            let torque = to(t.q) * ((h + to(t.plant_terms)) * w - to(t.observer_terms) * wm);
            phasors[i] = (torque, wm);
        }
        let ts = nalgebra::try_convert::<T, f64>(est.params.sample_time).unwrap();
        let omega = tones.map(|t| nalgebra::try_convert::<T, f64>(t.omega).unwrap());
        let mut out = SlopeOutput::default();
        for n in 0..total {
            let t = f64::from(n) * ts;
            let (mut tq, mut sp) = (t0, w0);
            for i in 0..2 {
                let (cs, sn) = ((omega[i] * t).cos(), (omega[i] * t).sin());
                // Re(X e^{jθ})
                tq += phasors[i].0.re * cs - phasors[i].0.im * sn;
                sp += phasors[i].1.re * cs - phasors[i].1.im * sn;
            }
            log.push((tq, sp));
            out = est
                .step(&SlopeInput {
                    torque: c(tq),
                    speed: c(sp),
                    gain: T::one(),
                })
                .unwrap();
        }
        assert!(out.finished);
        out.estimate
    }

    fn recovers_a_sand_contact<T: Real>(tol: f64) {
        // sand: k = 2·10⁻³ N·m·s/rad, M = 1.75 kg · 0.05² · 0.9 / 10² = 3.94·10⁻⁵ kg·m²
        let m = 1.75 * 0.05 * 0.05 * 0.9 / 100.0;
        let mut free = SlopeEstimator::new(params::<T>(None)).unwrap();
        let e = run_synthetic(&mut free, 2e-3, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Measured);
        assert_relative_eq!(e.stiffness, c::<T>(2e-3), max_relative = c::<T>(tol));
        assert_relative_eq!(e.reflected_mass, c::<T>(m), max_relative = c::<T>(tol));
        assert_relative_eq!(e.speed, c::<T>(50.0), max_relative = c::<T>(1e-4));
        assert_relative_eq!(
            e.speed_amplitude[0],
            c::<T>(0.5),
            max_relative = c::<T>(0.01)
        );
        // D = k ω n/(r N)
        let d = 2e-3 * 50.0 * 10.0 / (0.05 * 13.24);
        assert_relative_eq!(e.slope, c::<T>(d), max_relative = c::<T>(tol));
        // with the mass given (M from m_e and the estimated slip, here μ = 0.02·10/(0.05·13.24))
        let mut known = SlopeEstimator::new(params::<T>(Some(c(1.75)))).unwrap();
        let e = run_synthetic(&mut known, 2e-3, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Measured);
        assert_relative_eq!(e.stiffness, c::<T>(2e-3), max_relative = c::<T>(0.15));
    }

    #[test]
    fn a_sand_contact_is_recovered_from_its_response_in_both_precisions() {
        recovers_a_sand_contact::<f64>(1e-3);
        recovers_a_sand_contact::<f32>(2e-2);
    }

    #[test]
    fn a_cement_contact_gives_a_small_slip_and_a_stiffer_one_reads_firm() {
        let m = 1.75 * 0.05 * 0.05 / 100.0;
        let mut known = SlopeEstimator::new(params::<f64>(Some(1.75))).unwrap();
        // cement: k = 0.04 N·m·s/rad, some 12 times Ω2 M
        let e = run_synthetic(&mut known, 0.04, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Measured);
        assert_relative_eq!(e.stiffness, 0.04, max_relative = 0.05);
        assert!(e.slip(0.03, 0.84, 0.9).unwrap() < 0.01);
        // past 10³ Ω2 M
        known.reset();
        let e = run_synthetic(&mut known, 50.0, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Firm);
        assert_eq!(e.slip(0.015, 0.56, 0.9), Some(0.0));
    }

    #[test]
    fn later_windows_keep_the_estimate_of_a_steady_response() {
        let m = 1.75 * 0.05 * 0.05 * 0.9 / 100.0;
        let mut one = SlopeEstimator::new(params::<f64>(None)).unwrap();
        let mut three = one;
        let a = run_synthetic(&mut one, 2e-3, m, 1);
        let b = run_synthetic(&mut three, 2e-3, m, 3);
        assert_relative_eq!(a.stiffness, b.stiffness, max_relative = 1e-6);
        assert_relative_eq!(a.speed, b.speed, max_relative = 1e-9);
    }

    #[test]
    fn the_slip_from_the_slope_inverts_the_exponential_curve() {
        for &(c1, c2, s) in &[
            (0.56_f64, 4.0_f64, 0.1_f64),
            (0.4, 8.0, 0.05),
            (0.7, 2.0, 0.3),
        ] {
            let mu: f64 = c1 * (1.0 - (-c2 * s).exp());
            let d = c2 * (c1 - mu) * (1.0 - s);
            assert_relative_eq!(slip_from_slope(mu, d, c1, 0.9), s, max_relative = 1e-12);
        }
        assert_eq!(slip_from_slope(0.6, 1.0, 0.56, 0.9), 0.9);
        assert_eq!(slip_from_slope(0.2, 0.0, 0.56, 0.9), 0.9);
        assert_eq!(slip_from_slope(0.0, 1.0, 0.56, 0.9), 0.0);
    }

    #[test]
    fn a_non_finite_input_is_refused_by_name() {
        let mut est = SlopeEstimator::new(params::<f64>(None)).unwrap();
        let good = SlopeInput {
            torque: 0.02,
            speed: 50.0,
            gain: 1.0,
        };
        est.step(&good).unwrap();
        for (bad, name) in [
            (
                SlopeInput {
                    torque: f64::NAN,
                    ..good
                },
                "torque",
            ),
            (
                SlopeInput {
                    speed: f64::INFINITY,
                    ..good
                },
                "speed",
            ),
            (
                SlopeInput {
                    gain: f64::NAN,
                    ..good
                },
                "gain",
            ),
        ] {
            assert_eq!(est.step(&bad), Err(Error::NonFinite { name }));
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let p = params::<f64>(None);
        let bad = |q: SlopeParams<f64>| SlopeEstimator::new(q).unwrap_err();
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    frequencies: [12.0, 6.0],
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    frequencies: [6.0, 300.0],
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    window: 0.2,
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange { name: "window", .. }
        ));
        assert_eq!(
            bad(SlopeParams {
                dither: DitherParams {
                    amplitude: 0.0,
                    ..p.dither
                },
                ..p
            }),
            Error::NonPositive { name: "amplitude" }
        );
        assert_eq!(
            bad(SlopeParams {
                dither: DitherParams {
                    settle: -1.0,
                    ..p.dither
                },
                ..p
            }),
            Error::Negative { name: "settle" }
        );
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    forgetting: 1.5,
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "forgetting",
                ..
            }
        ));
        assert_eq!(
            bad(SlopeParams {
                dither: DitherParams {
                    contact_mass: Some(0.0),
                    ..p.dither
                },
                ..p
            }),
            Error::NonPositive {
                name: "contact_mass"
            }
        );
    }

    #[test]
    fn the_gain_scales_the_dither_and_a_reset_starts_it_again() {
        let p = params::<f64>(None);
        let mut est = SlopeEstimator::new(SlopeParams {
            dither: DitherParams {
                settle: 0.0,
                ..p.dither
            },
            ..p
        })
        .unwrap();
        let input = |gain| SlopeInput {
            torque: 0.0,
            speed: 50.0,
            gain,
        };
        est.step(&input(1.0)).unwrap();
        let mut twin = est;
        let full = est.step(&input(1.0)).unwrap().dither;
        let half = twin.step(&input(0.5)).unwrap().dither;
        assert_relative_eq!(half, 0.5 * full, max_relative = 1e-12);
        assert_eq!(
            twin.step(&input(7.0)).unwrap().dither,
            est.step(&input(1.0)).unwrap().dither
        );
        est.reset();
        assert_eq!(est.step(&input(1.0)).unwrap().dither, 0.0);
    }
}
