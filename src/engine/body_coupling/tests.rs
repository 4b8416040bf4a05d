//! Tests of the body coupling: the exchange balances to round-off for every model, the
//! fluid takes the body's torque, the fixed body's drag is Ergun's of its fictitious packing.

use super::*;
use crate::coupling::drag::ergun::ergun_beta;
use crate::coupling::exchange::{exchange_into, fluid_force_total, ExchangeFields};
use crate::coupling::exchange::{ExchangeMode, ParticleExchange};
use crate::coupling::interpolate::gather;
use crate::coupling::void_fraction::{spread_solid_volume_into, void_fraction_from_solid_into};
use crate::particles::ParticleId;

const RHO: f64 = 1.2;
const MU: f64 = 1.8e-5;

/// A 40 mm body (id 0) at the centre of a 0.1 m box of 10 mm cells, with 2 mm bed
/// particles on a 3 mm lattice around it (those inside it left out).
fn scene(d_fic: f64) -> (Grid, ParticleState, BodyCoupler) {
    scene_with(d_fic, BodyModel::Fictitious)
}

fn scene_with(d_fic: f64, model: BodyModel) -> (Grid, ParticleState, BodyCoupler) {
    let grid = Grid::new([0.0; 3], [0.1; 3], [10, 10, 10], [false; 3]);
    let mut s = ParticleState::default();
    let mut push = |x: Vec3, r: f64, v: Vec3| {
        s.id.push(ParticleId(s.id.len() as u64));
        s.position.push(x);
        s.velocity.push(v);
        s.angular_velocity.push([0.0; 3]);
        s.radius.push(r);
        s.mass.push(2500.0 * forces::sphere_volume(2.0 * r));
        s.inertia.push(0.0);
        s.material.push(0);
    };
    push([0.05; 3], 0.02, [0.0, 0.01, -0.02]);
    let n = 33;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = [
                    0.0015 + 0.003 * i as f64,
                    0.0015 + 0.003 * j as f64,
                    0.0015 + 0.003 * k as f64,
                ];
                if vec3::norm(vec3::sub(x, [0.05; 3])) > 0.021 {
                    push(x, 0.001, [0.001 * (i % 3) as f64, 0.0, 0.002]);
                }
            }
        }
    }
    let plan = BodyPlan {
        id: 0,
        radius: 0.02,
        model,
        reason: String::new(),
        d_fic,
        alpha_fic: 0.74,
        eta: 1e-5,
        reference_velocity: Vec::new(),
    };
    (grid, s, BodyCoupler::new(&[plan], DragLaw::Gidaspow))
}

struct Step {
    eps: Vec<f64>,
    solid: SolidVolume,
    k: Vec<f64>,
    uf: Vec<Vec3>,
    u: Vec<Vec3>,
}

fn step(grid: &Grid, s: &ParticleState, b: &mut BodyCoupler) -> Step {
    let mut solid = SolidVolume::default();
    b.prepare(s);
    spread_solid_volume_into(grid, Spreading::Divided, &s.position, &b.radii, &mut solid);
    let outside = b.spread(grid, s, &mut solid);
    assert_eq!(outside, 0.0);
    let mut eps = Vec::new();
    void_fraction_from_solid_into(grid, &solid.solid_volume, 0.1, &mut eps);
    let u: Vec<Vec3> = (0..grid.len())
        .map(|c| {
            let x = grid.centre(grid.ijk(c));
            [0.02 * x[1], -0.01, 0.3 + x[0]]
        })
        .collect();
    let n = s.len();
    let mut uf = vec![[0.0; 3]; n];
    gather(&u, &solid.particle_cells, &mut uf);
    let mut eps_p = vec![0.0; n];
    gather(&eps, &solid.particle_cells, &mut eps_p);
    let mut k: Vec<f64> = (0..n)
        .map(|i| {
            drag_coefficient(
                DragLaw::Gidaspow,
                &DragInput {
                    void_fraction: eps_p[i].clamp(0.1, 1.0),
                    slip_speed: vec3::norm(vec3::sub(uf[i], s.velocity[i])),
                    diameter: 2.0 * s.radius[i],
                    fluid_density: RHO,
                    viscosity: MU,
                },
            )
        })
        .collect();
    let mut other = vec![[0.0; 3]; n];
    let mut sent = vec![[0.0; 3]; n];
    let gradp = vec![[0.0, 0.0, -100.0]; grid.len()];
    b.forces(
        &BodyFluid {
            grid,
            velocity: &u,
            pressure_gradient: &gradp,
            void_fraction: &eps,
            density: RHO,
            viscosity: MU,
            gravity: [0.0, 0.0, -9.81],
            pressure_gradient_force: true,
            buoyancy: false,
        },
        s,
        &solid.particle_cells,
        BodyOutputs {
            drag_coefficient: &mut k,
            fluid_velocity: &mut uf,
            other: &mut other,
            exchange_other: &mut sent,
        },
    );
    Step {
        eps,
        solid,
        k,
        uf,
        u,
    }
}

/// The implicit exchange fields of a step, with the bodies' turning sources.
fn exchange(grid: &Grid, s: &ParticleState, st: &Step, b: &BodyCoupler) -> ExchangeFields {
    let mut fields = ExchangeFields::default();
    exchange_into(
        grid,
        ExchangeMode::Implicit,
        &ParticleExchange {
            drag_coefficient: &st.k,
            velocity: &s.velocity,
            fluid_velocity: &st.uf,
            other_forces: &vec![[0.0; 3]; s.len()],
            cells: &b.exchange_cells,
        },
        &mut fields,
    );
    b.add_rotation_sources(grid, s, &mut fields);
    fields
}

#[test]
fn exchange_with_a_body_balances_to_round_off() {
    for model in [
        BodyModel::Fictitious,
        BodyModel::BigParticle,
        BodyModel::Penalization,
    ] {
        balance(model);
    }
}

/// Sum of the drag on every particle (the body included) plus the fluid's total source
/// is zero to round-off (the body's weights K_c / K carry exactly its drag).
fn balance(model: BodyModel) {
    let (grid, mut s, mut b) = scene_with(1e-3, model);
    s.angular_velocity[0] = [3.0, -2.0, 1.0];
    let st = step(&grid, &s, &mut b);
    let fields = exchange(&grid, &s, &st, &b);
    let fluid = fluid_force_total(&grid, &fields, &st.u);
    let mut particles = [0.0; 3];
    let mut scale = 0.0;
    for i in 0..s.len() {
        let f = vec3::scale(vec3::sub(st.uf[i], s.velocity[i]), st.k[i]);
        vec3::add_assign(&mut particles, f);
        scale += vec3::norm(f);
    }
    let body = vec3::scale(vec3::sub(st.uf[0], s.velocity[0]), st.k[0]);
    assert!(vec3::norm(body) > 0.1 * scale / s.len() as f64);
    for a in 0..3 {
        assert!(
            (particles[a] + fluid[a]).abs() < 1e-12 * scale,
            "{model}, axis {a}: particles {} fluid {}",
            particles[a],
            fluid[a]
        );
    }
    // The solid volume: bed + the body's solid share, to round-off.
    let bed: f64 = (1..s.len())
        .map(|i| forces::sphere_volume(2.0 * s.radius[i]))
        .sum();
    let body_v = forces::sphere_volume(0.04);
    let share = match model {
        BodyModel::Fictitious => 0.74,
        BodyModel::BigParticle => 1.0,
        _ => 0.0,
    };
    let total: f64 = st.solid.solid_volume.iter().sum();
    assert!(
        (total - bed - share * body_v).abs() < 1e-12 * total,
        "{model}: {total} vs {}",
        bed + share * body_v
    );
    assert!(st.eps.iter().all(|e| *e >= 0.1));
}

/// A translating and turning body alone: the fluid takes exactly minus its force and
/// minus its torque (about the body's centre), to round-off, for every model.
#[test]
fn turning_body_hands_its_torque_to_the_fluid() {
    for model in [
        BodyModel::Fictitious,
        BodyModel::BigParticle,
        BodyModel::Penalization,
    ] {
        let (grid, full, _) = scene_with(1e-3, model);
        let mut s = ParticleState::default();
        s.id.push(full.id[0]);
        s.position.push(full.position[0]);
        s.velocity.push(full.velocity[0]);
        s.angular_velocity.push([3.0, -2.0, 1.0]);
        s.radius.push(full.radius[0]);
        s.mass.push(full.mass[0]);
        s.inertia.push(full.inertia[0]);
        s.material.push(full.material[0]);
        let (_, _, mut b) = scene_with(1e-3, model);
        let st = step(&grid, &s, &mut b);
        let fields = exchange(&grid, &s, &st, &b);
        let v = grid.cell_volume();
        let (mut force, mut torque) = ([0.0; 3], [0.0; 3]);
        for c in 0..grid.len() {
            let fc = vec3::scale(
                vec3::add(
                    vec3::scale(vec3::sub(fields.u_s[c], st.u[c]), fields.k_sl[c]),
                    fields.explicit_source[c],
                ),
                v,
            );
            vec3::add_assign(&mut force, fc);
            let rc = cell_offset(&grid, CellIndex(c as u32), s.position[0]);
            vec3::add_assign(&mut torque, vec3::cross(rc, fc));
        }
        let body = vec3::scale(vec3::sub(st.uf[0], s.velocity[0]), st.k[0]);
        let body_torque = b.torque[0];
        assert!(vec3::norm(body_torque) > 0.0);
        for a in 0..3 {
            assert!(
                (force[a] + body[a]).abs() < 1e-12 * vec3::norm(body),
                "{model}, axis {a}: fluid {force:?}, body {body:?}"
            );
            assert!(
                (torque[a] + body_torque[a]).abs() < 1e-12 * vec3::norm(body_torque),
                "{model}, axis {a}: fluid torque {torque:?}, body {body_torque:?}"
            );
        }
    }
}

#[test]
fn fixed_body_drag_is_ergun_of_its_fictitious_packing() {
    // A fixed body in a bed of 2 mm particles. With d_fic = d_p the mixture in the cut
    // cells is monodisperse and the body's drag is the Ergun drag of its fictitious
    // packing, sum_c beta_Ergun(eps_c, d_fic) alpha V_c / phi_c (u_c - 0), except in cut
    // cells with eps > 0.8, where Gidaspow switches to Wen & Yu (they hold a small part
    // of the body's volume: under 0.1 % here). With smaller d_fic the Sauter mean mixes
    // in the bed's particles, so the drag falls short of the pure-d_fic Ergun value by
    // about the bed's share of the cut cells' solid. Halving d_fic multiplies the drag
    // by between 2 (Ergun's inertial term, 1 / d) and 4 (its viscous term, 1 / d^2,
    // about 12 times the inertial one here at eps = 0.26).
    let mut drags = Vec::new();
    for d_fic in [2e-3, 1e-3, 5e-4] {
        let (grid, mut s, mut b) = scene(d_fic);
        s.velocity[0] = [0.0; 3];
        let st = step(&grid, &s, &mut b);
        let drag = vec3::scale(st.uf[0], st.k[0]);
        let mut ergun = [0.0; 3];
        for (c, v) in &b.cells[0] {
            let c = c.0 as usize;
            let eps = st.eps[c];
            let beta = ergun_beta(eps, vec3::norm(st.u[c]), d_fic, RHO, MU);
            vec3::add_assign(
                &mut ergun,
                vec3::scale(st.u[c], beta * 0.74 * v / (1.0 - eps)),
            );
        }
        let error = vec3::norm(vec3::sub(drag, ergun)) / vec3::norm(ergun);
        if d_fic == 2e-3 {
            assert!(error < 1e-3, "d_fic = d_p: {error}");
        } else {
            assert!(
                vec3::dot(drag, ergun) < vec3::dot(ergun, ergun),
                "mixing lowers it"
            );
            assert!(error < 0.1, "d_fic {d_fic}: {error}");
        }
        drags.push(vec3::norm(drag));
    }
    for w in drags.windows(2) {
        let ratio = w[1] / w[0];
        assert!(ratio > 3.0 && ratio < 4.0, "halving d_fic: drag x {ratio}");
    }
}
