//! The data file of a deck: the box, `Atoms` (`id type diameter density x y z`) and
//! `Velocities` (`id vx vy vz wx wy wz`) of the initial particles.

use super::{num, AXES};
use crate::backends::liggghts::LiggghtsError;
use crate::particles::InitialParticles;
use crate::plan::Plan;
use std::fmt::Write as _;

/// The text of the LAMMPS data file: header, box, `Atoms` and `Velocities`.
pub fn data_file(plan: &Plan, particles: &InitialParticles) -> Result<String, LiggghtsError> {
    let density = &plan.materials.density;
    let n = particles.len();
    let (lo, hi) = (plan.domain_min, plan.domain_max);
    let mut s = String::with_capacity(160 * n + 512);
    let _ = writeln!(
        s,
        "LAMMPS data file written by fluidize for scene `{}`",
        plan.name
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "{n} atoms");
    let _ = writeln!(s, "{} atom types", density.len());
    let _ = writeln!(s);
    for a in 0..3 {
        let _ = writeln!(s, "{} {} {c}lo {c}hi", num(lo[a]), num(hi[a]), c = AXES[a]);
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "Atoms");
    let _ = writeln!(s);
    for i in 0..n {
        let m = particles.material[i];
        let rho = density
            .get(m as usize)
            .ok_or(LiggghtsError::BadParticleMaterial {
                index: i,
                material: m,
                count: density.len(),
            })?;
        let x = particles.position[i];
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {}",
            i + 1,
            m as usize + 1,
            num(2.0 * particles.radius[i]),
            num(*rho),
            num(x[0]),
            num(x[1]),
            num(x[2])
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "Velocities");
    let _ = writeln!(s);
    for i in 0..n {
        let v = particles.velocity.get(i).copied().unwrap_or_default();
        let w = particles
            .angular_velocity
            .get(i)
            .copied()
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {}",
            i + 1,
            num(v[0]),
            num(v[1]),
            num(v[2]),
            num(w[0]),
            num(w[1]),
            num(w[2])
        );
    }
    Ok(s)
}
