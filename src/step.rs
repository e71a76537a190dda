//! The two-phase step that every stepping part of the crate shares: compute, check, commit.
//!
//! A part keeps its configuration (set once, validated by its constructor) apart from its
//! running state (what a step changes). One period is split in three:
//!
//! ```text
//! eval   = compute(state, input)        no state change: every intermediate term
//! check(input, eval) = Ok(())           the finiteness check: a refusal names the bad input
//! state ← commit(eval)                  only after the check passed
//! output = output(eval)                 what `step` returns
//! ```
//!
//! [`TwoPhase::step`] is the three in order, all or nothing: a refused input leaves the state
//! as it was. A loop that steps several parts together computes each, checks once and commits
//! them all (the drive does), which is why the phases are separate.
//!
//! ```
//! use terrain_observer::{Discretisation, Motor, MotorParams, TwoPhase};
//! let mut m = Motor::new(MotorParams::<f64>::paper_motor_1(), 1e-3, Discretisation::ZeroOrderHold)?;
//! let mut twin = m;
//! let eval = TwoPhase::compute(&m, &(12.0, 0.0));
//! assert_eq!(TwoPhase::state(&m), TwoPhase::state(&twin)); // not taken in yet
//! TwoPhase::check(&m, &(12.0, 0.0), &eval)?;
//! TwoPhase::commit(&mut m, &eval);
//! assert_eq!(TwoPhase::step(&mut twin, &(12.0, 0.0))?, eval); // the same bits as one step
//! // from rest, i = Bd[0][0]·V
//! approx::assert_relative_eq!(eval.current, 0.018092824240482516 * 12.0, max_relative = 1e-12);
//! // a refused input changes nothing
//! let before = TwoPhase::state(&m);
//! assert!(TwoPhase::step(&mut m, &(f64::NAN, 0.0)).is_err());
//! assert_eq!(TwoPhase::state(&m), before);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use core::fmt::Debug;

use crate::error::Error;

/// A part stepped in two phases: [`compute`](Self::compute) without changing the state, then
/// [`commit`](Self::commit) what was computed, with the finiteness [`check`](Self::check)
/// between them (see the [module docs](self)).
///
/// ```text
/// eval = compute(x[k], u[k]);   check(u[k], eval)?;   x[k+1] = commit(eval);   y[k] = output(eval)
/// ```
///
/// The law every implementation keeps (the crate's tests check it for each one in f32 and
/// f64): `compute` then `commit` after a passing `check` gives the same state and output as
/// [`step`](Self::step), bit for bit; `check` refuses exactly what `step` refuses, with the
/// same error; and a refused input leaves [`state`](Self::state) unchanged.
///
/// ```
/// use terrain_observer::{Discretisation, Error, LowPass, TwoPhase};
/// // forward Euler at G·Ts = 0.5: y[k] = 0.5·y[k−1] + 0.5·u[k]
/// let mut f = LowPass::new(500.0_f64, 1e-3, Discretisation::ForwardEuler)?;
/// assert_eq!(TwoPhase::step(&mut f, &2.0)?, 1.0);
/// let eval = f.compute(&2.0);
/// assert_eq!(eval.output, 1.5);
/// let bad = f.compute(&f64::INFINITY);
/// assert_eq!(f.check(&f64::INFINITY, &bad), Err(Error::NonFinite { name: "input" }));
/// # Ok::<(), Error>(())
/// ```
pub trait TwoPhase {
    /// One period's input (a tuple of the step's arguments where it takes several).
    type Input;
    /// Everything one period computes: the next state's terms and the output's.
    type Eval;
    /// What [`step`](Self::step) returns.
    type Output;
    /// The running state (the part's configuration is apart from it and never changes in a
    /// step).
    type State: Copy + PartialEq + Debug;

    /// The period's arithmetic on the current state, without changing it.
    fn compute(&self, input: &Self::Input) -> Self::Eval;

    /// Whether `eval`, computed from `input`, may be committed.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the bad input, or the intermediate term that overflowed.
    fn check(&self, input: &Self::Input, eval: &Self::Eval) -> Result<(), Error>;

    /// Takes in `eval`, computed by [`compute`](Self::compute) on the current state and
    /// passed by [`check`](Self::check). Committing an unchecked non-finite one poisons the
    /// state but cannot cause undefined behaviour or a panic.
    fn commit(&mut self, eval: &Self::Eval);

    /// The output of a period from its evaluation.
    fn output(eval: &Self::Eval) -> Self::Output;

    /// The running state.
    fn state(&self) -> Self::State;

    /// One period, all or nothing: [`compute`](Self::compute), [`check`](Self::check), then
    /// [`commit`](Self::commit).
    ///
    /// # Errors
    /// Those of [`check`](Self::check); the state is then unchanged.
    #[inline(always)]
    fn step(&mut self, input: &Self::Input) -> Result<Self::Output, Error> {
        let eval = self.compute(input);
        self.check(input, &eval)?;
        self.commit(&eval);
        Ok(Self::output(&eval))
    }
}
