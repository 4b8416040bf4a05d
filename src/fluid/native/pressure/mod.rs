//! The pressure equation of the PISO correctors, sum_faces W_f (p_c - p_nb) = rhs_c: a
//! symmetric 7-point matrix with variable coefficients on the cells of the grid, and its
//! solver, conjugate gradients with one of two preconditioners:
//!
//! - [`mic`]: modified incomplete Cholesky, MIC(0): no setup beyond one sweep, two triangular
//!   sweeps per iteration; its iterations grow like h^-1/2 (N^1/6 in 3-D).
//! - [`multigrid`]: one geometric multigrid V-cycle (symmetric Gauss-Seidel smoothing,
//!   coarse levels of 2 x 2 x 2 cells): a setup of a few sweeps per solve, about twice the
//!   work of MIC per iteration, and an iteration count that stays about flat with N.
//!
//! [`Preconditioner::for_cells`] takes MIC below [`MULTIGRID_FROM_CELLS`] cells and multigrid
//! from there (the crossover measured with `fluidize bench`, docs/benchmarks.md); the
//! environment variable `FLUIDIZE_PRESSURE_PRECONDITIONER` (`mic`, `multigrid`, `auto`)
//! overrides the choice, for the bench and for comparisons. Both stop on the same criterion:
//! max over cells of |rhs - A x| below the tolerance (the continuity error per step the spec
//! sets) or below `relative` times its initial value. Solid cells are identity rows; a closed
//! domain's matrix is singular (the constants), its right-hand side made consistent and the
//! mean of the solution restored by the caller (`step.rs`), as with either preconditioner CG
//! only adds to the solution what the preconditioner returns.
//!
//! Threads (`par`): the matrix product and the vector updates run on pieces of planes or
//! cells, the dot products over fixed pieces added in order (the same bits on any thread
//! count), the multigrid cycle as its module says; MIC's triangular sweeps are sequential
//! by nature and stay so.

mod matrix;
mod mic;
mod multigrid;

pub(crate) use self::matrix::PressureMatrix;
use self::mic::Mic;
use self::multigrid::Multigrid;
use crate::fluid::native::par::{piece, Par, SharedMut, PIECE};

/// From this many cells the pressure solve takes the multigrid preconditioner.
pub(crate) const MULTIGRID_FROM_CELLS: usize = 500;

/// The environment variable that overrides [`Preconditioner::for_cells`].
pub(crate) const PRECONDITIONER_ENV: &str = "FLUIDIZE_PRESSURE_PRECONDITIONER";

/// The preconditioner of the pressure solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Preconditioner {
    Mic,
    Multigrid,
}

impl Preconditioner {
    /// MIC below [`MULTIGRID_FROM_CELLS`] cells, multigrid from there, unless
    /// [`PRECONDITIONER_ENV`] says `mic` or `multigrid` (anything else: this default).
    pub fn for_cells(cells: usize) -> Preconditioner {
        match std::env::var(PRECONDITIONER_ENV).as_deref() {
            Ok("mic") => Preconditioner::Mic,
            Ok("multigrid") => Preconditioner::Multigrid,
            _ if cells >= MULTIGRID_FROM_CELLS => Preconditioner::Multigrid,
            _ => Preconditioner::Mic,
        }
    }
}

/// How a pressure solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PcgOutcome {
    pub iterations: usize,
    /// max over cells of |rhs - A x|.
    pub residual: f64,
    /// The cell of that maximum.
    pub worst_cell: usize,
    pub converged: bool,
}

/// The state of a preconditioner for the current matrix.
#[derive(Debug, Clone)]
enum Precon {
    Mic(Mic),
    Multigrid(Box<Multigrid>),
}

/// Reusable vectors of the preconditioned conjugate-gradient solver (no allocation per solve).
#[derive(Debug, Clone)]
pub(crate) struct PcgSolver {
    r: Vec<f64>,
    z: Vec<f64>,
    s: Vec<f64>,
    q: Vec<f64>,
    precon: Precon,
    /// The preconditioner matches the matrix (reset by [`PcgSolver::invalidate`]).
    factored: bool,
    /// How the loops run (the result is the same either way).
    par: Par,
}

/// max |v| and where.
fn max_abs(v: &[f64]) -> (f64, usize) {
    let mut m = 0.0;
    let mut at = 0;
    for (c, x) in v.iter().enumerate() {
        let a = x.abs();
        // NaN compares false: catch it explicitly so a blow-up is not reported as converged.
        if a > m || a.is_nan() {
            if a.is_nan() {
                return (f64::NAN, c);
            }
            m = a;
            at = c;
        }
    }
    (m, at)
}

/// a . b over the fixed pieces of [`Par::sum`] (the same bits on any thread count).
fn dot_par(par: Par, a: &[f64], b: &[f64]) -> f64 {
    par.sum(a.len(), |r| {
        a[r.clone()].iter().zip(&b[r]).map(|(x, y)| x * y).sum()
    })
}

#[cfg(test)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    dot_par(Par::SEQUENTIAL, a, b)
}

/// x += alpha s, r -= alpha q; returns max |r|, its cell, and whether some r is NaN (the
/// first maximum in index order, as one pass would find it).
fn update(
    par: Par,
    alpha: f64,
    s: &[f64],
    q: &[f64],
    x: &mut [f64],
    r: &mut [f64],
) -> (f64, usize, bool) {
    let (xs, rs) = (SharedMut::new(x), SharedMut::new(r));
    let parts = par.map(s.len().div_ceil(PIECE), |p| {
        let (mut res, mut worst, mut nan) = (0.0, 0, false);
        for c in piece(p, s.len()) {
            // SAFETY: each piece reads and writes its own cells only.
            let rc = unsafe {
                xs.set(c, xs.get(c) + alpha * s[c]);
                let rc = rs.get(c) - alpha * q[c];
                rs.set(c, rc);
                rc
            };
            // NaN fails the comparison and is flagged.
            if rc.abs() > res {
                res = rc.abs();
                worst = c;
            }
            nan |= rc.is_nan();
        }
        (res, worst, nan)
    });
    let (mut res, mut worst, mut nan) = (0.0, 0, false);
    for (m, at, n) in parts {
        if m > res {
            res = m;
            worst = at;
        }
        nan |= n;
    }
    (res, worst, nan)
}

impl PcgSolver {
    /// A solver for `n` cells with the MIC(0) preconditioner.
    #[cfg(test)]
    pub fn new(n: usize) -> PcgSolver {
        PcgSolver::with(n, Preconditioner::Mic)
    }

    /// A solver for `n` cells with the given preconditioner.
    pub fn with(n: usize, which: Preconditioner) -> PcgSolver {
        PcgSolver {
            r: vec![0.0; n],
            z: vec![0.0; n],
            s: vec![0.0; n],
            q: vec![0.0; n],
            precon: match which {
                Preconditioner::Mic => Precon::Mic(Mic::new(n)),
                Preconditioner::Multigrid => Precon::Multigrid(Box::default()),
            },
            factored: false,
            par: Par::SEQUENTIAL,
        }
    }

    /// Runs the solver's loops on the current pool's threads (`Par`), or not.
    pub fn set_par(&mut self, par: Par) {
        self.par = par;
        if let Precon::Multigrid(p) = &mut self.precon {
            p.par = par;
        }
    }

    /// The preconditioner this solver uses.
    pub fn preconditioner(&self) -> Preconditioner {
        match self.precon {
            Precon::Mic(_) => Preconditioner::Mic,
            Precon::Multigrid(_) => Preconditioner::Multigrid,
        }
    }

    /// The matrix changed: rebuild the preconditioner at the next solve.
    pub fn invalidate(&mut self) {
        self.factored = false;
    }

    /// z = M^-1 r.
    fn precondition(&mut self, m: &PressureMatrix) {
        match &mut self.precon {
            Precon::Mic(p) => p.apply(m, &self.r, &mut self.z),
            Precon::Multigrid(p) => p.apply(m, &self.r, &mut self.z),
        }
    }

    /// Solves `m x = rhs` from the initial guess in `x` until max |rhs - m x| <= `tolerance`
    /// or `relative` times its initial value, or `max_iterations`.
    pub fn solve(
        &mut self,
        m: &PressureMatrix,
        rhs: &[f64],
        x: &mut [f64],
        tolerance: f64,
        relative: f64,
        max_iterations: usize,
    ) -> PcgOutcome {
        let n = m.len();
        if self.r.len() != n {
            let par = self.par;
            *self = PcgSolver::with(n, self.preconditioner());
            self.set_par(par);
        }
        let par = self.par;
        m.apply_par(par, x, &mut self.q);
        for c in 0..n {
            self.r[c] = rhs[c] - self.q[c];
        }
        let (mut res, mut worst) = max_abs(&self.r);
        let tolerance = tolerance.max(relative * res);
        if res <= tolerance {
            return PcgOutcome {
                iterations: 0,
                residual: res,
                worst_cell: worst,
                converged: true,
            };
        }
        if !self.factored {
            match &mut self.precon {
                Precon::Mic(p) => p.factor(m),
                Precon::Multigrid(p) => p.setup(m),
            }
            self.factored = true;
        }
        self.precondition(m);
        self.s.copy_from_slice(&self.z);
        let mut rz = dot_par(par, &self.r, &self.z);
        for it in 1..=max_iterations {
            m.apply_par(par, &self.s, &mut self.q);
            let sq = dot_par(par, &self.s, &self.q);
            if sq.is_nan() || sq <= 0.0 || !rz.is_finite() {
                return PcgOutcome {
                    iterations: it,
                    residual: res,
                    worst_cell: worst,
                    converged: false,
                };
            }
            let alpha = rz / sq;
            let nan;
            (res, worst, nan) = update(par, alpha, &self.s, &self.q, x, &mut self.r);
            if nan {
                res = f64::NAN;
            }
            if res <= tolerance {
                return PcgOutcome {
                    iterations: it,
                    residual: res,
                    worst_cell: worst,
                    converged: true,
                };
            }
            if res.is_nan() {
                return PcgOutcome {
                    iterations: it,
                    residual: res,
                    worst_cell: worst,
                    converged: false,
                };
            }
            self.precondition(m);
            let rz_new = dot_par(par, &self.r, &self.z);
            let beta = rz_new / rz;
            rz = rz_new;
            let z = &self.z;
            par.for_pieces(&mut self.s, |cells, s| {
                for (s, z) in s.iter_mut().zip(&z[cells]) {
                    *s = z + beta * *s;
                }
            });
        }
        PcgOutcome {
            iterations: max_iterations,
            residual: res,
            worst_cell: worst,
            converged: false,
        }
    }
}

#[cfg(test)]
mod tests;
