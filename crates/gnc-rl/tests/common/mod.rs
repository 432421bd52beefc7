//! The corridor both Q-learning test files learn on: optimal policy and values known.

use gnc::env::{BoxSpace, Env, Step};

/// Cells 0..=N; start at 0; action −1 or +1 moves one cell (walls hold); reward −1 per step;
/// terminated on reaching N. The shortest episode is N steps.
pub struct Corridor {
    /// The cell.
    pub x: i64,
}

/// The last cell.
pub const N: i64 = 8;

impl Env for Corridor {
    type Obs = [f64; 1];
    type Act = [f64; 1];
    type Info = ();
    type Options = ();
    type Error = std::convert::Infallible;
    fn reset(&mut self, _: Option<u64>, _: Option<&()>) -> Result<([f64; 1], ()), Self::Error> {
        self.x = 0;
        Ok(([0.0], ()))
    }
    fn step(&mut self, a: &[f64; 1]) -> Result<Step<[f64; 1], ()>, Self::Error> {
        self.x = (self.x + if a[0] > 0.0 { 1 } else { -1 }).clamp(0, N);
        let obs = [self.x as f64 / N as f64];
        Ok(Step { obs, reward: -1.0, terminated: self.x == N, truncated: false, info: () })
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::new(vec![-1.0], vec![1.0]).unwrap()
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::new(vec![0.0], vec![1.0]).unwrap()
    }
}
