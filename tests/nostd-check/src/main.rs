//! Links `terrain-observer` into a `#![no_std]` binary and runs it: exit code 0 means the
//! motor reached the closed-form steady state.
#![no_std]
#![no_main]

use core::panic::PanicInfo;
use terrain_observer::{Discretisation, Motor, MotorParams};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

fn check() -> Result<bool, terrain_observer::Error> {
    let mut m = Motor::new(
        MotorParams::<f32>::paper_motor_1(),
        1e-4,
        Discretisation::ZeroOrderHold,
    )?;
    for _ in 0..5000 {
        m.step(12.0, 0.05)?;
    }
    let ss = m.steady_state(12.0, 0.05);
    let ok32 = (m.state().speed - ss.speed).abs() < 1e-4;
    let mut m = Motor::new(
        MotorParams::<f64>::platform_motor_2(),
        1e-3,
        Discretisation::Tustin,
    )?;
    for _ in 0..20_000 {
        m.step(6.0, 0.0)?;
    }
    let ss = m.steady_state(6.0, 0.0);
    Ok(ok32 && (m.state().speed - ss.speed).abs() < 1e-6 * ss.speed)
}

/// The C runtime calls this.
#[unsafe(no_mangle)]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    match check() {
        Ok(true) => 0,
        Ok(false) => 1,
        Err(_) => 2,
    }
}
