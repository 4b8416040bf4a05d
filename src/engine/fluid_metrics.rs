//! What a coupled run measures on the fluid: the pressure drop between the box's z faces, the
//! open flow area, and the averages over the second half of the run (pressure drop and its
//! fluctuation, the walls' support of the bed, the first body's height and fluid force), put
//! together with the bed's void fraction, the buoyant weight per area, the superficial
//! velocity and the channel's profile error at the end. On an unstructured mesh there are no
//! box faces: the pressure drop and the superficial velocity are NaN, and the flow area is the
//! mesh's volume over the domain's height along gravity.

use crate::engine::coupler::Coupler;
use crate::fluid::{FluidCells, FluidSide};
use crate::grid::Grid;
use crate::output::checkpoint::Checkpoint;
use crate::output::OutputError;
use crate::particles::ParticleState;
use crate::plan::Plan;
use crate::scene::MetricName;
use crate::vec3::{self, Vec3};
use std::collections::BTreeMap;

/// The pressure drop between the z_min and z_max faces, Pa, with the fluid's hydrostatic
/// part removed: each face's pressure is extrapolated linearly from the two cell layers next
/// to it (mean over the open cells of a layer). NaN without a box grid or with one layer.
pub fn pressure_drop(fluid: &dyn FluidSide, density: f64, gravity: Vec3) -> f64 {
    let Some(g) = fluid.grid() else {
        return f64::NAN;
    };
    let [nx, ny, nz] = g.cells;
    let p = fluid.pressure();
    let solid = fluid.solid();
    let layer = |k: usize| -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for j in 0..ny {
            for i in 0..nx {
                let c = g.index(i, j, k);
                if solid.is_empty() || !solid[c] {
                    sum += p[c];
                    n += 1;
                }
            }
        }
        sum / n.max(1) as f64
    };
    if nz < 2 {
        return f64::NAN;
    }
    let bottom = 1.5 * layer(0) - 0.5 * layer(1);
    let top = 1.5 * layer(nz - 1) - 0.5 * layer(nz - 2);
    let height = g.max[2] - g.min[2];
    (bottom - top) + density * gravity[2] * height
}

/// The area open to the flow across the bottom layer of cells, m^2: the cells' open share
/// (`FluidPlan::open_fraction`) or, without one, the cells that are not solid.
pub fn flow_area(grid: &Grid, solid: &[bool], open: &[f64]) -> f64 {
    let [nx, ny, _] = grid.cells;
    let a = grid.spacing[0] * grid.spacing[1];
    let mut sum = 0.0;
    for j in 0..ny {
        for i in 0..nx {
            let c = grid.index(i, j, 0);
            sum += match (open.get(c), solid.get(c)) {
                (Some(o), _) => *o,
                (None, Some(true)) => 0.0,
                _ => 1.0,
            };
        }
    }
    sum * a
}

/// The mean cross-section of an unstructured mesh normal to gravity, m^2: its volume over
/// the domain's extent along gravity (exact for a prismatic pipe along g).
fn mesh_flow_area(volumes: &[f64], plan: &Plan) -> f64 {
    let g = vec3::normalize(plan.gravity);
    let height: f64 = (0..3)
        .map(|a| g[a].abs() * (plan.domain_max[a] - plan.domain_min[a]))
        .sum();
    volumes.iter().sum::<f64>() / height
}

/// Sums over the second half of a coupled run (from CFD step `from`), every CFD step.
#[derive(Debug, Clone, Default)]
pub struct FluidAverages {
    from: u64,
    gravity_unit: Vec3,
    pressure_drops: Vec<f64>,
    dp_sum: f64,
    /// The walls' force on the particles along -g (`wall_support_per_area`), N.
    wall_up_sum: f64,
    wall_up_count: u64,
    body_height_sum: f64,
    body_height_count: u64,
    body_force_sum: f64,
    body_force_count: u64,
    /// The first body's (time, vertical velocity) after every CFD step, when
    /// `velocity_history_error` is asked for.
    body_velocity: Vec<(f64, f64)>,
}

impl FluidAverages {
    /// Averages from the middle of the run's `steps` CFD steps.
    pub fn new(plan: &Plan, steps: u64) -> FluidAverages {
        FluidAverages {
            from: steps / 2,
            gravity_unit: vec3::normalize(plan.gravity),
            ..FluidAverages::default()
        }
    }

    /// Saves the sums so far into `cp` (a coupled run's checkpoint).
    pub fn save(&self, cp: &mut Checkpoint) {
        cp.put_f64("averages.pressure_drops", &self.pressure_drops);
        cp.put_f64(
            "averages.sums",
            &[
                self.dp_sum,
                self.wall_up_sum,
                self.body_height_sum,
                self.body_force_sum,
            ],
        );
        cp.put_u64(
            "averages.counts",
            &[
                self.wall_up_count,
                self.body_height_count,
                self.body_force_count,
            ],
        );
        let (t, v): (Vec<f64>, Vec<f64>) = self.body_velocity.iter().copied().unzip();
        cp.put_f64("averages.body_time", &t);
        cp.put_f64("averages.body_velocity", &v);
    }

    /// Restores what [`FluidAverages::save`] wrote (the window is the plan's).
    pub fn restore(&mut self, cp: &Checkpoint) -> Result<(), OutputError> {
        self.pressure_drops = cp.get_f64("averages.pressure_drops")?.to_vec();
        let sums = cp.get_f64("averages.sums")?;
        let counts = cp.get_u64("averages.counts")?;
        let (t, v) = (
            cp.get_f64("averages.body_time")?,
            cp.get_f64("averages.body_velocity")?,
        );
        if sums.len() != 4 || counts.len() != 3 || t.len() != v.len() {
            return Err(OutputError::BadCheckpoint {
                path: "checkpoint".into(),
                reason: "averages.*: sections of the wrong lengths".into(),
            });
        }
        [
            self.dp_sum,
            self.wall_up_sum,
            self.body_height_sum,
            self.body_force_sum,
        ] = [sums[0], sums[1], sums[2], sums[3]];
        [
            self.wall_up_count,
            self.body_height_count,
            self.body_force_count,
        ] = [counts[0], counts[1], counts[2]];
        self.body_velocity = t.iter().copied().zip(v.iter().copied()).collect();
        Ok(())
    }

    /// Whether CFD step `step` (0-based) is in the averaging window.
    pub fn counts(&self, step: u64) -> bool {
        step >= self.from
    }

    /// After the coupling of CFD step `step`: the fluid's force on the first body.
    pub fn coupled(&mut self, step: u64, coupler: Option<&Coupler>) {
        if let (Some(f), true) = (
            coupler.and_then(|c| c.first_body_fluid_force()),
            self.counts(step),
        ) {
            self.body_force_sum += f[2];
            self.body_force_count += 1;
        }
    }

    /// After CFD step `step` and the particles' interval, at time `time`: the pressure drop
    /// `dp`, the walls' force on the particles and the first body's height (and velocity,
    /// every step, for `velocity_history_error`).
    pub fn stepped(
        &mut self,
        step: u64,
        time: f64,
        dp: f64,
        particles: Option<(&ParticleState, Option<Vec3>)>,
        plan: &Plan,
    ) {
        if let (Some((s, _)), true) = (
            particles,
            plan.metrics.contains(&MetricName::VelocityHistoryError),
        ) {
            if let Some(k) = s.id.iter().position(|i| i.0 == 0) {
                self.body_velocity.push((time, s.velocity[k][2]));
            }
        }
        if !self.counts(step) {
            return;
        }
        self.dp_sum += dp;
        self.pressure_drops.push(dp);
        if let Some(f) = particles.and_then(|(_, wall)| wall) {
            self.wall_up_sum -= vec3::dot(f, self.gravity_unit);
            self.wall_up_count += 1;
        }
        if let (Some((s, _)), false) = (particles, plan.bodies.is_empty()) {
            if let Some(k) = s.id.iter().position(|i| i.0 == 0) {
                self.body_height_sum += s.position[k][2] - plan.domain_min[2];
                self.body_height_count += 1;
            }
        }
    }

    /// The metrics measured on the fluid at the end of the run, into `out`.
    pub fn finish(
        &self,
        plan: &Plan,
        fluid: &dyn FluidSide,
        coupler: Option<&Coupler>,
        particles: Option<&ParticleState>,
        out: &mut BTreeMap<String, f64>,
    ) {
        let fplan = plan.fluid.as_ref().expect("a run with a fluid");
        let density = fplan.config.density;
        let dp_count = self.pressure_drops.len();
        let dp_mean = if plan.frozen || dp_count == 0 {
            pressure_drop(fluid, density, plan.gravity)
        } else {
            self.dp_sum / dp_count as f64
        };
        out.insert("pressure_drop".to_string(), dp_mean);
        // Its fluctuation: the standard deviation over the same averaging window (the second
        // half of the run, every CFD step).
        if !plan.frozen && dp_count > 1 {
            let n = dp_count as f64;
            let var = self
                .pressure_drops
                .iter()
                .map(|p| (p - dp_mean) * (p - dp_mean))
                .sum::<f64>()
                / (n - 1.0);
            out.insert("pressure_drop_std".to_string(), var.sqrt());
        }
        if self.body_force_count > 0 {
            out.insert(
                "sphere_fluid_force_z".to_string(),
                self.body_force_sum / self.body_force_count as f64,
            );
        }
        if let Some(b) = plan.bodies.first() {
            if plan.metrics.contains(&MetricName::VelocityHistoryError) {
                out.insert(
                    "velocity_history_error".to_string(),
                    crate::metrics::velocity_history_error(
                        &self.body_velocity,
                        &b.reference_velocity,
                    ),
                );
            }
        }
        if self.body_height_count > 0 {
            out.insert(
                "sphere_height_mean".to_string(),
                self.body_height_sum / self.body_height_count as f64,
            );
        }
        let cells = fluid.cells();
        let area = match cells {
            FluidCells::Grid(grid) => flow_area(grid, fluid.solid(), &fplan.config.open_fraction),
            FluidCells::Mesh(mesh) => mesh_flow_area(&mesh.volumes, plan),
        };
        let g = vec3::norm(plan.gravity);
        if let Some(s) = particles {
            let mut w = 0.0;
            for i in 0..s.len() {
                let v = 4.0 / 3.0 * std::f64::consts::PI * s.radius[i].powi(3);
                w += (s.mass[i] / v - density) * g * v;
            }
            out.insert("buoyant_weight_per_area".to_string(), w / area);
            let bed = crate::metrics::without_bodies(s, plan.bodies.len() as u64);
            out.insert(
                "bed_void_fraction".to_string(),
                crate::metrics::bed_void_fraction(&bed, plan.domain_min[2], area),
            );
            out.insert(
                "bed_surface_height".to_string(),
                crate::metrics::bed_surface_height(&bed, plan.domain_min[2]),
            );
            if self.wall_up_count > 0 {
                out.insert(
                    "wall_support_per_area".to_string(),
                    self.wall_up_sum / self.wall_up_count as f64 / area,
                );
            }
            if let Some(c) = coupler {
                let bed = crate::metrics::without_bodies(s, plan.bodies.len() as u64);
                let h = plan.domain_min[2] + crate::metrics::bed_height(&bed, plan.domain_min[2]);
                let (mut sum, mut n) = (0.0, 0usize);
                for (cell, e) in c.eps.iter().enumerate() {
                    if cells.centre(cell)[2] < h {
                        sum += e;
                        n += 1;
                    }
                }
                out.insert(
                    "void_fraction_mean".to_string(),
                    if n > 0 { sum / n as f64 } else { f64::NAN },
                );
            }
        }
        let inflow = -fluid.boundary_flow_rate(2, 0);
        out.insert("superficial_velocity".to_string(), inflow / area);
        if let (true, FluidCells::Grid(grid)) = (
            plan.metrics.contains(&MetricName::ChannelProfileError),
            cells,
        ) {
            out.insert(
                "channel_profile_error".to_string(),
                channel_profile_error(grid, fluid),
            );
        }
    }
}

/// The last cell column before x_max against Poiseuille's profile for the mean inflow
/// velocity through x_min (walls at y_min and y_max, h apart), over 1.5 times the mean.
fn channel_profile_error(grid: &Grid, fluid: &dyn FluidSide) -> f64 {
    let [nx, ny, nz] = grid.cells;
    let h = grid.max[1] - grid.min[1];
    let u_mean = -fluid.boundary_flow_rate(0, 0) / (h * (grid.max[2] - grid.min[2]));
    let mut worst = 0.0f64;
    for k in 0..nz {
        for j in 0..ny {
            let y = grid.centre([nx - 1, j, k])[1] - grid.min[1];
            let exact = 6.0 * u_mean * y * (h - y) / (h * h);
            let u = fluid.velocity()[grid.index(nx - 1, j, k)][0];
            worst = worst.max((u - exact).abs());
        }
    }
    worst / (1.5 * u_mean).abs()
}
