//! A bank of identical disturbance observers stepped in lockstep (struct of arrays).

use crate::error::Error;
use crate::observer::torque::ObserverParams;
use crate::real::{Real, finite_fast, sub_mul};
use crate::step::TwoPhase;

/// `N` disturbance observers with the same settings, stepped in lockstep over arrays (struct
/// of arrays): the same recurrence as [`DisturbanceObserver`](super::DisturbanceObserver),
/// per lane, written so that the compiler vectorises it. For fleets of identical motors, test benches, and parameter sweeps.
///
/// A lane whose sample is refused (non-finite, or overflowing) keeps its state and reports the
/// non-finite value as its estimate; [`step`](Self::step) returns whether all lanes were
/// accepted.
///
/// Layout, for speed: the state is double-buffered. A step reads one buffer and writes every
/// lane's new state into the other unconditionally, while adding the lanes' estimates into
/// eight independent accumulators (a non-finite estimate makes its sum non-finite). Only
/// when a sum is not finite does a second, cold pass check each lane exactly and put the
/// refused lanes' old state back (finite estimates whose sum overflows are accepted there).
/// So the hot loop has no per-lane select and one extra add per lane. The buffers are
/// separated by a cache line of padding so that equal indices are never 4 KiB apart
/// (store-to-load aliasing). The bank holds 4·N values (the ZOH and Euler methods touch 2·N).
///
/// ```
/// use terrain_observer::{DisturbanceObserver, DisturbanceObserverBank, Discretisation, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, method: Discretisation::ZeroOrderHold };
/// let mut bank = DisturbanceObserverBank::<f64, 4>::new(p, 1e-3)?;
/// let mut one = DisturbanceObserver::new(p, 1e-3)?;
/// let (i, w) = ([0.1, 0.2, f64::NAN, 0.4], [1.0, 2.0, 3.0, 4.0]);
/// let mut torque = [0.0; 4];
/// assert!(!bank.step(&i, &w, &mut torque)); // lane 2 refused
/// assert!(torque[2].is_nan());
/// assert_eq!(torque[1], one.step(0.2, 2.0)?.torque);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct DisturbanceObserverBank<T, const N: usize> {
    a: T,
    b0: T,
    b1: T,
    kt: T,
    jg: T,
    /// which buffer holds the current state: `y1`/`u1` if set
    flip: bool,
    y0: [T; N],
    _pad0: [T; 8],
    y1: [T; N],
    _pad1: [T; 8],
    u0: [T; N],
    _pad2: [T; 8],
    u1: [T; N],
}

impl<T: Real, const N: usize> DisturbanceObserverBank<T, N> {
    /// `N` observers with settings `params` at `sample_time` (s), all starting from a zero
    /// estimate.
    ///
    /// # Errors
    /// As [`DisturbanceObserver::new`](super::DisturbanceObserver::new).
    pub fn new(params: ObserverParams<T>, sample_time: T) -> Result<Self, Error> {
        let (a, b0, b1) = params.filter(sample_time)?.coefficients();
        let z = [T::zero(); N];
        Ok(Self {
            a,
            b0,
            b1,
            kt: params.torque_constant,
            jg: params.inertia * params.cutoff,
            flip: false,
            y0: z,
            _pad0: [T::zero(); 8],
            y1: z,
            _pad1: [T::zero(); 8],
            u0: z,
            _pad2: [T::zero(); 8],
            u1: z,
        })
    }

    /// The coefficients every lane steps with.
    #[inline(always)]
    fn coefficients(&self) -> Coefficients<T> {
        Coefficients {
            na: -self.a,
            b0: self.b0,
            b1: self.b1,
            kt: self.kt,
            jg: self.jg,
        }
    }

    /// Steps every lane with its current (A) and speed (rad/s) and writes the estimates
    /// (N·m) into `torque`. Returns `true` if every lane was accepted; a refused lane keeps
    /// its state and its `torque` entry is the non-finite value that caused the refusal.
    #[inline]
    pub fn step(&mut self, current: &[T; N], speed: &[T; N], torque: &mut [T; N]) -> bool {
        let c = self.coefficients();
        let prev = c.b1 != T::zero();
        let (y_old, y_new, u_old, u_new) = self.buffers(self.flip);
        let all_ok = if prev {
            lanes::<T, N, true>(&c, current, speed, y_old, y_new, u_old, u_new, torque)
        } else {
            // zero-order hold and the Euler methods: u[k−1] is not needed
            lanes::<T, N, false>(&c, current, speed, y_old, y_new, u_old, u_new, torque)
        };
        self.flip = !self.flip;
        all_ok || self.restore_refused(torque, prev)
    }

    /// After a step whose quick check failed: puts the old state back in every lane whose
    /// estimate is not finite, and returns whether there was none.
    #[cold]
    #[inline(never)]
    fn restore_refused(&mut self, torque: &[T; N], prev: bool) -> bool {
        // the step has flipped: the old state is in the buffers it read
        let (y_old, y_new, u_old, u_new) = self.buffers(!self.flip);
        let mut all_ok = true;
        for m in 0..N {
            if !finite_fast(torque[m]) {
                y_new[m] = y_old[m];
                if prev {
                    u_new[m] = u_old[m];
                }
                all_ok = false;
            }
        }
        all_ok
    }

    /// The running state: the filter state y (N·m) of every lane (a lane's estimate at speed
    /// ω is y − J_n·G·ω).
    pub fn state(&self) -> &[T; N] {
        self.current().0
    }

    /// (y read, y written, u read, u written) of a step taken with `flip`: the buffers marked
    /// by `flip` are read.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn buffers(&mut self, flip: bool) -> (&[T; N], &mut [T; N], &[T; N], &mut [T; N]) {
        if flip {
            (&self.y1, &mut self.y0, &self.u1, &mut self.u0)
        } else {
            (&self.y0, &mut self.y1, &self.u0, &mut self.u1)
        }
    }

    /// The buffers that hold the present state (y, u[k−1]).
    fn current(&self) -> (&[T; N], &[T; N]) {
        if self.flip {
            (&self.y1, &self.u1)
        } else {
            (&self.y0, &self.u0)
        }
    }

    /// All lanes back to a zero estimate.
    pub fn reset(&mut self) {
        let z = [T::zero(); N];
        (self.y0, self.y1, self.u0, self.u1) = (z, z, z, z);
    }
}

impl<T: Real, const N: usize> PartialEq for DisturbanceObserverBank<T, N> {
    /// Equal settings and equal current states (whichever buffer holds them).
    fn eq(&self, other: &Self) -> bool {
        (self.a, self.b0, self.b1, self.kt, self.jg)
            == (other.a, other.b0, other.b1, other.kt, other.jg)
            && self.current() == other.current()
    }
}

/// The bank in [`TwoPhase`] form, all lanes or none (where [`step`](DisturbanceObserverBank::step)
/// refuses lane by lane): input (currents, speeds), evaluation every lane's next filter
/// state, filter input and estimate, output the estimates (N·m), state (y, u[k−1]).
///
/// ```text
/// per lane m:  u_m = Kt i_m + J G ω_m,   y_m ← b0 u_m + b1 u_m[k−1] + a y_m,   T̂_m = y_m − J G ω_m
/// check:       every T̂_m finite (exactly the lanes step accepts)
/// ```
///
/// ```
/// use terrain_observer::{DisturbanceObserver, DisturbanceObserverBank, Discretisation, Error, ObserverParams, TwoPhase};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, method: Discretisation::ZeroOrderHold };
/// let mut bank = DisturbanceObserverBank::<f64, 2>::new(p, 1e-3)?;
/// let mut one = DisturbanceObserver::new(p, 1e-3)?;
/// let torque = TwoPhase::step(&mut bank, &([0.1, 0.2], [1.0, 2.0]))?;
/// assert_eq!(torque[1], one.step(0.2, 2.0)?.torque);
/// // one bad lane refuses the whole sample
/// let bad = ([0.1, f64::NAN], [1.0, 2.0]);
/// let before = TwoPhase::state(&bank);
/// assert_eq!(TwoPhase::step(&mut bank, &bad), Err(Error::NonFinite { name: "sample" }));
/// assert_eq!(TwoPhase::state(&bank), before);
/// # Ok::<(), Error>(())
/// ```
impl<T: Real, const N: usize> TwoPhase for DisturbanceObserverBank<T, N> {
    type Input = ([T; N], [T; N]);
    type Eval = ([T; N], [T; N], [T; N]);
    type Output = [T; N];
    type State = ([T; N], [T; N]);

    #[inline]
    fn compute(&self, (current, speed): &([T; N], [T; N])) -> ([T; N], [T; N], [T; N]) {
        let c = self.coefficients();
        let (y_old, u_old) = self.current();
        let (mut y, mut u, mut torque) = ([T::zero(); N], *u_old, [T::zero(); N]);
        if c.b1 != T::zero() {
            lanes::<T, N, true>(
                &c,
                current,
                speed,
                y_old,
                &mut y,
                u_old,
                &mut u,
                &mut torque,
            );
        } else {
            lanes::<T, N, false>(
                &c,
                current,
                speed,
                y_old,
                &mut y,
                u_old,
                &mut u,
                &mut torque,
            );
        }
        (y, u, torque)
    }

    #[inline]
    fn check(&self, _: &([T; N], [T; N]), (_, _, torque): &Self::Eval) -> Result<(), Error> {
        if torque.iter().all(|&t| finite_fast(t)) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "sample" })
        }
    }

    #[inline]
    fn commit(&mut self, (y, u, _): &Self::Eval) {
        let prev = self.b1 != T::zero();
        let (_, y_new, _, u_new) = self.buffers(self.flip);
        *y_new = *y;
        if prev {
            *u_new = *u;
        }
        self.flip = !self.flip;
    }

    #[inline]
    fn output((_, _, torque): &Self::Eval) -> [T; N] {
        *torque
    }

    fn state(&self) -> ([T; N], [T; N]) {
        let (y, u) = self.current();
        (*y, *u)
    }
}

/// A bank's coefficients, with −a (see [`LowPass`]'s note on the SLP vectoriser).
struct Coefficients<T> {
    na: T,
    b0: T,
    b1: T,
    kt: T,
    jg: T,
}

/// The bank's hot loop: every lane's new state into `y_new`/`u_new`, estimates into `torque`;
/// returns whether every estimate is finite. A free function so that its slices are known
/// not to overlap.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lanes<T: Real, const N: usize, const PREV: bool>(
    c: &Coefficients<T>,
    current: &[T; N],
    speed: &[T; N],
    y_old: &[T; N],
    y_new: &mut [T; N],
    u_old: &[T; N],
    u_new: &mut [T; N],
    torque: &mut [T; N],
) -> bool {
    const ACC: usize = 8;
    // one lane m: its new state into the buffers, its estimate into `torque` and the value
    // of the expression (a macro, not a function: the loop then vectorises)
    macro_rules! lane {
        ($m:expr) => {{
            let m = $m;
            let jw = c.jg * speed[m];
            let u = c.kt * current[m] + jw;
            let y = if PREV {
                sub_mul(c.b1 * u_old[m] + c.b0 * u, c.na, y_old[m])
            } else {
                sub_mul(c.b0 * u, c.na, y_old[m])
            };
            let t = y - jw;
            y_new[m] = y;
            if PREV {
                u_new[m] = u;
            }
            torque[m] = t;
            t
        }};
    }
    let mut acc = [T::zero(); ACC];
    for k in 0..N / ACC {
        #[allow(clippy::needless_range_loop)] // the indexed form is the one LLVM vectorises
        for j in 0..ACC {
            acc[j] += lane!(k * ACC + j);
        }
    }
    for m in N - N % ACC..N {
        acc[0] += lane!(m);
    }
    // a non-finite estimate makes its accumulator non-finite; a finite sum that overflows
    // only sends the step to the exact lane-by-lane check
    acc.iter().all(|&a| finite_fast(a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise::Discretisation;
    use crate::motor::MotorParams;
    use crate::observer::disturbance::DisturbanceObserver;

    /// Lanes of a bank against one observer each, for every method: bit-identical estimates,
    /// refused lanes (NaN, infinity, overflow) left as they were, the others stepped, and the
    /// bank's answer equal to "every lane accepted". 37 lanes: four blocks of 8 and a rest.
    fn bank_follows_single_observers<T: Real>() {
        const N: usize = 37;
        for method in Discretisation::ALL {
            let p: ObserverParams<T> = ObserverParams::from_motor(
                &MotorParams::<f64>::paper_motor_1().map(nalgebra::convert),
                nalgebra::convert(300.0),
                method,
            );
            let ts: T = nalgebra::convert(1e-4);
            let mut bank = DisturbanceObserverBank::<T, N>::new(p, ts).unwrap();
            let mut single = [DisturbanceObserver::new(p, ts).unwrap(); N];
            let max: T = T::max_value().unwrap();
            let big = max * nalgebra::convert(0.5);
            for k in 0..60usize {
                let mut i: [T; N] = core::array::from_fn(|m| {
                    nalgebra::convert(((k * 7 + m * 3) % 11) as f64 * 0.1 - 0.4)
                });
                let w: [T; N] =
                    core::array::from_fn(|m| nalgebra::convert(((k + m) % 13) as f64 - 6.0));
                // bad samples on some steps, in the blocks and in the rest
                if k % 10 == 3 {
                    i[k % N] = nalgebra::convert(f64::NAN);
                    i[35] = nalgebra::convert(f64::NAN);
                }
                if k % 10 == 6 {
                    i[(k * 5) % N] = big; // kt·i + J·G·ω stays finite, the filter overflows or not
                    i[0] = max;
                }
                let mut torque = [T::zero(); N];
                let ok = bank.step(&i, &w, &mut torque);
                let mut all = true;
                for m in 0..N {
                    match single[m].step(i[m], w[m]) {
                        Ok(out) => {
                            assert_eq!(torque[m], out.torque, "{method:?} step {k} lane {m}")
                        }
                        Err(_) => {
                            all = false;
                            assert!(!finite_fast(torque[m]), "{method:?} step {k} lane {m}");
                        }
                    }
                    let y = single[m].state().output;
                    assert_eq!(bank.state()[m], y, "{method:?} step {k} lane {m}");
                }
                assert_eq!(ok, all, "{method:?} step {k}");
            }
        }
    }

    #[test]
    fn every_lane_of_a_bank_follows_its_own_observer_bit_for_bit() {
        bank_follows_single_observers::<f64>();
        bank_follows_single_observers::<f32>();
    }

    #[test]
    fn finite_estimates_whose_sum_overflows_are_all_accepted() {
        // each lane's estimate is finite near f64::MAX / 4, but eight of them add up past MAX
        let p = ObserverParams {
            torque_constant: 1.0,
            inertia: 1e-3,
            cutoff: 2e4, // G·Ts = 20: b0 = 1 − e⁻²⁰, the estimate is the input
            method: Discretisation::ZeroOrderHold,
        };
        let mut bank = DisturbanceObserverBank::<f64, 64>::new(p, 1e-3).unwrap();
        let mut one = DisturbanceObserver::new(p, 1e-3).unwrap();
        let i = [f64::MAX / 4.0; 64];
        let w = [0.0; 64];
        let mut torque = [0.0; 64];
        assert!(bank.step(&i, &w, &mut torque));
        let t = one.step(f64::MAX / 4.0, 0.0).unwrap().torque;
        assert!(t.is_finite() && t > f64::MAX / 5.0);
        assert!(torque.iter().all(|&x| x == t));
        assert!(bank.state().iter().all(|&y| y == t));
    }
}
