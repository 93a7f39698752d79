//! A fixed workload for instruction counting: 100,000 evaluations of the paper's FIS over the
//! peers' grid. Instruction counts are repeatable where wall time on a shared machine is not:
//!
//! ```text
//! cargo build --release -p fuzzy-mamdani --example profile_loop
//! valgrind --tool=callgrind target/release/examples/profile_loop
//! ```

use fuzzy_mamdani::{Engine, EngineDef, Error};

const EVALUATIONS: u32 = 100_000;

fn main() -> Result<(), Error> {
    let engine = Engine::new(EngineDef::paper())?;
    let mut state = engine.state();
    let mut sum = 0.0;
    for k in 0..EVALUATIONS {
        let time = 0.3 * f64::from(k % 31) / 30.0;
        let error = 2.5 * f64::from(k % 26) / 25.0;
        sum += engine.evaluate(&mut state, &[time, error])?[0];
    }
    println!("mean output over {EVALUATIONS} evaluations: {}", sum / f64::from(EVALUATIONS));
    Ok(())
}
