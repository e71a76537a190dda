//! Step response of Motor 1 of the paper's Table 1 (as printed): 12 V and a 0.05 N·m load
//! from rest, zero-order hold at 10 kHz, printed every 10 ms with the closed-form steady state.
//!
//! ```sh
//! cargo run --release --example motor_step
//! ```

use terrain_observer::{Discretisation, Motor, MotorParams};

mod cli;

/// Step response of Motor 1 of the paper's Table 1 (as printed): 12 V and a 0.05 N·m load from
/// rest, zero-order hold at 10 kHz, printed every 10 ms with the closed-form steady state.
#[derive(clap::Parser)]
#[command(name = "motor_step", version)]
struct Args {}

fn main() -> Result<(), terrain_observer::Error> {
    let Args {} = cli::parse();
    let params = MotorParams::<f64>::paper_motor_1();
    let ts = 1e-4;
    let (v, load) = (12.0, 0.05);
    let mut motor = Motor::new(params, ts, Discretisation::ZeroOrderHold)?;
    println!("Motor 1 (Table 1 as printed), Ts = {ts} s, V = {v} V, T_load = {load} N·m");
    println!("{:>8} {:>12} {:>14}", "t [ms]", "i [A]", "w [rad/s]");
    for k in 1..=500 {
        let s = motor.step(v, load)?;
        if k % 50 == 0 {
            println!(
                "{:>8.1} {:>12.6} {:>14.6}",
                k as f64 * ts * 1e3,
                s.current,
                s.speed
            );
        }
    }
    let ss = motor.steady_state(v, load);
    println!(
        "steady state (closed form): i = {:.6} A, w = {:.6} rad/s",
        ss.current, ss.speed
    );
    let free = params.steady_state(v, 0.0);
    println!(
        "Table 1 as printed, free-running at {v} V: w = {:.3} rad/s (B as printed leaves the motor nearly still)",
        free.speed
    );
    let p = MotorParams::<f64>::platform_motor_1();
    let sp = p.steady_state(v, 0.0);
    println!(
        "platform reading (B = {:.4e} N·m·s/rad): free-running at {v} V: i = {:.4} A, w = {:.2} rad/s",
        p.viscous_friction, sp.current, sp.speed
    );
    Ok(())
}
