//! Building the condensed QP once (and again for a new model): the prediction matrices, the
//! Hessian and its factorisation, the constraint rows, the backends.

use super::*;

impl LinearMpc {
    /// Replace the model matrices (LTV use: a new linearisation each step). Rebuilds Γ, H, the
    /// constraint matrix and the solver's factorisation in their workspaces (the matrix
    /// products may allocate packing buffers inside nalgebra): O(N³·n_u²·n_x + n_z³) flops.
    /// Measured with one step after it (bench `mpc_ltv_step_*`, shared machine): ≈ 65 µs at
    /// N = 10 and ≈ 1.2 ms at N = 30 — for a model linearised once (about a trim), prefer
    /// [`LinearMpc::set_affine`], which costs nothing.
    ///
    /// # Errors
    /// Wrong sizes, non-finite entries or a Hessian that is not positive definite; the
    /// controller then keeps its previous model.
    pub fn set_model(
        &mut self,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DVector<f64>,
    ) -> Result<(), MpcError> {
        let (nx, nu) = (self.nx, self.nu);
        for (what, exp, got) in [
            ("A rows", nx, a.nrows()),
            ("A columns", nx, a.ncols()),
            ("B rows", nx, b.nrows()),
            ("B columns", nu, b.ncols()),
            ("c", nx, c.len()),
        ] {
            if exp != got {
                return Err(MpcError::Dimension { what, expected: exp, got });
            }
        }
        if !a.iter().chain(b.iter()).chain(c.iter()).all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("A, B or c"));
        }
        std::mem::swap(&mut self.model.a, &mut self.backup.0);
        std::mem::swap(&mut self.model.b, &mut self.backup.1);
        std::mem::swap(&mut self.model.c, &mut self.backup.2);
        self.model.a.copy_from(a);
        self.model.b.copy_from(b);
        self.model.c.copy_from(c);
        if let Err(e) = self.rebuild() {
            std::mem::swap(&mut self.model.a, &mut self.backup.0);
            std::mem::swap(&mut self.model.b, &mut self.backup.1);
            std::mem::swap(&mut self.model.c, &mut self.backup.2);
            self.rebuild()?;
            return Err(e);
        }
        Ok(())
    }

    /// Replace only the affine term c (cheap: only the free response depends on it).
    ///
    /// # Errors
    /// Wrong size or non-finite entries.
    pub fn set_affine(&mut self, c: &[f64]) -> Result<(), MpcError> {
        if c.len() != self.nx {
            return Err(MpcError::Dimension { what: "c", expected: self.nx, got: c.len() });
        }
        if !c.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("c"));
        }
        self.model.c.as_mut_slice().copy_from_slice(c);
        Ok(())
    }

    /// Γ, ΓᵀQ̄, H and the constraint matrix from the model; (re)creates clarabel's data.
    pub(super) fn rebuild(&mut self) -> Result<(), MpcError> {
        let (nx, nu) = (self.nx, self.nu);
        let (n, m) = (self.settings.horizon, self.settings.control_horizon);
        let mu = m * nu;
        let md = &self.model;
        // Γ_k = A Γ_{k−1} + B E_{min(k−1, M−1)}; in place through one block of workspace.
        // Block row k sees only the moves of stages < k, its first min(k, M)·n_u columns:
        // every product below is restricted to them (≈ 3× fewer flops in H at N = M).
        let seen = |k: usize| k.min(m) * nu;
        self.gamma.fill(0.0);
        for k in 1..=n {
            if k > 1 {
                let cols = seen(k - 1);
                self.gamma_tmp
                    .columns_mut(0, cols)
                    .copy_from(&self.gamma.view(((k - 2) * nx, 0), (nx, cols)));
                self.gamma.view_mut(((k - 1) * nx, 0), (nx, cols)).gemm(
                    1.0,
                    &md.a,
                    &self.gamma_tmp.columns(0, cols),
                    0.0,
                );
            }
            let j = (k - 1).min(m - 1);
            let mut blk = self.gamma.view_mut(((k - 1) * nx, j * nu), (nx, nu));
            blk += &md.b;
        }
        // H_uu = ΓᵀQ̄Γ, column by column through the adjoint recursion (O(N·n_x²) a column,
        // where the product with a stored ΓᵀQ̄ costs O(N·n_x·M·n_u)).
        self.h.fill(0.0);
        // Column c (move block j) has Γ_{k,j} = 0 for k ≤ j: the lower triangle (blocks ≥ j)
        // needs the recursion from stage j + 1 only; the upper one is mirrored below.
        for c in 0..mu {
            let (col, hcol) =
                (self.gamma.column(c), &mut self.h.as_mut_slice()[c * self.nz..c * self.nz + mu]);
            adjoint(md, n, m, c / nu + 1, col.as_slice(), &mut self.adj, hcol);
        }
        for j in 0..m {
            let mult = if j == m - 1 { (n - m + 1) as f64 } else { 1.0 };
            let sd = if j == m - 1 { 1.0 } else { 2.0 };
            for a in 0..nu {
                for b in 0..nu {
                    self.h[(j * nu + a, j * nu + b)] += mult * md.r[(a, b)] + sd * md.s[(a, b)];
                    if j + 1 < m {
                        self.h[(j * nu + a, (j + 1) * nu + b)] -= md.s[(a, b)];
                        self.h[((j + 1) * nu + a, j * nu + b)] -= md.s[(a, b)];
                    }
                }
            }
        }
        for s in mu..self.nz {
            self.h[(s, s)] = self.settings.slack_quadratic;
        }
        // The upper triangle from the lower (which the adjoint recursion computed).
        for c in 0..self.nz {
            for r in c + 1..self.nz {
                self.h[(c, r)] = self.h[(r, c)];
            }
        }
        self.ain.fill(0.0);
        for (ri, row) in self.rows.iter().enumerate() {
            match *row {
                Row::Terminal(i) => {
                    for c in 0..mu {
                        self.ain[(ri, c)] = self.gamma[((n - 1) * nx + i, c)];
                    }
                }
                Row::UMax(j, i) => self.ain[(ri, j * nu + i)] = 1.0,
                Row::UMin(j, i) => self.ain[(ri, j * nu + i)] = -1.0,
                Row::XMax(k, i) | Row::XMin(k, i) => {
                    let sign = if matches!(row, Row::XMax(..)) { 1.0 } else { -1.0 };
                    for c in 0..mu {
                        self.ain[(ri, c)] = sign * self.gamma[((k - 1) * nx + i, c)];
                    }
                    let s = self.soft.iter().position(|&q| q == i).expect("soft component");
                    let col = match self.settings.slack_mode {
                        SlackMode::Shared => mu + s,
                        SlackMode::PerStage => mu + (k - 1) * self.soft.len() + s,
                    };
                    self.ain[(ri, col)] = -1.0;
                }
                Row::Slack(s) => self.ain[(ri, mu + s)] = -1.0,
            }
        }
        match self.settings.solver {
            MpcSolver::Clarabel => {
                self.check_definite()?;
                self.setup_clarabel()?;
            }
            // Its factorisation of H is the definiteness check.
            MpcSolver::CondensedActiveSet => self.setup_condensed()?,
            MpcSolver::DenseActiveSet => self.check_definite()?,
        }
        Ok(())
    }

    /// H positive definite, by a Cholesky factorisation in the preallocated workspace.
    fn check_definite(&mut self) -> Result<(), MpcError> {
        self.h_work.copy_from(&self.h);
        if cholesky_in_place(&mut self.h_work) { Ok(()) } else { Err(MpcError::NotConvex) }
    }

    /// A row's structural pattern: a state row at stage k sees the moves of stages < k
    /// (whatever their values, so an LTV update keeps the pattern); other rows their nonzeros.
    fn row_pattern(&self, ri: usize) -> impl Iterator<Item = usize> + '_ {
        let (n, m, nu) = (self.settings.horizon, self.settings.control_horizon, self.nu);
        let seen = match self.rows[ri] {
            Row::Terminal(_) => n.min(m) * nu,
            Row::XMax(k, _) | Row::XMin(k, _) => k.min(m) * nu,
            _ => 0,
        };
        (0..self.nz).filter(move |&c| c < seen || self.ain[(ri, c)] != 0.0)
    }

    fn setup_condensed(&mut self) -> Result<(), MpcError> {
        if let Backend::Condensed(cb) = &mut self.backend {
            // Same pattern (it depends on the sizes only): refresh the values in place.
            for ri in 0..self.rows.len() {
                for k in cb.rows.ptr[ri]..cb.rows.ptr[ri + 1] {
                    cb.rows.val[k] = self.ain[(ri, cb.rows.col[k])];
                }
            }
            if !cb.qp.set_hessian(&self.h) {
                return Err(MpcError::NotConvex);
            }
            cb.qp.set_rows(&cb.rows);
            cb.warm.clear();
            return Ok(());
        }
        let mut rows = SparseRows::default();
        rows.ptr.push(0);
        for ri in 0..self.rows.len() {
            for c in self.row_pattern(ri) {
                rows.col.push(c);
                rows.val.push(self.ain[(ri, c)]);
            }
            rows.ptr.push(rows.col.len());
        }
        let (n, m) = (self.settings.horizon, self.settings.control_horizon);
        let index: std::collections::HashMap<Row, usize> =
            self.rows.iter().enumerate().map(|(i, r)| (*r, i)).collect();
        let shift = self
            .rows
            .iter()
            .map(|r| {
                let [a, b] = r.shifted(n, m);
                let pick = |x: Option<Row>| x.and_then(|x| index.get(&x).copied()).unwrap_or(usize::MAX);
                [pick(a), pick(b)]
            })
            .collect();
        let mut qp = CondensedQp::new(self.nz, self.rows.len(), self.settings.qp_max_iter);
        if !qp.set_hessian(&self.h) {
            return Err(MpcError::NotConvex);
        }
        qp.set_rows(&rows);
        // At most two shifted rows per active row: no reallocation in `step`.
        let warm = Vec::with_capacity(2 * (self.rows.len() + self.nz));
        self.backend = Backend::Condensed(Box::new(CondensedBackend { qp, rows, shift, warm }));
        Ok(())
    }

    fn setup_clarabel(&mut self) -> Result<(), MpcError> {
        let nz = self.nz;
        let mu = self.settings.control_horizon * self.nu;
        if let Backend::Clarabel(cq) = &mut self.backend {
            // Same patterns: refresh the values in place (no allocation).
            let mut k = 0;
            for j in 0..nz {
                for i in 0..=j {
                    if j < mu || i == j {
                        cq.p_vals[k] = self.h[(i, j)];
                        k += 1;
                    }
                }
            }
            for (v, &(r, c)) in cq.a_vals.iter_mut().zip(&cq.a_pattern) {
                *v = self.ain[(r, c)];
            }
            cq.solver.update_P(&cq.p_vals).map_err(|e| MpcError::Qp(e.to_string()))?;
            cq.solver.update_A(&cq.a_vals).map_err(|e| MpcError::Qp(e.to_string()))?;
            return Ok(());
        }
        let nz = self.nz;
        let m = self.settings.control_horizon;
        let nu = self.nu;
        let mut p_vals = Vec::with_capacity(nz * (nz + 1) / 2);
        let mut colptr = vec![0usize; nz + 1];
        let mut rowval = Vec::new();
        for j in 0..nz {
            for i in 0..=j {
                // Dense upper triangle of the U block; the slack block is diagonal.
                if j < m * nu || i == j {
                    rowval.push(i);
                    p_vals.push(self.h[(i, j)]);
                }
            }
            colptr[j + 1] = rowval.len();
        }
        let mut a_pattern = Vec::new();
        for ri in 0..self.rows.len() {
            a_pattern.extend(self.row_pattern(ri).map(|c| (ri, c)));
        }
        a_pattern.sort_by_key(|&(r, c)| (c, r));
        a_pattern.dedup();
        let mut acol = vec![0usize; nz + 1];
        let mut arow = Vec::with_capacity(a_pattern.len());
        let mut a_vals = Vec::with_capacity(a_pattern.len());
        for &(r, c) in &a_pattern {
            arow.push(r);
            a_vals.push(self.ain[(r, c)]);
            acol[c + 1] += 1;
        }
        for j in 0..nz {
            acol[j + 1] += acol[j];
        }
        let p = CscMatrix::new(nz, nz, colptr, rowval, p_vals.clone());
        let a = CscMatrix::new(self.rows.len(), nz, acol, arow, a_vals.clone());
        let cones = [
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(self.rows.len() - self.n_eq),
        ];
        let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(self.settings.qp_max_iter as u32)
            .build()
            .map_err(|e| MpcError::Qp(e.to_string()))?;
        let q0 = vec![0.0; nz];
        let solver = DefaultSolver::new(&p, &q0, &a, &self.bvec, &cones, settings)
            .map_err(|e| MpcError::Qp(e.to_string()))?;
        self.backend =
            Backend::Clarabel(Box::new(ClarabelQp { solver, p_vals, q_vals: q0, a_pattern, a_vals }));
        Ok(())
    }
}

/// out = ΓᵀQ̄d for a stacked state-space vector d = (d₁..d_N) (N·n_x numbers), out M·n_u
/// numbers, without forming Γ: the adjoint recursion v_k = W_k d_k + Aᵀv_{k+1} (v_{N+1} = 0,
/// W_k = Q, W_N = P, both symmetric) gives out_i = Bᵀv_{i+1} for the free moves i < M − 1 and
/// out_{M−1} = Bᵀ Σ_{t=M}^{N} v_t for the held one. The recursion stops at stage `k_min`
/// (d_k = 0 below it), so only the moves i ≥ k_min − 1 are written. `work`: 3·n_x numbers.
pub(super) fn adjoint(
    md: &MpcModel,
    n: usize,
    m: usize,
    k_min: usize,
    d: &[f64],
    work: &mut [f64],
    out: &mut [f64],
) {
    let (nx, nu) = (md.a.nrows(), md.b.ncols());
    let (v, rest) = work.split_at_mut(nx);
    let (tmp, vsum) = rest.split_at_mut(nx);
    v.fill(0.0);
    vsum.fill(0.0);
    let (a, b) = (md.a.as_slice(), md.b.as_slice());
    let pterm = md.p.as_ref().unwrap_or(&md.q);
    for k in (k_min.max(1)..=n).rev() {
        let w = if k == n { pterm.as_slice() } else { md.q.as_slice() };
        let dk = &d[(k - 1) * nx..k * nx];
        // Column i of A is row i of Aᵀ; W is symmetric: contiguous columns throughout.
        for i in 0..nx {
            let (ai, wi) = (&a[i * nx..(i + 1) * nx], &w[i * nx..(i + 1) * nx]);
            tmp[i] = ai.iter().zip(v.iter()).map(|(x, y)| x * y).sum::<f64>()
                + wi.iter().zip(dk).map(|(x, y)| x * y).sum::<f64>();
        }
        v.copy_from_slice(tmp);
        if k >= m {
            for (s, x) in vsum.iter_mut().zip(v.iter()) {
                *s += x;
            }
        } else {
            // Move i = k − 1 < M − 1.
            for c in 0..nu {
                out[(k - 1) * nu + c] =
                    b[c * nx..(c + 1) * nx].iter().zip(v.iter()).map(|(x, y)| x * y).sum();
            }
        }
    }
    for c in 0..nu {
        out[(m - 1) * nu + c] = b[c * nx..(c + 1) * nx].iter().zip(vsum.iter()).map(|(x, y)| x * y).sum();
    }
}
