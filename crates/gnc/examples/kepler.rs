//! An eccentric orbit with Dormand–Prince 5(4): energy drift and periapsis passages located as
//! events (radial velocity crossing zero upward).
//!
//! `cargo run --release -p gnc --example kepler`

use gnc::integrate::{Direction, Dp54, Dp54Settings, Event, Outcome};
use nalgebra::SVector;

fn main() {
    let e: f64 = 0.5;
    let y0 = SVector::<f64, 4>::new(1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt());
    let f = |_t: f64, y: &SVector<f64, 4>| {
        let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
        SVector::<f64, 4>::new(y[2], y[3], -y[0] / r3, -y[1] / r3)
    };
    let energy =
        |y: &SVector<f64, 4>| 0.5 * (y[2] * y[2] + y[3] * y[3]) - 1.0 / (y[0] * y[0] + y[1] * y[1]).sqrt();
    let mut ode =
        Dp54::new(0.0, y0, Dp54Settings { rtol: 1e-12, atol: 1e-14, ..Default::default() }).unwrap();
    // r·v = 0 rising: periapsis.
    let mut events =
        [Event::new(|_t, y: &SVector<f64, 4>| y[0] * y[2] + y[1] * y[3]).direction(Direction::Rising)];
    let mut passages = 0;
    while passages < 5 {
        match ode.integrate_to(&f, 100.0, &mut events).unwrap() {
            Outcome::Event { t, .. } => {
                passages += 1;
                println!(
                    "periapsis {passages} at t = {t:.12} (period 2π = {:.12})",
                    2.0 * std::f64::consts::PI
                );
            }
            Outcome::Reached => break,
        }
    }
    println!(
        "relative energy drift {:.2e}; {:?}",
        (energy(ode.y()) - energy(&y0)) / energy(&y0),
        ode.stats()
    );
}
