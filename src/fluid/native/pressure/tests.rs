//! Unit tests of the pressure solvers.

use super::*;

/// A small deterministic generator for test coefficients.
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64) / ((1u64 << 53) as f64)
}

/// A variable-coefficient matrix as the fluid builds it: positive face couplings, the
/// diagonal their sum, plus Dirichlet terms on the faces listed in `dirichlet_axis`.
fn matrix(cells: [usize; 3], periodic: [bool; 3], dirichlet: bool, seed: u64) -> PressureMatrix {
    matrix_with_spread(cells, periodic, dirichlet, seed, 3.0)
}

fn matrix_with_spread(
    cells: [usize; 3],
    periodic: [bool; 3],
    dirichlet: bool,
    seed: u64,
    decades: f64,
) -> PressureMatrix {
    let mut m = PressureMatrix::new(cells, periodic);
    let mut st = seed;
    let [nx, ny, nz] = cells;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = i + nx * (j + ny * k);
                let ijk = [i, j, k];
                for a in 0..3 {
                    let has_low = (ijk[a] > 0 || periodic[a]) && cells[a] > 1;
                    if has_low {
                        // Coefficients spanning decades, as eps^2 / a_P does in a bed.
                        m.low[a][c] = 10f64.powf(decades * (lcg(&mut st) - 0.5));
                    }
                }
            }
        }
    }
    let mut diag = vec![0.0; m.len()];
    m.for_each_row(false, |c, nb| {
        diag[c] = nb.iter().map(|(_, w)| w).sum();
    });
    if dirichlet {
        // Fixed pressure on the top face (z max), as a pressure outlet.
        for j in 0..ny {
            for i in 0..nx {
                diag[i + nx * (j + ny * (nz - 1))] += 2.0;
            }
        }
    }
    m.diag = diag;
    m
}

fn check_solution(m: &PressureMatrix, exact: &[f64], singular: bool) -> usize {
    let n = m.len();
    let mut rhs = vec![0.0; n];
    m.apply(exact, &mut rhs);
    let mut x = vec![0.0; n];
    let mut solver = PcgSolver::new(n);
    let out = solver.solve(m, &rhs, &mut x, 1e-12, 0.0, 2000);
    assert!(out.converged, "{out:?}");
    // The true residual agrees with the recursive one.
    let mut ax = vec![0.0; n];
    m.apply(&x, &mut ax);
    let true_res = rhs
        .iter()
        .zip(&ax)
        .map(|(r, a)| (r - a).abs())
        .fold(0.0, f64::max);
    assert!(true_res < 1e-10, "true residual {true_res}");
    let shift = if singular {
        (x.iter().sum::<f64>() - exact.iter().sum::<f64>()) / n as f64
    } else {
        0.0
    };
    let err = x
        .iter()
        .zip(exact)
        .map(|(a, b)| (a - shift - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-8, "max error {err}");
    out.iterations
}

fn smooth_field(cells: [usize; 3]) -> Vec<f64> {
    let [nx, ny, nz] = cells;
    let mut p = vec![0.0; nx * ny * nz];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let x = (i as f64 + 0.5) / nx as f64;
                let y = (j as f64 + 0.5) / ny as f64;
                let z = (k as f64 + 0.5) / nz as f64;
                p[i + nx * (j + ny * k)] =
                    (2.0 * std::f64::consts::PI * x).sin() * (3.0 * y).cos() + 5.0 * z * z - 1.0;
            }
        }
    }
    p
}

#[test]
fn manufactured_dirichlet_with_a_periodic_axis() {
    let cells = [12, 9, 10];
    let m = matrix(cells, [true, false, false], true, 7);
    let its = check_solution(&m, &smooth_field(cells), false);
    assert!(its < 200, "{its} iterations");
}

#[test]
fn manufactured_singular_all_neumann_and_periodic() {
    // No Dirichlet face: the matrix is singular (constants); rhs = A p is consistent and
    // CG recovers p up to a constant.
    let cells = [8, 11, 6];
    let m = matrix(cells, [true, false, true], false, 11);
    check_solution(&m, &smooth_field(cells), true);
    // Two cells along a periodic axis: both neighbours are the same cell.
    let cells = [2, 7, 5];
    let m = matrix(cells, [true, true, false], true, 3);
    check_solution(&m, &smooth_field(cells), false);
}

/// Iterations of unpreconditioned CG to the same tolerance, for comparison.
fn plain_cg_iterations(m: &PressureMatrix, exact: &[f64]) -> usize {
    let n = m.len();
    let mut b = vec![0.0; n];
    m.apply(exact, &mut b);
    let mut x = vec![0.0; n];
    let mut r = b.clone();
    let mut s = r.clone();
    let mut q = vec![0.0; n];
    let mut rr = dot(&r, &r);
    for it in 1..10000 {
        m.apply(&s, &mut q);
        let alpha = rr / dot(&s, &q);
        for c in 0..n {
            x[c] += alpha * s[c];
            r[c] -= alpha * q[c];
        }
        if max_abs(&r).0 <= 1e-12 {
            return it;
        }
        let rr_new = dot(&r, &r);
        for c in 0..n {
            s[c] = r[c] + rr_new / rr * s[c];
        }
        rr = rr_new;
    }
    10000
}

#[test]
fn mic_beats_no_preconditioning_and_zero_iterations_at_the_solution() {
    let cells = [32, 32, 16];
    let exact = smooth_field(cells);
    // A Poisson matrix (uniform coefficients) and one whose coefficients spread over
    // three decades at random (harder than a bed's smooth eps field).
    for (decades, factor) in [(0.0, 3.0), (3.0, 1.8)] {
        let m = matrix_with_spread(cells, [false; 3], true, 5, decades);
        let its = check_solution(&m, &exact, false);
        let plain = plain_cg_iterations(&m, &exact);
        eprintln!("spread {decades} decades: MIC-PCG {its} iterations, plain CG {plain}");
        assert!(
            its as f64 * factor < plain as f64,
            "MIC {its}, plain {plain}"
        );
    }
    let m = matrix(cells, [false; 3], true, 5);
    let mut rhs = vec![0.0; m.len()];
    m.apply(&exact, &mut rhs);
    let mut x = exact.clone();
    let out = PcgSolver::new(m.len()).solve(&m, &rhs, &mut x, 1e-12, 0.0, 10);
    assert_eq!(out.iterations, 0);
}

/// A bed-like matrix: couplings of 1e-3 (a dense bed's eps^2 / a_P) below `bed` of the
/// height, 1 above, each times a random factor within a decade; cells where `solid` says so
/// are identity rows with no coupling; a fixed pressure on the top face unless `closed`.
fn bed_matrix(
    cells: [usize; 3],
    periodic: [bool; 3],
    closed: bool,
    seed: u64,
    solid: impl Fn([usize; 3]) -> bool,
) -> PressureMatrix {
    let mut m = PressureMatrix::new(cells, periodic);
    let mut st = seed;
    let [nx, ny, nz] = cells;
    let idx = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = idx(i, j, k);
                let ijk = [i, j, k];
                for a in 0..3 {
                    let has_low = (ijk[a] > 0 || periodic[a]) && cells[a] > 1;
                    let mut lo = ijk;
                    lo[a] = if ijk[a] > 0 { ijk[a] - 1 } else { cells[a] - 1 };
                    if has_low && !solid(ijk) && !solid(lo) {
                        let bed = if (k as f64) < 0.4 * nz as f64 {
                            1e-3
                        } else {
                            1.0
                        };
                        m.low[a][c] = bed * 10f64.powf(lcg(&mut st) - 0.5);
                    }
                }
            }
        }
    }
    let mut diag = vec![0.0; m.len()];
    m.for_each_row(false, |c, nb| {
        diag[c] = nb.iter().map(|(_, w)| w).sum();
    });
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = idx(i, j, k);
                if solid([i, j, k]) {
                    diag[c] = 1.0;
                } else if k == nz - 1 && !closed {
                    diag[c] += 2.0;
                }
            }
        }
    }
    m.diag = diag;
    m
}

/// Solves A x = A exact with the given preconditioner; checks x (up to a constant over the
/// fluid cells when `singular`) and returns the iterations.
fn check_with(
    m: &PressureMatrix,
    exact: &[f64],
    singular: bool,
    which: Preconditioner,
    solid: &dyn Fn(usize) -> bool,
) -> usize {
    let n = m.len();
    let mut rhs = vec![0.0; n];
    m.apply(exact, &mut rhs);
    let mut x = vec![0.0; n];
    let mut solver = PcgSolver::with(n, which);
    assert_eq!(solver.preconditioner(), which);
    let out = solver.solve(m, &rhs, &mut x, 1e-12, 0.0, 2000);
    assert!(out.converged, "{which:?} {:?}: {out:?}", m.cells);
    let fluid: Vec<usize> = (0..n).filter(|c| !solid(*c)).collect();
    let shift = if singular {
        fluid.iter().map(|c| x[*c] - exact[*c]).sum::<f64>() / fluid.len() as f64
    } else {
        0.0
    };
    let err = (0..n)
        .map(|c| {
            let s = if solid(c) { 0.0 } else { shift };
            (x[c] - s - exact[c]).abs()
        })
        .fold(0.0, f64::max);
    // The coefficients span 1e-3.5 .. 1e0.5: the error bound is the residual over the
    // smallest eigenvalue.
    assert!(err < 1e-6, "{which:?} {:?}: max error {err}", m.cells);
    out.iterations
}

#[test]
fn multigrid_recovers_exact_solutions_with_jumps_solids_periodic_odd_and_thin_grids() {
    // (cells, periodic, closed, solid cells: a round pipe's corners or a block)
    let cases: [([usize; 3], [bool; 3], bool); 6] = [
        ([17, 13, 23], [true, false, false], false),
        ([16, 16, 24], [false, false, false], false),
        ([15, 1, 41], [false, false, false], false), // one cell thick
        ([1, 9, 33], [true, false, false], true),    // thin, periodic thin axis, closed
        ([12, 11, 14], [true, true, false], true),   // closed and periodic: singular
        ([9, 2, 7], [false, true, true], false),     // two cells on a periodic axis
    ];
    for (cells, periodic, closed) in cases {
        let [nx, ny, _] = cells;
        // Solid corners of the x-y section, as a round pipe in the box grid.
        let solid_ijk = move |[i, j, _]: [usize; 3]| {
            let x = (i as f64 + 0.5) / nx as f64 - 0.5;
            let y = (j as f64 + 0.5) / ny as f64 - 0.5;
            nx > 4 && ny > 4 && x * x + y * y > 0.25
        };
        let m = bed_matrix(cells, periodic, closed, 17, solid_ijk);
        let solid = |c: usize| {
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            solid_ijk([i, j, k])
        };
        let exact = smooth_field(cells);
        let mg = check_with(&m, &exact, closed, Preconditioner::Multigrid, &solid);
        let mic = check_with(&m, &exact, closed, Preconditioner::Mic, &solid);
        eprintln!("{cells:?} {periodic:?} closed {closed}: multigrid {mg}, MIC {mic} iterations");
        assert!(mg <= mic, "multigrid {mg}, MIC {mic} on {cells:?}");
    }
}

#[test]
fn multigrid_iterations_stay_about_flat_with_the_grid() {
    // The bed-like matrix on a grid and on one with 4^3 = 64 times the cells.
    let its = |cells: [usize; 3], which| {
        let m = bed_matrix(cells, [true, false, false], false, 23, |_| false);
        check_with(&m, &smooth_field(cells), false, which, &|_| false)
    };
    let (mg_small, mg_large) = (
        its([12, 12, 12], Preconditioner::Multigrid),
        its([48, 48, 48], Preconditioner::Multigrid),
    );
    let (mic_small, mic_large) = (
        its([12, 12, 12], Preconditioner::Mic),
        its([48, 48, 48], Preconditioner::Mic),
    );
    eprintln!(
        "12^3: multigrid {mg_small}, MIC {mic_small}; 48^3: multigrid {mg_large}, MIC {mic_large}"
    );
    assert!(
        (mg_large as f64) < 1.5 * mg_small as f64,
        "multigrid {mg_small} -> {mg_large}"
    );
    // MIC grows like h^-1/2: twice the iterations for h / 4.
    assert!(
        mg_large < mic_large,
        "multigrid {mg_large}, MIC {mic_large}"
    );
}

/// One V-cycle of the multigrid set up on `m` applied to two random vectors (seed `seed`):
/// <M u, v> = <u, M v> and both positive, as a CG preconditioner must be. Returns the set-up
/// cycle, the first vector and its image.
fn assert_cycle_symmetric_and_positive(
    m: &PressureMatrix,
    seed: u64,
) -> (multigrid::Multigrid, Vec<f64>, Vec<f64>) {
    let n = m.len();
    let mut st = seed;
    let u: Vec<f64> = (0..n).map(|_| lcg(&mut st) - 0.5).collect();
    let v: Vec<f64> = (0..n).map(|_| lcg(&mut st) - 0.5).collect();
    let mut mg = multigrid::Multigrid::default();
    mg.setup(m);
    let (mut mu, mut mv) = (vec![0.0; n], vec![0.0; n]);
    mg.apply(m, &u, &mut mu);
    mg.apply(m, &v, &mut mv);
    let (a, b) = (dot(&mu, &v), dot(&u, &mv));
    assert!((a - b).abs() < 1e-10 * a.abs().max(b.abs()), "{a} != {b}");
    assert!(dot(&mu, &u) > 0.0 && dot(&mv, &v) > 0.0);
    (mg, u, mu)
}

#[test]
fn the_multigrid_cycle_is_symmetric_and_positive() {
    let cells = [11, 6, 20];
    let m = bed_matrix(cells, [false, true, false], false, 5, |[i, _, k]| {
        i == 3 && k > 4
    });
    assert_cycle_symmetric_and_positive(&m, 9);
}

#[test]
fn multigrid_levels_coarsen_only_axes_with_cells() {
    assert_eq!(
        multigrid::level_cells([15, 1, 41]),
        vec![[15, 1, 41], [8, 1, 21], [4, 1, 11]]
    );
    assert_eq!(
        multigrid::level_cells([5, 5, 30]),
        vec![[5, 5, 30], [3, 3, 15], [2, 2, 8]]
    );
    assert_eq!(multigrid::level_cells([4, 4, 4]), vec![[4, 4, 4]]);
}

#[test]
fn multigrid_copes_with_a_closed_pocket_inside_one_aggregate() {
    // A closed domain with a second closed component: two cells in the corner walled in by
    // solid cells, all inside the first 2 x 2 x 2 aggregate, whose coarse row is then empty.
    let cells = [8, 7, 9];
    let pocket = |[i, j, k]: [usize; 3]| j == 0 && k == 0 && i < 2;
    let solid = move |[i, j, k]: [usize; 3]| i < 3 && j < 2 && k < 2 && !pocket([i, j, k]);
    let m = bed_matrix(cells, [false; 3], true, 31, solid);
    let n = m.len();
    let [nx, ny, _] = cells;
    let ijk = |c: usize| [c % nx, (c / nx) % ny, c / (nx * ny)];
    let mut exact = smooth_field(cells);
    for (c, e) in exact.iter_mut().enumerate() {
        if pocket(ijk(c)) {
            *e = 0.0;
        }
    }
    let mut rhs = vec![0.0; n];
    m.apply(&exact, &mut rhs);
    let mut x = vec![0.0; n];
    let out =
        PcgSolver::with(n, Preconditioner::Multigrid).solve(&m, &rhs, &mut x, 1e-12, 0.0, 500);
    assert!(out.converged, "{out:?}");
    let main: Vec<usize> = (0..n)
        .filter(|c| !solid(ijk(*c)) && !pocket(ijk(*c)))
        .collect();
    let shift = main.iter().map(|c| x[*c] - exact[*c]).sum::<f64>() / main.len() as f64;
    for c in 0..n {
        let s = if main.contains(&c) { shift } else { 0.0 };
        assert!(
            (x[c] - s - exact[c]).abs() < 1e-6,
            "cell {:?}: {} against {}",
            ijk(c),
            x[c] - s,
            exact[c]
        );
    }
}

#[test]
fn the_slab_ordered_cycle_is_symmetric_and_the_same_on_any_thread_count() {
    // 36 planes: 9 slabs on a periodic axis, so the last slab is a phase of its own; two
    // slab-ordered levels (10,368 and 1,296 cells), a solid wall inside.
    let cells = [16, 18, 36];
    assert!(crate::fluid::native::par::slab_ordered(16 * 18 * 36, 36));
    let m = bed_matrix(cells, [false, true, true], false, 7, |[i, _, k]| {
        i == 5 && (3..30).contains(&k)
    });
    let n = m.len();
    let (mg, u, mu) = assert_cycle_symmetric_and_positive(&m, 11);
    let mut mg = mg;
    for t in [2, 3] {
        let threads = crate::fluid::native::par::Threads::new(t).unwrap();
        mg.par = threads.par();
        let mut mu_t = vec![0.0; n];
        threads.install(|| mg.apply(&m, &u, &mut mu_t));
        assert!(mu
            .iter()
            .zip(&mu_t)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }
    // And the solve it preconditions: exact, and the same bits on 1 and 2 threads.
    let exact = smooth_field(cells);
    let its = check_with(&m, &exact, false, Preconditioner::Multigrid, &|_| false);
    let mut rhs = vec![0.0; n];
    m.apply(&exact, &mut rhs);
    let solve = |t: usize| {
        let threads = crate::fluid::native::par::Threads::new(t).unwrap();
        let mut s = PcgSolver::with(n, Preconditioner::Multigrid);
        s.set_par(threads.par());
        let mut x = vec![0.0; n];
        let out = threads.install(|| s.solve(&m, &rhs, &mut x, 1e-12, 0.0, 500));
        (out.iterations, x)
    };
    let (i1, x1) = solve(1);
    let (i2, x2) = solve(2);
    assert_eq!(i1, i2);
    assert!(i1 <= its + 1, "{i1} iterations, {its} in check_with");
    assert!(x1.iter().zip(&x2).all(|(x, y)| x.to_bits() == y.to_bits()));
}
