//! The native fluid on 1, 2 and 3 threads: the same fields to the last bit (a grid large
//! enough for the slab-ordered sweeps and the pieces, with solid cells, a periodic axis, a
//! bed of varying void fraction and drag, open and closed).

use super::par::{slab_ordered, PIECE};
use super::*;
use crate::fluid::boundary::TimeFunction;
use crate::fluid::spec::FluidSpec;

/// Face velocities, pressure and cell fields after `steps` steps on `threads` threads.
fn run(threads: usize, closed: bool, steps: usize) -> Vec<u64> {
    let cells = [12, 10, 48];
    let grid = Grid::new([0.0; 3], [0.012, 0.01, 0.048], cells, [true, false, false]);
    let n = grid.len();
    let mut cfg = FluidSpec::new(grid.clone(), 1.2, 1.8e-5);
    cfg.gravity = [0.0, 0.0, -9.81];
    cfg.threads = threads;
    // A solid block in a corner of the section, over part of the height.
    cfg.solid = (0..n)
        .map(|c| {
            let [i, j, k] = grid.ijk(c);
            i < 3 && j < 2 && (10..30).contains(&k)
        })
        .collect();
    if closed {
        cfg.initial_velocity = [0.05, 0.0, 0.0];
    } else {
        cfg.boundaries[2][0] = Boundary::VelocityInlet {
            direction: [0.0, 0.0, 0.5],
            speed: TimeFunction::Constant(1.0),
        };
        cfg.boundaries[2][1] = Boundary::PressureOutlet(0.0);
    }
    let mut fluid = NativeFluid::new(cfg).unwrap();
    // A bed in the lower half: eps from 0.4 up, varying across the section and in time.
    let bed = |c: usize, t: f64| {
        let x = grid.centre(grid.ijk(c));
        if x[2] < 0.024 {
            0.4 + 0.2 * (x[2] / 0.024) + 0.05 * (900.0 * x[0] + 700.0 * x[1] + t).sin()
        } else {
            1.0
        }
    };
    let mut old: Vec<f64> = (0..n).map(|c| bed(c, 0.0)).collect();
    for s in 1..=steps {
        let eps: Vec<f64> = (0..n).map(|c| bed(c, s as f64)).collect();
        let ksl: Vec<f64> = eps
            .iter()
            .map(|e| if *e < 1.0 { 2e4 * (1.0 - e) } else { 0.0 })
            .collect();
        let up: Vec<Vec3> = (0..n).map(|c| [0.0, 0.0, 0.01 * (c % 7) as f64]).collect();
        let src = vec![[0.0; 3]; n];
        let ex = FluidExchange {
            void_fraction: &eps,
            void_fraction_old: &old,
            ksl: &ksl,
            particle_velocity: &up,
            explicit_source: &src,
        };
        let r = fluid.advance(2e-4, &ex).unwrap();
        assert!(r.pressure_iterations > 0 && r.momentum_sweeps > 0, "{r:?}");
        old = eps;
    }
    let mut bits: Vec<u64> = fluid.u.iter().flatten().map(|v| v.to_bits()).collect();
    bits.extend(fluid.p.iter().map(|v| v.to_bits()));
    bits.extend(fluid.velocity().iter().flatten().map(|v| v.to_bits()));
    bits.extend(
        fluid
            .solids_pressure_gradient()
            .iter()
            .flatten()
            .map(|v| v.to_bits()),
    );
    bits
}

#[test]
fn one_two_and_three_threads_give_the_same_bits() {
    // The grid takes the threaded paths: slab-ordered sweeps, several pieces.
    let n = 12 * 10 * 48;
    assert!(slab_ordered(n, 48) && n > PIECE);
    for closed in [false, true] {
        let one = run(1, closed, 4);
        for threads in [2, 3] {
            let many = run(threads, closed, 4);
            let differ = one.iter().zip(&many).filter(|(a, b)| a != b).count();
            assert_eq!(
                differ, 0,
                "closed {closed}, {threads} threads: {differ} values differ"
            );
        }
    }
}
