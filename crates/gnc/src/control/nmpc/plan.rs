//! A plan: the node values of one OCP solution, read as a time-indexed lookup table.

use super::Interpolation;
use crate::ocp::LglSolution;
use nalgebra::SVector;

/// The control (and state) trajectory of one accepted solve, applied open loop until the next
/// plan takes over.
#[derive(Clone, Debug)]
pub struct Plan<const NX: usize, const NU: usize> {
    /// The solution the plan reads (node times, states, controls).
    pub solution: LglSolution<NX, NU>,
}

impl<const NX: usize, const NU: usize> Plan<NX, NU> {
    /// The plan's first node time (model time units).
    pub fn start(&self) -> f64 {
        self.solution.t.first().copied().unwrap_or(0.0)
    }

    /// The plan's last node time (model time units).
    pub fn end(&self) -> f64 {
        self.solution.t.last().copied().unwrap_or(0.0)
    }

    /// The control at time t: interpolated between the node values as `how` says, held at the
    /// first or last node value outside the horizon.
    pub fn control(&self, t: f64, how: Interpolation) -> SVector<f64, NU> {
        let (ts, us) = (&self.solution.t, &self.solution.u);
        let Some((&t0, &tn)) = ts.first().zip(ts.last()) else { return SVector::zeros() };
        if t <= t0 {
            return us[0];
        }
        if t >= tn {
            return us[us.len() - 1];
        }
        match how {
            Interpolation::Polynomial => self.solution.control_at(t),
            Interpolation::Linear => {
                // ts is increasing: the last node at or before t, then linear to the next.
                let k = ts.partition_point(|&tk| tk <= t) - 1;
                let s = (t - ts[k]) / (ts[k + 1] - ts[k]);
                us[k] + (us[k + 1] - us[k]) * s
            }
        }
    }

    /// The state at time t (the solution's interpolating polynomial; extrapolated outside the
    /// horizon).
    pub fn state(&self, t: f64) -> SVector<f64, NX> {
        self.solution.state_at(t)
    }
}
