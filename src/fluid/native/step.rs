//! One native fluid step: the PISO sequence (momentum predictor, pressure matrix and
//! right-hand side, correctors) and the cell fields derived from the face velocities.

use crate::fluid::native::faces::{FaceKind, NONE};
use crate::fluid::native::momentum::{self, MomentumInputs};
use crate::fluid::native::par::{self, Par, SharedMut};
use crate::fluid::native::NativeFluid;
use crate::fluid::{CellLocation, FluidError, FluidExchange, FluidStepReport};
use crate::vec3::Vec3;
use std::time::Instant;

impl NativeFluid {
    /// Face pressure gradient, Pa/m (0 on fixed faces).
    #[inline(always)]
    pub(super) fn face_gradient(&self, d: usize, f: usize) -> f64 {
        let fs = &self.faces[d];
        let inv_dx = 1.0 / self.grid.spacing[d];
        let [lo, hi] = fs.cells[f];
        match fs.kind[f] {
            FaceKind::Interior => (self.p[hi as usize] - self.p[lo as usize]) * inv_dx,
            FaceKind::OutletLow => {
                (self.p[hi as usize] - self.outlet_pressure[d][0]) * 2.0 * inv_dx
            }
            FaceKind::OutletHigh => {
                (self.outlet_pressure[d][1] - self.p[lo as usize]) * 2.0 * inv_dx
            }
            FaceKind::Fixed => 0.0,
        }
    }

    /// Axes that carry fluxes between cells (a periodic axis of one cell does not).
    pub(super) fn active_axis(&self, d: usize) -> bool {
        !(self.grid.periodic[d] && self.grid.cells[d] == 1)
    }

    /// Builds the pressure matrix from the momentum diagonals of this step, on pieces of
    /// planes.
    pub(super) fn build_pressure_matrix(&mut self, par: Par) {
        let g = &self.grid;
        let inv_dx2 = g.spacing.map(|h| 1.0 / (h * h));
        let m = &mut self.matrix;
        let diag = SharedMut::new(&mut m.diag);
        let [l0, l1, l2] = &mut m.low;
        let low = [SharedMut::new(l0), SharedMut::new(l1), SharedMut::new(l2)];
        let identity = SharedMut::new(&mut self.identity);
        let active = [0, 1, 2].map(|d| !(g.periodic[d] && g.cells[d] == 1));
        let (faces, solid, eps_face, systems) =
            (&self.faces, &self.solid, &self.eps_face, &self.systems);
        let (pieces, per) = par::plane_pieces(g.cells[2], g.cells[0] * g.cells[1]);
        par.for_each(pieces, |p| {
            for k in p * per..((p + 1) * per).min(g.cells[2]) {
                for j in 0..g.cells[1] {
                    for i in 0..g.cells[0] {
                        let c = g.index(i, j, k);
                        // SAFETY: each piece writes the cells of its own planes only.
                        unsafe {
                            for l in &low {
                                l.set(c, 0.0);
                            }
                            if solid[c] {
                                diag.set(c, 1.0);
                                identity.set(c, true);
                                continue;
                            }
                            let mut sum = 0.0;
                            for d in 0..3 {
                                if !active[d] {
                                    continue;
                                }
                                let fs = &faces[d];
                                for side in 0..2 {
                                    let f = fs.of_cell([i, j, k], side);
                                    let w = eps_face[d][f] * systems[d].dp[f] * inv_dx2[d];
                                    match fs.kind[f] {
                                        FaceKind::Interior => {
                                            sum += w;
                                            if side == 0 {
                                                low[d].set(c, w);
                                            }
                                        }
                                        FaceKind::OutletLow | FaceKind::OutletHigh => {
                                            sum += 2.0 * w
                                        }
                                        FaceKind::Fixed => {}
                                    }
                                }
                            }
                            identity.set(c, sum == 0.0);
                            diag.set(c, if sum == 0.0 { 1.0 } else { sum });
                        }
                    }
                }
            }
        });
        self.pcg.invalidate();
    }

    /// Cell continuity residual (eps - eps_old)/dt + div(eps v), 1/s, with face velocities
    /// `v` on the unknown faces and the fixed values elsewhere.
    pub(super) fn continuity(
        &self,
        ijk: [usize; 3],
        v: &[Vec<f64>; 3],
        eps: f64,
        eps_old: f64,
        dt: f64,
    ) -> f64 {
        let inv_dx = self.grid.spacing.map(|h| 1.0 / h);
        let mut r = (eps - eps_old) / dt;
        for d in 0..3 {
            if !self.active_axis(d) {
                continue;
            }
            let fs = &self.faces[d];
            let fl = fs.of_cell(ijk, 0);
            let fh = fs.of_cell(ijk, 1);
            let vel = |f: usize| {
                if fs.kind[f] == FaceKind::Fixed {
                    self.u[d][f]
                } else {
                    v[d][f]
                }
            };
            r += (self.eps_face[d][fh] * vel(fh) - self.eps_face[d][fl] * vel(fl)) * inv_dx[d];
        }
        r
    }

    /// Right-hand side of the pressure equation from u_hat; returns the closed-domain defect
    /// (its mean: the sum over pieces of planes, added in piece order).
    pub(super) fn build_pressure_rhs(&mut self, par: Par, ex: &FluidExchange, dt: f64) -> f64 {
        let g = &self.grid;
        let inv_dx2 = g.spacing.map(|h| 1.0 / (h * h));
        let mut rhs_v = std::mem::take(&mut self.rhs);
        let rhs = SharedMut::new(&mut rhs_v);
        let (pieces, per) = par::plane_pieces(g.cells[2], g.cells[0] * g.cells[1]);
        let parts = par.map(pieces, |p| {
            let mut sum = 0.0;
            let mut count = 0usize;
            for k in p * per..((p + 1) * per).min(g.cells[2]) {
                for j in 0..g.cells[1] {
                    for i in 0..g.cells[0] {
                        let c = g.index(i, j, k);
                        if self.identity[c] {
                            // SAFETY: each piece writes the cells of its own planes only.
                            unsafe { rhs.set(c, self.p[c]) };
                            continue;
                        }
                        let ijk = [i, j, k];
                        let mut r = -self.continuity(
                            ijk,
                            &self.u_hat,
                            ex.void_fraction[c],
                            ex.void_fraction_old[c],
                            dt,
                        );
                        for d in 0..3 {
                            if !self.active_axis(d) {
                                continue;
                            }
                            let fs = &self.faces[d];
                            for side in 0..2 {
                                let f = fs.of_cell(ijk, side);
                                if matches!(fs.kind[f], FaceKind::OutletLow | FaceKind::OutletHigh)
                                {
                                    let w = 2.0
                                        * self.eps_face[d][f]
                                        * self.systems[d].dp[f]
                                        * inv_dx2[d];
                                    r += w * self.outlet_pressure[d][side];
                                }
                            }
                        }
                        // SAFETY: as above.
                        unsafe { rhs.set(c, r) };
                        sum += r;
                        count += 1;
                    }
                }
            }
            (sum, count)
        });
        self.rhs = rhs_v;
        let (sum, count) = parts
            .into_iter()
            .fold((0.0, 0), |(s, n), (ps, pn)| (s + ps, n + pn));
        if self.has_outlet || count == 0 {
            return 0.0;
        }
        let mean = sum / count as f64;
        for c in 0..g.len() {
            if !self.identity[c] {
                self.rhs[c] -= mean;
            }
        }
        mean
    }

    /// Cell-centred velocity and pressure gradient from the face fields.
    /// The cell-centred velocity and pressure gradient from the faces. The velocity of a
    /// cell is its interstitial velocity from the superficial velocity of its faces,
    /// (eps_f1 u_f1 + eps_f2 u_f2) / (2 eps_c) per component (`void_fraction` the cells'
    /// eps; none: eps = 1): the velocity the particles of the cell see, consistent with the
    /// drag the faces' halves apply (momentum.rs), so the exchange balances exactly.
    pub(super) fn update_cell_fields(&mut self, void_fraction: Option<&[f64]>) {
        let g = &self.grid;
        for k in 0..g.cells[2] {
            for j in 0..g.cells[1] {
                for i in 0..g.cells[0] {
                    let c = g.index(i, j, k);
                    if self.solid[c] {
                        self.velocity[c] = [0.0; 3];
                        self.pressure_gradient[c] = [0.0; 3];
                        continue;
                    }
                    for d in 0..3 {
                        let fs = &self.faces[d];
                        let fl = fs.of_cell([i, j, k], 0);
                        let fh = fs.of_cell([i, j, k], 1);
                        let e = &self.eps_face[d];
                        let superficial = 0.5 * (e[fl] * self.u[d][fl] + e[fh] * self.u[d][fh]);
                        self.velocity[c][d] = superficial / void_fraction.map_or(1.0, |v| v[c]);
                        let mut sum = 0.0;
                        let mut n = 0.0;
                        for f in [fl, fh] {
                            if fs.kind[f] != FaceKind::Fixed {
                                sum += self.face_gradient(d, f);
                                n += 1.0;
                            }
                        }
                        self.pressure_gradient[c][d] = if n > 0.0 { sum / n } else { 0.0 };
                    }
                }
            }
        }
    }

    /// The first non-finite value in the face velocities or pressure, as (quantity, cell).
    pub(super) fn find_non_finite(&self) -> Option<(&'static str, usize)> {
        const NAMES: [&str; 3] = ["velocity x", "velocity y", "velocity z"];
        for d in 0..3 {
            if let Some(f) = self.u[d].iter().position(|v| !v.is_finite()) {
                let [lo, hi] = self.faces[d].cells[f];
                let c = if lo != NONE { lo } else { hi } as usize;
                return Some((NAMES[d], c));
            }
        }
        self.p
            .iter()
            .position(|v| !v.is_finite())
            .map(|c| ("pressure", c))
    }

    pub(super) fn step(
        &mut self,
        dt: f64,
        ex: &FluidExchange,
    ) -> Result<FluidStepReport, FluidError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(FluidError::InvalidTimeStep { dt });
        }
        self.check_exchange(ex)?;
        let t_new = self.time + dt;
        let clock = Instant::now();
        let par = self.threads.par();

        // Boundary values at the new time, last step's mass fluxes, this step's face eps.
        let inlet: [[Vec3; 2]; 3] =
            std::array::from_fn(|a| std::array::from_fn(|s| self.boundaries[a][s].velocity(t_new)));
        for d in 0..3 {
            let fs = &self.faces[d];
            for &(f, side) in &self.inlet_faces[d] {
                self.u[d][f as usize] = inlet[d][side as usize][d];
            }
            let (u, rho) = (&self.u[d], self.density);
            let mass_flux = SharedMut::new(&mut self.mass_flux[d]);
            par.for_pieces(&mut self.eps_face[d], |faces, eps_face| {
                for (e, f) in eps_face.iter_mut().zip(faces) {
                    let [lo, hi] = fs.cells[f];
                    let (mut e_new, mut e_old, mut n) = (0.0, 0.0, 0.0);
                    for c in [lo, hi] {
                        if c != NONE {
                            e_new += ex.void_fraction[c as usize];
                            e_old += ex.void_fraction_old[c as usize];
                            n += 1.0;
                        }
                    }
                    *e = e_new / n;
                    // SAFETY: each piece writes its own faces only.
                    unsafe { mass_flux.set(f, rho * e_old / n * u[f]) };
                }
            });
            // An inlet gives the superficial velocity (volume in per unit area, as a
            // distributor plate does): the interstitial velocity at the face is U / eps of
            // the adjacent cell, and the inflow is eps u = U whatever the bed next to it.
            for (&(f, side), open) in self.inlet_faces[d].iter().zip(&self.inlet_open[d]) {
                let f = f as usize;
                let superficial = inlet[d][side as usize][d] * open;
                self.u[d][f] = superficial / self.eps_face[d][f];
                self.mass_flux[d][f] = self.density * superficial;
            }
        }
        let inputs = MomentumInputs {
            density: self.density,
            viscosity: self.viscosity,
            formulation: self.formulation,
            convection: self.convection,
            gravity: self.gravity,
            dt,
            spacing: self.grid.spacing,
            eps: ex.void_fraction,
            ksl: ex.ksl,
            particle_velocity: ex.particle_velocity,
            explicit_source: ex.explicit_source,
            inlet,
            mass_flux: &self.mass_flux,
        };
        let (faces, u) = (&self.faces, &self.u);
        par.map_mut(&mut self.systems, |d, sys| {
            momentum::assemble(par, &faces[d], &u[d], &inputs, sys);
        });
        let t1 = Instant::now();
        self.seconds[0] += (t1 - clock).as_secs_f64();

        // Momentum predictor with the old pressure.
        let mut momentum_sweeps = 0;
        if self.momentum_max_sweeps > 0 {
            let inlet_speed = inlet
                .iter()
                .flatten()
                .fold(0.0, |m: f64, v| m.max(crate::vec3::norm(*v)));
            let scale = self
                .u
                .iter()
                .flatten()
                .fold(inlet_speed, |m, v| m.max(v.abs()));
            let tolerance = self.momentum_tolerance * scale;
            let mut grads = std::mem::take(&mut self.face_grad);
            let mut u = std::mem::take(&mut self.u);
            let this = &*self;
            let mut pairs: Vec<_> = u.iter_mut().zip(grads.iter_mut()).collect();
            // The three components at once, each with its own pieces.
            let sweeps = par.map_mut(&mut pairs, |d, (u, grad)| {
                par.for_pieces(grad, |faces, grad| {
                    for (g, f) in grad.iter_mut().zip(faces) {
                        *g = this.face_gradient(d, f);
                    }
                });
                momentum::predictor_sweeps(
                    par,
                    &this.faces[d],
                    &this.systems[d],
                    &grad[..],
                    this.momentum_max_sweeps,
                    tolerance,
                    u,
                )
            });
            momentum_sweeps = sweeps.iter().sum();
            drop(pairs);
            self.face_grad = grads;
            self.u = u;
        }
        let t2 = Instant::now();
        self.seconds[1] += (t2 - t1).as_secs_f64();

        // PISO correctors.
        self.build_pressure_matrix(par);
        let tolerance = self.pressure_tolerance / dt;
        let mut iterations = 0;
        let mut residual = 0.0;
        let mut defect = 0.0;
        let mut t_pressure = 0.0;
        for corrector in 0..self.piso_correctors {
            let last = corrector + 1 == self.piso_correctors;
            let relative = if last {
                0.0
            } else {
                self.pressure_relative_tolerance
            };
            let tc = Instant::now();
            let (faces, systems, u) = (&self.faces, &self.systems, &self.u);
            par.map_mut(&mut self.u_hat, |d, u_hat| {
                momentum::h_over_ap(par, &faces[d], &systems[d], &u[d], u_hat);
            });
            defect = self.build_pressure_rhs(par, ex, dt);
            let mean_before = (!self.has_outlet).then(|| self.mean_fluid_pressure());
            let out = self.pcg.solve(
                &self.matrix,
                &self.rhs,
                &mut self.p,
                tolerance,
                relative,
                self.pressure_max_iterations,
            );
            if let Some(mean) = mean_before {
                let shift = self.mean_fluid_pressure() - mean;
                for c in 0..self.p.len() {
                    if !self.solid[c] {
                        self.p[c] -= shift;
                    }
                }
            }
            iterations += out.iterations;
            residual = out.residual * dt;
            if !out.converged {
                return Err(FluidError::PressureNotConverged {
                    iterations: out.iterations,
                    residual,
                    tolerance: self.pressure_tolerance,
                    cell: CellLocation::of(&self.grid, out.worst_cell),
                    time: t_new,
                });
            }
            let mut u = std::mem::take(&mut self.u);
            let this = &*self;
            par.map_mut(&mut u, |d, u| {
                let (fs, u_hat, dp) = (&this.faces[d], &this.u_hat[d], &this.systems[d].dp);
                par.for_pieces(u, |faces, u| {
                    for (u, f) in u.iter_mut().zip(faces) {
                        if fs.kind[f] != FaceKind::Fixed {
                            *u = u_hat[f] - dp[f] * this.face_gradient(d, f);
                        }
                    }
                });
            });
            self.u = u;
            t_pressure += tc.elapsed().as_secs_f64();
        }
        self.seconds[2] += t_pressure;
        let t3 = Instant::now();

        // Cell fields, checks, report.
        if let Some((quantity, c)) = self.find_non_finite() {
            return Err(FluidError::NonFinite {
                quantity,
                cell: CellLocation::of(&self.grid, c),
                time: t_new,
                dt,
                cfl: self.last_cfl,
            });
        }
        self.update_cell_fields(Some(ex.void_fraction));
        self.update_solids_pressure_gradient(ex);
        let (cfl, worst) = self.courant(dt);
        if cfl > self.max_cfl {
            return Err(FluidError::CflExceeded {
                cfl,
                limit: self.max_cfl,
                speed: crate::vec3::norm(self.velocity[worst]),
                cell: CellLocation::of(&self.grid, worst),
                time: t_new,
                dt,
                suggested_dt: dt / cfl,
            });
        }
        let g = &self.grid;
        let (pieces, per) = par::plane_pieces(g.cells[2], g.cells[0] * g.cells[1]);
        let errors = par.map(pieces, |p| {
            let mut error: f64 = 0.0;
            for k in p * per..((p + 1) * per).min(g.cells[2]) {
                for j in 0..g.cells[1] {
                    for i in 0..g.cells[0] {
                        let c = g.index(i, j, k);
                        if !self.identity[c] {
                            let r = self.continuity(
                                [i, j, k],
                                &self.u,
                                ex.void_fraction[c],
                                ex.void_fraction_old[c],
                                dt,
                            );
                            error = error.max(r.abs() * dt);
                        }
                    }
                }
            }
            error
        });
        let continuity_error = errors.into_iter().fold(0.0, f64::max);
        self.last_cfl = cfl;
        self.time = t_new;
        self.seconds[3] += t3.elapsed().as_secs_f64();
        Ok(FluidStepReport {
            momentum_sweeps,
            pressure_iterations: iterations,
            pressure_residual: residual,
            max_cfl: cfl,
            continuity_error,
            closed_domain_defect: defect,
        })
    }

    pub(super) fn mean_fluid_pressure(&self) -> f64 {
        let (mut s, mut n) = (0.0, 0.0);
        for c in 0..self.p.len() {
            if !self.solid[c] {
                s += self.p[c];
                n += 1.0;
            }
        }
        s / n
    }
}
