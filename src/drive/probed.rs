//! A drive with the slope probe on it, for two wheels (N = 1) and skid-steer robots of N
//! axles alike: the wrapper owns the probe's ordering, so one `step` is one period.
//!
//! ```text
//! each period:  v*, ψ̇*  += the probe's dither of the last period (the injection below)
//!               out      = drive.step(input with v*, ψ̇*)                 (DriveController)
//!               probe    ← the sides' T̂_s, ω_s, V_s and the drive's heavier side  (SlopeProbe)
//!               drive.set_traction_slope(side, D̂ or none)  when a window ends or the probe stops
//! all or nothing: a period either of them refuses changes neither (the probe is computed
//! and checked between the drive's check and its commit)
//!
//! per side s, over its N wheels k (N = 1: exactly the one wheel):
//!   T̂_s = (1/N) Σ_k T̂_ks            the side's mean reaction torque, N·m at the motor
//!   ω_s = (1/N) Σ_k ω_ks            the side's mean encoder speed, motor rad/s
//!   V_s = max_k |V_ks|              the side's largest commanded |voltage|, V (the headroom
//!                                   is the wheel nearest its limit)
//! injection:  v* += (r/n)(d_L + d_R)/2,   ψ̇* += (r/n)(d_R − d_L)/(2L)
//!             ⇒ every wheel of side s: ω_ks* += d_s                (Geometry::wheel_references)
//! ```
//!
//! What the probe measures on several axles: every wheel of the probed side gets the same
//! dither, and the lock-in reads the side's mean torque against its mean speed, so its
//! response is that of the side's mean wheel, H_s = Σ_k H_k W_k / Σ_k W_k (each wheel's
//! contact response H_k weighted by the amplitude W_k of its speed at the tone). With every
//! wheel of the side on one ground that is each wheel's own response (the contact mass and
//! the slope D̂ = μ'(s)(1 − s) of one wheel, at the drive's per-wheel normal load); on mixed
//! ground, a blend weighted toward the wheels that move most at the tones, the looser ones.
//! The slope is set per side ([`DriveController::set_traction_slope`]), where the drive's
//! slip model reads it (a side whose wheels differ by more than the sides do is taken as
//! mixed ground and uses the mixed-ground slips instead).

use crate::drive::slope::{ProbeOutput, ProbeParams, ProbeSample, SlopeProbe};
use crate::drive::{DriveController, DriveInput, DriveOutput};
use crate::error::Error;
use crate::real::Real;

/// One period of a [`ProbedDrive`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbedOutput<T, const N: usize = 1> {
    /// The drive's output.
    pub drive: DriveOutput<T, N>,
    /// The probe's output (its command already carried out on the drive).
    pub probe: ProbeOutput<T>,
    /// The input the drive stepped with: the caller's, the dither added to v* and ψ̇*.
    pub input: DriveInput<T, N>,
}

/// A [`DriveController`] with a [`SlopeProbe`] on its sides (see the [module docs](self)).
///
/// ```
/// # #[cfg(feature = "sim")] {
/// # use terrain_observer::sim::ground::slip_params;
/// use terrain_observer::drive::probed::ProbedDrive;
/// use terrain_observer::drive::slope::{ProbeParams, ProbePhase};
/// use terrain_observer::{DriveController, DriveInput, DriveParams, Side};
/// let p = DriveParams::<f64>::platform().robust(slip_params());
/// // a skid-steer robot of two axles
/// let mut d = ProbedDrive::new(DriveController::<f64, 2>::new(p)?, ProbeParams::platform())?;
/// let (mut holding, mut probing, mut dither) = (None, None, [0.0; 2]);
/// for k in 0..1000 {
///     // from 0.5 s the left wheels take more current: the left side reads heavier
///     let left = if k > 500 { 0.6 } else { 0.3 };
///     let input = DriveInput {
///         speed_reference: 0.3,
///         yaw_rate_reference: 0.0,
///         current: [[left, 0.3], [left, 0.3]],
///         speed: [[60.0, 60.0], [60.0, 60.0]],
///         supply_voltage: Some(12.0),
///         yaw_rate: None,
///     };
///     let out = d.step(&input)?;
///     // the last period's dither on v*: (r/n)·(d_L + d_R)/2, r/n = 0.05/10
///     approx::assert_relative_eq!(
///         out.input.speed_reference,
///         0.3 + 0.005 * 0.5 * (dither[0] + dither[1]),
///         max_relative = 1e-12
///     );
///     dither = out.probe.dither;
///     match out.probe.phase {
///         ProbePhase::Holding => { holding.get_or_insert(k); }
///         ProbePhase::Probing => { probing.get_or_insert(k); }
///         ProbePhase::Idle => {}
///     }
/// }
/// // the probe starts on the left side after 0.3 s (300 periods) of it heavier
/// assert_eq!(probing.unwrap() - holding.unwrap(), 299);
/// assert_eq!(d.probe().wheel(), Some(Side::Left));
/// # }
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbedDrive<T, const N: usize = 1> {
    drive: DriveController<T, N>,
    probe: SlopeProbe<T>,
}

impl<T: Real, const N: usize> ProbedDrive<T, N> {
    /// The drive `drive` with a probe of settings `probe` (its sample time, wheel, nominal
    /// motors, observer and speed loop the drive's).
    ///
    /// # Errors
    /// [`SlopeProbe::new`]'s.
    pub fn new(drive: DriveController<T, N>, probe: ProbeParams<T>) -> Result<Self, Error> {
        let probe = SlopeProbe::new(probe, drive.params())?;
        Ok(Self { drive, probe })
    }

    /// One period: the dither on the references, the drive, then the probe on the drive's
    /// sides and its command on the drive.
    ///
    /// # Errors
    /// [`DriveController::step`]'s; the probe's ([`Error::NonFinite`] naming `"torque"`,
    /// `"speed"` or `"voltage"` where a side's mean overflows, or `"gain"`); neither part
    /// then changes.
    #[inline(always)]
    pub fn step(&mut self, input: &DriveInput<T, N>) -> Result<ProbedOutput<T, N>, Error> {
        let mut input = *input;
        let probe = &self.probe;
        probe.dither_references(&mut input.speed_reference, &mut input.yaw_rate_reference);
        let supply = input.supply_voltage;
        let (drive, eval) = self.drive.step_then_terms(&input, |t| {
            let mut voltage = [T::zero(); 2];
            for axle in t.speed_loops {
                for (v, o) in voltage.iter_mut().zip(axle) {
                    let x = o.voltage.abs();
                    if x > *v {
                        *v = x;
                    }
                }
            }
            let sample = ProbeSample {
                torque: t.side_torque,
                speed: t.side_speed,
                voltage,
                supply,
                heavier: t.torque.acting_heavier(),
            };
            SlopeProbe::check_sample(&sample)?;
            let eval = probe.compute(&sample);
            probe.check(&eval)?;
            Ok(eval)
        })?;
        self.probe.commit(&eval);
        // (a probe commands only finite positive slopes, which the drive takes)
        eval.out.command.apply_to(&mut self.drive)?;
        Ok(ProbedOutput {
            drive,
            probe: eval.out,
            input,
        })
    }

    /// The drive.
    pub fn drive(&self) -> &DriveController<T, N> {
        &self.drive
    }

    /// The drive, to change its settings between periods (a calibration, the correction,
    /// a traction slope of the caller's own).
    pub fn drive_mut(&mut self) -> &mut DriveController<T, N> {
        &mut self.drive
    }

    /// The probe.
    pub fn probe(&self) -> &SlopeProbe<T> {
        &self.probe
    }

    /// The probe back to idle without dither, and both of the drive's traction slopes
    /// cleared (the drive's other state is kept).
    pub fn reset_probe(&mut self) {
        self.probe.reset();
        for side in [crate::Side::Left, crate::Side::Right] {
            // (clearing is always accepted)
            let _ = self.drive.set_traction_slope(side, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::slope::{DitherParams, ProbePhase, SlopeCommand};
    use crate::drive::{TwoWheelInput, TwoWheelOutput};
    use crate::real::c;
    use crate::{DriveParams, Side};

    /// Short windows and hold, so that windows finish and slopes are set within 2 s.
    fn params<T: Real>() -> (DriveParams<T>, ProbeParams<T>) {
        let p = ProbeParams {
            dither: DitherParams {
                frequencies: [c(20.0), c(40.0)],
                window: c(0.1),
                ..DitherParams::platform()
            },
            hold: c(0.05),
            ..ProbeParams::platform()
        };
        (
            DriveParams::<T>::platform().robust(crate::drive::slip::sand_and_cement()),
            p,
        )
    }

    /// A plant for the tests: the speeds follow their references in part; the left side
    /// is heavier from 0.3 s, and its current answers its speed through a contact-like
    /// lag (g·(ω − ω_f), ω_f the speed through a 5 ms lag: a stiffness with a mass).
    struct Plant<T> {
        lagged: T,
    }

    impl<T: Real> Plant<T> {
        fn step(&mut self, k: usize, reference: [T; 2]) -> ([T; 2], [T; 2]) {
            let speed = reference.map(|r| c::<T>(0.8) * r + c::<T>(10.0));
            self.lagged += c::<T>(0.2) * (speed[0] - self.lagged);
            let heavy = if k > 300 {
                c::<T>(0.3) + c::<T>(0.05) * (speed[0] - self.lagged)
            } else {
                T::zero()
            };
            let current = [
                c::<T>(0.3) + heavy + c::<T>(1e-3) * speed[0],
                c::<T>(0.3) + c::<T>(1e-3) * speed[1],
            ];
            (current, speed)
        }
    }

    fn plant<T: Real>() -> Plant<T> {
        Plant { lagged: c(58.0) }
    }

    fn steps_like_the_probes_protocol<T: Real>() {
        let (dp, pp) = params::<T>();
        let mut both = ProbedDrive::new(DriveController::<T>::new(dp).unwrap(), pp).unwrap();
        let (mut drive, mut probe) = (
            DriveController::<T>::new(dp).unwrap(),
            SlopeProbe::new(pp, &dp).unwrap(),
        );
        let (mut reference, mut finished, mut probing, mut set) = ([c::<T>(60.0); 2], 0, false, 0);
        let mut p = plant::<T>();
        for k in 0..2000 {
            let (current, speed) = p.step(k, reference);
            let mut input = TwoWheelInput {
                speed_reference: c(0.3),
                yaw_rate_reference: T::zero(),
                left_current: current[0],
                right_current: current[1],
                left_speed: speed[0],
                right_speed: speed[1],
                supply_voltage: Some(c(12.0)),
                yaw_rate: None,
            };
            let out = both.step(&DriveInput::from(&input)).unwrap();
            // the protocol by hand: apply, step, update, command
            probe.apply(&mut input);
            let o = TwoWheelOutput::from(drive.step(&input.into()).unwrap());
            let po = probe.update(&o, &input).unwrap();
            po.command.apply_to(&mut drive).unwrap();
            assert_eq!(out.input, DriveInput::from(&input));
            assert_eq!(TwoWheelOutput::from(out.drive), o);
            assert_eq!(out.probe, po);
            finished += usize::from(po.finished);
            set += usize::from(matches!(po.command, SlopeCommand::Set { .. }));
            probing |= po.phase == ProbePhase::Probing;
            reference = [o.left.reference, o.right.reference];
        }
        assert_eq!(both.drive(), &drive);
        assert_eq!(both.probe(), &probe);
        // the run took the probe through its windows, and their slopes reached the drive
        assert!(probing && finished > 10 && set > 10, "{finished} {set}");
        assert!(drive.traction_slope(Side::Left).is_some());
    }

    #[test]
    fn on_two_wheels_it_steps_exactly_like_the_probes_own_protocol_in_both_precisions() {
        steps_like_the_probes_protocol::<f64>();
        steps_like_the_probes_protocol::<f32>();
    }

    fn dithers_every_wheel_of_the_probed_side<T: Real>() {
        let (dp, pp) = params::<T>();
        let mut d = ProbedDrive::new(DriveController::<T, 3>::new(dp).unwrap(), pp).unwrap();
        // the same wheels on two wheels alone
        let mut one = ProbedDrive::new(DriveController::<T>::new(dp).unwrap(), pp).unwrap();
        let (mut reference, mut alone, mut probed) = ([c::<T>(60.0); 2], [c::<T>(60.0); 2], 0);
        let (mut p, mut q) = (plant::<T>(), plant::<T>());
        for k in 0..1500 {
            let (current, speed) = p.step(k, reference);
            let input = DriveInput {
                speed_reference: c(0.3),
                yaw_rate_reference: T::zero(),
                current: [current; 3],
                speed: [speed; 3],
                supply_voltage: Some(c(12.0)),
                yaw_rate: None,
            };
            let dither = d.probe().dither();
            let out = d.step(&input).unwrap();
            // the dither of the last period on the path's references: each side's wheel
            // reference moves by its side's dither
            let (base_l, base_r) = dp.geometry.wheel_references(c(0.3), T::zero());
            let (l, r) = dp
                .geometry
                .wheel_references(out.input.speed_reference, out.input.yaw_rate_reference);
            let eps = c::<T>(1e-3);
            approx::assert_abs_diff_eq!(l, base_l + dither[0], epsilon = eps);
            approx::assert_abs_diff_eq!(r, base_r + dither[1], epsilon = eps);
            // and every axle of a side has the side's reference
            for wheel in &out.drive.wheels {
                assert_eq!(
                    wheel[0].base_reference,
                    out.drive.wheels[0][0].base_reference
                );
                assert_eq!(
                    wheel[1].base_reference,
                    out.drive.wheels[0][1].base_reference
                );
            }
            if out.probe.phase == ProbePhase::Probing {
                // the left side is probed: the right's dither is 0
                assert_eq!(out.probe.wheel, Some(Side::Left));
                assert_eq!(out.probe.dither[1], T::zero());
                probed += usize::from(out.probe.dither[0] != T::zero());
            }
            reference = [
                out.drive.wheels[0][0].reference,
                out.drive.wheels[0][1].reference,
            ];
            let (current, speed) = q.step(k, alone);
            let input = DriveInput {
                current: [current],
                speed: [speed],
                ..DriveInput::default()
            };
            let input = DriveInput {
                speed_reference: c(0.3),
                supply_voltage: Some(c(12.0)),
                ..input
            };
            let out = one.step(&input).unwrap();
            alone = [
                out.drive.wheels[0][0].reference,
                out.drive.wheels[0][1].reference,
            ];
        }
        assert!(probed > 500, "{probed}");
        // every wheel of the side on one ground: the side's slope is within 2 % of the one a
        // two-wheel drive measures on the same wheels (the two drives' corrections differ,
        // and so do their wheels' speeds)
        let (three, two) = (
            d.drive().traction_slope(Side::Left).unwrap(),
            one.drive().traction_slope(Side::Left).unwrap(),
        );
        approx::assert_relative_eq!(three, two, max_relative = c::<T>(0.02));
        assert_eq!(d.drive().traction_slope(Side::Right), None);
    }

    #[test]
    fn on_three_axles_every_wheel_of_the_probed_side_is_dithered_in_both_precisions() {
        dithers_every_wheel_of_the_probed_side::<f64>();
        dithers_every_wheel_of_the_probed_side::<f32>();
    }

    #[test]
    fn a_period_the_drive_refuses_changes_neither_the_drive_nor_the_probe() {
        let (dp, pp) = params::<f64>();
        let mut d = ProbedDrive::new(DriveController::<f64, 2>::new(dp).unwrap(), pp).unwrap();
        let mut reference = [60.0; 2];
        let mut p = plant::<f64>();
        for k in 0..600 {
            let (current, speed) = p.step(k, reference);
            let input = DriveInput {
                speed_reference: 0.3,
                yaw_rate_reference: 0.0,
                current: [current; 2],
                speed: [speed; 2],
                supply_voltage: Some(12.0),
                yaw_rate: None,
            };
            let out = d.step(&input).unwrap();
            reference = [
                out.drive.wheels[0][0].reference,
                out.drive.wheels[0][1].reference,
            ];
        }
        assert_eq!(d.probe().wheel(), Some(Side::Left));
        let before = d;
        let bad = DriveInput {
            speed: [[60.0, f64::NAN], [60.0, 60.0]],
            ..DriveInput::default()
        };
        assert!(d.step(&bad).is_err());
        assert_eq!(d, before);
        d.reset_probe();
        assert_eq!(d.probe().wheel(), None);
        assert_eq!(d.drive().traction_slope(Side::Left), None);
    }
}
