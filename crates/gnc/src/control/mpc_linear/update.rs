//! Updating the numbers between steps: references, bounds, the previous input.

use super::*;

impl LinearMpc {
    /// Set the reference trajectory r_1..r_N: `r` holds N·n_x numbers, stage after stage.
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_reference(&mut self, r: &[f64]) -> Result<(), MpcError> {
        if r.len() != self.reference.len() {
            return Err(MpcError::Dimension {
                what: "reference",
                expected: self.reference.len(),
                got: r.len(),
            });
        }
        if !r.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("reference"));
        }
        self.reference.as_mut_slice().copy_from_slice(r);
        Ok(())
    }

    /// Set the same reference state (n_x numbers) at every stage.
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_reference_constant(&mut self, r: &[f64]) -> Result<(), MpcError> {
        if r.len() != self.nx {
            return Err(MpcError::Dimension { what: "reference state", expected: self.nx, got: r.len() });
        }
        if !r.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("reference"));
        }
        for chunk in self.reference.as_mut_slice().chunks_exact_mut(self.nx) {
            chunk.copy_from_slice(r);
        }
        Ok(())
    }

    /// Set the input reference u_ref (n_u numbers) that R weighs against (e.g. a trim input).
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_input_reference(&mut self, u: &[f64]) -> Result<(), MpcError> {
        if u.len() != self.nu {
            return Err(MpcError::Dimension { what: "input reference", expected: self.nu, got: u.len() });
        }
        if !u.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("input reference"));
        }
        self.u_ref.as_mut_slice().copy_from_slice(u);
        Ok(())
    }

    /// Change the input bounds (n_u numbers each, input units). Which bounds are finite is
    /// fixed at construction (it decides the QP's rows): a bound that was infinite must stay
    /// infinite and a finite one finite. Cheap: only the right-hand sides change.
    ///
    /// # Errors
    /// Wrong lengths, a change of finiteness, or lower > upper.
    pub fn set_input_bounds(&mut self, u_min: &[f64], u_max: &[f64]) -> Result<(), MpcError> {
        Self::check_bounds("u", &self.model.u_min, &self.model.u_max, u_min, u_max)?;
        self.model.u_min.as_mut_slice().copy_from_slice(u_min);
        self.model.u_max.as_mut_slice().copy_from_slice(u_max);
        Ok(())
    }

    /// Change the soft state bounds (n_x numbers each, state units), under the same rule as
    /// [`LinearMpc::set_input_bounds`].
    ///
    /// # Errors
    /// Wrong lengths, a change of finiteness, or lower > upper.
    pub fn set_state_bounds(&mut self, x_min: &[f64], x_max: &[f64]) -> Result<(), MpcError> {
        Self::check_bounds("x", &self.model.x_min, &self.model.x_max, x_min, x_max)?;
        self.model.x_min.as_mut_slice().copy_from_slice(x_min);
        self.model.x_max.as_mut_slice().copy_from_slice(x_max);
        Ok(())
    }

    fn check_bounds(
        what: &'static str,
        old_lo: &DVector<f64>,
        old_hi: &DVector<f64>,
        lo: &[f64],
        hi: &[f64],
    ) -> Result<(), MpcError> {
        for v in [lo, hi] {
            if v.len() != old_lo.len() {
                return Err(MpcError::Dimension { what, expected: old_lo.len(), got: v.len() });
            }
        }
        for i in 0..lo.len() {
            let same =
                lo[i].is_finite() == old_lo[i].is_finite() && hi[i].is_finite() == old_hi[i].is_finite();
            if !same || !(lo[i] <= hi[i]) || lo[i] == f64::INFINITY || hi[i] == f64::NEG_INFINITY {
                return Err(MpcError::Bounds { what, index: i });
            }
        }
        Ok(())
    }

    /// Set the previous input u_{−1} (for the Δu cost) when the applied input differs from
    /// [`LinearMpc::input`] (after saturation downstream, say). [`LinearMpc::step`] sets it to
    /// its own output otherwise.
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_previous_input(&mut self, u: &[f64]) -> Result<(), MpcError> {
        if u.len() != self.nu {
            return Err(MpcError::Dimension { what: "previous input", expected: self.nu, got: u.len() });
        }
        if !u.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("previous input"));
        }
        self.u_prev.as_mut_slice().copy_from_slice(u);
        Ok(())
    }
}
