//! The plan as `fluidize check` prints it: particles, effects with their reasons, the
//! limits of the DEM and CFD steps, the fluid, coupling, bodies, clumps, metrics, run-time
//! checks and warnings.

use crate::plan::effects::ALL_EFFECTS;
use crate::plan::fluid::MAX_CFL;
use crate::plan::limits::MAX_STEP_FRACTION;
use crate::plan::scene_plan::Plan;
use std::fmt::Write as _;

impl Plan {
    /// The plan as `fluidize check` prints it.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "scene `{}` ({})", self.name, self.source.display());
        let _ = writeln!(
            s,
            "particles: {} in {} material(s); walls: {}",
            self.initial.len(),
            self.materials.len(),
            self.walls.len()
        );
        let _ = writeln!(s, "effects:");
        for e in &self.effects {
            let _ = writeln!(s, "  {:<20} {}", e.name(), e.reason());
        }
        let absent: Vec<&str> = ALL_EFFECTS
            .iter()
            .filter(|e| !self.effects.contains(e))
            .map(|e| e.name())
            .collect();
        if !absent.is_empty() {
            let _ = writeln!(s, "not computed: {}", absent.join(", "));
        }
        let c = &self.dem.contact;
        let _ = writeln!(s, "contact model: {}, rolling: {}", c.model, c.rolling);
        let _ = writeln!(s, "time step limits:");
        for l in &self.dem.limits {
            let _ = writeln!(s, "  {:<26} {:.4e} s   {}", l.name, l.value, l.detail);
        }
        if self.initial.is_empty() {
            let _ = writeln!(s, "DEM: no particles");
        } else if self.frozen {
            let _ = writeln!(s, "DEM: particles frozen, no DEM step is computed");
        } else {
            let steps = match &self.fluid {
                Some(f) => f.steps * f.dem_steps_per_cfd,
                None => self.dem.steps,
            };
            let _ = writeln!(
                s,
                "DEM step: {:.4e} s = {:.3} of the smallest limit (refused above {:.2}); {} steps",
                self.dem.dt, self.dem.fraction_of_limit, MAX_STEP_FRACTION, steps
            );
        }
        let _ = writeln!(
            s,
            "neighbour skin: {:.3e} m; threads: {}",
            self.dem.skin, self.dem.threads
        );
        if let Some(f) = &self.fluid {
            let g = &f.config.grid;
            let _ = writeln!(
                s,
                "fluid: {} x {} x {} cells of {:.3e} x {:.3e} x {:.3e} m, rho = {} kg/m3, mu = {} Pa s, formulation {:?}",
                g.cells[0], g.cells[1], g.cells[2], g.spacing[0], g.spacing[1], g.spacing[2],
                f.config.density, f.config.viscosity, f.config.formulation
            );
            if !f.config.solid.is_empty() {
                let solid = f.config.solid.iter().filter(|x| **x).count();
                let open = &f.config.open_fraction;
                let cut = open.iter().filter(|o| **o > 0.0 && **o < 1.0).count();
                let volume: f64 = open.iter().sum::<f64>() * g.cell_volume();
                let _ = writeln!(
                    s,
                    "fluid.solid: {solid} solid cells; {cut} fluid cells cut by the solid boundary (open share {:.3} to {:.3}); open volume {volume:.4e} m3",
                    open.iter().filter(|o| **o > 0.0).cloned().fold(f64::INFINITY, f64::min),
                    open.iter().filter(|o| **o < 1.0 && **o > 0.0).cloned().fold(0.0, f64::max),
                );
            }
            let _ = writeln!(s, "fluid and coupling limits:");
            for l in &f.limits {
                let _ = writeln!(s, "  {:<26} {:.4e}   {}", l.name, l.value, l.detail);
            }
            let cfl = if f.reference_speed > 0.0 {
                f.reference_speed * f.dt / g.spacing.iter().cloned().fold(f64::INFINITY, f64::min)
            } else {
                0.0
            };
            let _ = writeln!(
                s,
                "CFD step: {:.4e} s (Courant {:.3} at {:.4} m/s; refused above {MAX_CFL}); {} steps; {} DEM steps per CFD step",
                f.dt, cfl, f.reference_speed, f.steps, f.dem_steps_per_cfd
            );
        }
        if let Some(c) = &self.coupling {
            let forces: Vec<&str> = c.forces.iter().map(|f| f.name()).collect();
            let _ = writeln!(
                s,
                "coupling: drag {}, void fraction {} (min {}, smoothing {} m), interpolation {}, forces [{}], exchange {}, two-way {}",
                c.drag,
                c.spreading.model(),
                c.min_void_fraction,
                c.smoothing_length,
                c.interpolation,
                forces.join(", "),
                c.exchange,
                c.two_way
            );
            match c.drag_void_fraction {
                crate::coupling::void_fraction::DragVoidFraction::Cell => {}
                crate::coupling::void_fraction::DragVoidFraction::Neighbourhood => {
                    let _ = writeln!(
                        s,
                        "drag void fraction: neighbourhood, tent kernel of half-width {:.3e} m around each particle (the cells' void fraction stays the fluid's)",
                        c.neighbourhood_width
                    );
                }
                crate::coupling::void_fraction::DragVoidFraction::Profile => {
                    s.push_str("drag void fraction: profile, each cell's solid read as a slab along gravity (twice its centroid high, no thinner than its spread, no denser than the neighbour it lies on; the cells' void fraction stays the fluid's)\n");
                }
            }
        }
        s.push_str(&crate::bodies::report(
            &self.bodies,
            self.coupling.is_some(),
        ));
        s.push_str(&crate::particles::insert::clumps::report(&self.clumps));
        if !self.metrics.is_empty() {
            let names: Vec<&str> = self.metrics.iter().map(|m| m.name()).collect();
            let _ = writeln!(s, "metrics: {}", names.join(", "));
        }
        s.push_str(&self.stability.report());
        if self.warnings.is_empty() {
            let _ = writeln!(s, "warnings: none");
        } else {
            for w in &self.warnings {
                let _ = writeln!(s, "warning: {w}");
            }
        }
        s
    }
}
