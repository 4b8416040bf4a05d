//! Building the native fluid from a [`FluidSpec`]: the checks of the spec, the staggered
//! faces, the inlets, the initial velocity and the hydrostatic pressure.

use crate::fluid::boundary::{self, Boundary};
use crate::fluid::native::faces::{self, FaceKind, NONE};
use crate::fluid::native::momentum::MomentumSystem;
use crate::fluid::native::par::Threads;
use crate::fluid::native::pressure::{PcgSolver, Preconditioner, PressureMatrix};
use crate::fluid::native::NativeFluid;
use crate::fluid::spec::FluidSpec;
use crate::fluid::FluidError;

fn config_error(field: &'static str, value: impl std::fmt::Display, expected: &str) -> FluidError {
    FluidError::InvalidConfig {
        field,
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

impl NativeFluid {
    /// Checks the configuration and sets up the fields: face velocities from
    /// `initial_velocity` (walls and inlets at their values), the hydrostatic pressure.
    pub fn new(config: FluidSpec) -> Result<NativeFluid, FluidError> {
        let FluidSpec {
            grid,
            density,
            viscosity,
            formulation,
            convection,
            gravity,
            boundaries,
            solid,
            open_fraction,
            initial_velocity,
            piso_correctors,
            momentum_max_sweeps,
            momentum_tolerance,
            pressure_tolerance,
            pressure_relative_tolerance,
            pressure_max_iterations,
            max_cfl,
            threads,
        } = config;
        let positive = |field, v: f64, unit: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(config_error(
                    field,
                    v,
                    &format!("a positive, finite number ({unit})"),
                ))
            }
        };
        if grid.is_empty() {
            return Err(config_error(
                "grid.cells",
                format!("{:?}", grid.cells),
                "at least one cell per axis",
            ));
        }
        for a in 0..3 {
            positive(
                "grid.spacing",
                grid.spacing[a],
                "m, max > min on every axis",
            )?;
        }
        positive("density", density, "kg/m^3")?;
        positive("viscosity", viscosity, "Pa s")?;
        positive(
            "pressure_tolerance",
            pressure_tolerance,
            "volume fraction per step, e.g. 1e-9",
        )?;
        positive("max_cfl", max_cfl, "e.g. 5")?;
        if !(0.0..1.0).contains(&pressure_relative_tolerance) {
            return Err(config_error(
                "pressure_relative_tolerance",
                pressure_relative_tolerance,
                "a factor in [0, 1), e.g. 0.01",
            ));
        }
        positive(
            "momentum_tolerance",
            momentum_tolerance,
            "a fraction of the largest velocity, e.g. 1e-6",
        )?;
        if piso_correctors < 2 {
            return Err(config_error(
                "piso_correctors",
                piso_correctors,
                "2 or more (PISO needs at least two correctors)",
            ));
        }
        if pressure_max_iterations == 0 {
            return Err(config_error("pressure_max_iterations", 0, "1 or more"));
        }
        if !gravity.iter().all(|g| g.is_finite()) {
            return Err(config_error(
                "gravity",
                format!("{gravity:?}"),
                "a finite vector, m/s^2",
            ));
        }
        if !initial_velocity.iter().all(|g| g.is_finite()) {
            return Err(config_error(
                "initial_velocity",
                format!("{initial_velocity:?}"),
                "a finite vector, m/s",
            ));
        }
        boundary::validate(&boundaries, grid.periodic)?;
        let n = grid.len();
        let solid = if solid.is_empty() {
            vec![false; n]
        } else {
            solid
        };
        if solid.len() != n {
            return Err(config_error(
                "solid",
                format!("{} cells", solid.len()),
                &format!("one entry per grid cell ({n}) or none"),
            ));
        }
        if solid.iter().all(|s| *s) {
            return Err(config_error(
                "solid",
                "every cell solid",
                "at least one fluid cell",
            ));
        }
        if !(open_fraction.is_empty()
            || (open_fraction.len() == n && open_fraction.iter().all(|o| (0.0..=1.0).contains(o))))
        {
            return Err(config_error(
                "open_fraction",
                format!("{} cells", open_fraction.len()),
                &format!("one share in [0, 1] per grid cell ({n}) or none"),
            ));
        }
        let threads = Threads::new(threads)
            .map_err(|e| config_error("threads", threads, &format!("threads that start ({e})")))?;
        let faces = faces::build(&grid, &boundaries, &solid);
        let mut outlet_pressure = [[0.0; 2]; 3];
        let mut has_outlet = false;
        let mut reference: Option<(usize, usize, f64)> = None;
        for a in 0..3 {
            for s in 0..2 {
                if let Boundary::PressureOutlet(p) = boundaries[a][s] {
                    outlet_pressure[a][s] = p;
                    has_outlet = true;
                    reference.get_or_insert((a, s, p));
                }
            }
        }
        let inlet_faces: [Vec<(u32, u8)>; 3] = std::array::from_fn(|d| {
            let fs = &faces[d];
            (0..fs.len())
                .filter_map(|f| {
                    let [lo, hi] = fs.cells[f];
                    let side = if lo == NONE {
                        0
                    } else if hi == NONE {
                        1
                    } else {
                        return None;
                    };
                    let cell = if side == 0 { hi } else { lo } as usize;
                    let inlet = matches!(boundaries[d][side], Boundary::VelocityInlet { .. });
                    (inlet && !solid[cell]).then_some((f as u32, side as u8))
                })
                .collect()
        });
        let inlet_open: [Vec<f64>; 3] = std::array::from_fn(|d| {
            let fs = &faces[d];
            inlet_faces[d]
                .iter()
                .map(|&(f, side)| {
                    let [lo, hi] = fs.cells[f as usize];
                    let cell = if side == 0 { hi } else { lo } as usize;
                    open_fraction.get(cell).copied().unwrap_or(1.0)
                })
                .collect()
        });
        let mut u: [Vec<f64>; 3] = std::array::from_fn(|d| {
            let fs = &faces[d];
            (0..fs.len())
                .map(|f| {
                    if fs.kind[f] == FaceKind::Fixed {
                        0.0
                    } else {
                        initial_velocity[d]
                    }
                })
                .collect()
        });
        for d in 0..3 {
            for &(f, side) in &inlet_faces[d] {
                u[d][f as usize] = boundaries[d][side as usize].velocity(0.0)[d];
            }
        }
        // Hydrostatic pressure from the first outlet (or 0 at the grid's min corner).
        let mut x_ref = grid.min;
        let mut p_ref = 0.0;
        if let Some((a, s, p)) = reference {
            x_ref[a] = if s == 0 { grid.min[a] } else { grid.max[a] };
            p_ref = p;
        }
        let p: Vec<f64> = (0..n)
            .map(|c| {
                let x = grid.centre(grid.ijk(c));
                let mut p = p_ref;
                for a in 0..3 {
                    if !grid.periodic[a] {
                        p += density * gravity[a] * (x[a] - x_ref[a]);
                    }
                }
                p
            })
            .collect();
        let face_len = |d: usize| faces[d].len();
        let mut fluid = NativeFluid {
            density,
            viscosity,
            formulation,
            convection,
            gravity,
            outlet_pressure,
            has_outlet,
            piso_correctors,
            momentum_max_sweeps,
            momentum_tolerance,
            pressure_tolerance,
            pressure_relative_tolerance,
            pressure_max_iterations,
            max_cfl,
            inlet_faces,
            inlet_open,
            u_hat: std::array::from_fn(|d| vec![0.0; face_len(d)]),
            face_grad: std::array::from_fn(|d| vec![0.0; face_len(d)]),
            mass_flux: std::array::from_fn(|d| vec![0.0; face_len(d)]),
            eps_face: std::array::from_fn(|d| vec![1.0; face_len(d)]),
            systems: std::array::from_fn(|d| MomentumSystem::new(face_len(d))),
            u,
            p,
            rhs: vec![0.0; n],
            identity: vec![false; n],
            matrix: PressureMatrix::new(grid.cells, grid.periodic),
            pcg: {
                let mut pcg = PcgSolver::with(n, Preconditioner::for_cells(n));
                pcg.set_par(threads.par());
                pcg
            },
            threads,
            velocity: vec![[0.0; 3]; n],
            pressure_gradient: vec![[0.0; 3]; n],
            solids_pressure_gradient: Vec::new(),
            open_fraction,
            time: 0.0,
            last_cfl: 0.0,
            seconds: [0.0; 4],
            faces,
            solid,
            boundaries,
            grid,
        };
        fluid.update_cell_fields(None);
        fluid.last_cfl = fluid.courant(1.0).0;
        Ok(fluid)
    }
}
