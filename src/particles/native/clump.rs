//! Rigid clumps of spheres in the native DEM: the rigid-body integration of the clumps
//! during a run, from the plan's [`ClumpPlan`] (templates and initial bodies, computed at
//! insertion: [`crate::particles::insert::clumps`]), and their checkpoint.
//!
//! Members are ordinary particles of the DEM state (they contact other particles and walls
//! as spheres, the coupling sees each as a particle for void fraction and drag); the forces
//! and torques on the members are summed to their body, the body is integrated, and the
//! members' positions and velocities are derived from it every step. Members of one clump
//! never contact each other (their pairs are removed from the neighbour list).
//!
//! Rotation: velocity Verlet for the translation, and for the rotation half kicks of the
//! space-frame angular momentum around the symplectic free-rotor splitting
//! R1(h/2) R2(h/2) R3(h) R2(h/2) R1(h/2) of Dullweber, Leimkuhler & McLachlan (1997,
//! J. Chem. Phys. 107, 5840), the scheme of NO_SQUISH (Miller et al. 2002, J. Chem. Phys.
//! 116, 8649) that LAMMPS's `fix rigid/nve` uses: each sub-step is an exact rotation about
//! one principal axis, written on a unit quaternion (renormalised each step) so that the
//! space-frame angular momentum of a free body is conserved to round-off and its energy
//! error stays bounded, of order (omega dt)^2.
//!
//! nalgebra: the orientations are its `UnitQuaternion`s ([`crate::particles::quaternion`]):
//! the sub-step rotations are quaternion products; the templates' inertia tensors and their
//! eigen decomposition are nalgebra's too ([`crate::particles::insert::clump_template`]).
//! The renormalisation and the rotation of vectors between the frames keep their own order
//! of the sums (the quaternion module's doc says why).

use crate::particles::insert::clump_template::Template;
use crate::particles::insert::clumps::ClumpPlan;
use crate::particles::native::neighbour::NeighbourList;
use crate::particles::quaternion::{from_wxyz, renormalize, rotate, wxyz, Quat};
use crate::vec3::{self, Vec3};

/// Transitional: the orientation helpers moved to [`crate::particles::quaternion`].
pub use crate::particles::quaternion::rotate_back;

/// The clumps during a run: one rigid body each, with its members' dense indices.
#[derive(Debug, Clone)]
pub struct ClumpSet {
    templates: Vec<Template>,
    template: Vec<usize>,
    /// Centre of mass, m.
    pub position: Vec<Vec3>,
    pub velocity: Vec<Vec3>,
    pub orientation: Vec<Quat>,
    /// Space-frame angular momentum, kg m^2/s.
    pub angular_momentum: Vec<Vec3>,
    force: Vec<Vec3>,
    torque: Vec<Vec3>,
    /// Total implicit drag coefficient of the members, kg/s.
    drag: Vec<f64>,
    /// Start of each body's members in `members` (`bodies + 1` entries).
    start: Vec<usize>,
    /// Dense particle index of each member.
    pub members: Vec<usize>,
}

impl ClumpSet {
    pub fn new(plan: &ClumpPlan) -> ClumpSet {
        let nb = plan.bodies.len();
        let mut set = ClumpSet {
            templates: plan.templates.clone(),
            template: plan.bodies.iter().map(|b| b.template).collect(),
            position: plan.bodies.iter().map(|b| b.position).collect(),
            velocity: plan.bodies.iter().map(|b| b.velocity).collect(),
            orientation: plan.bodies.iter().map(|b| b.orientation).collect(),
            angular_momentum: Vec::with_capacity(nb),
            force: vec![[0.0; 3]; nb],
            torque: vec![[0.0; 3]; nb],
            drag: vec![0.0; nb],
            start: vec![0],
            members: Vec::new(),
        };
        for b in &plan.bodies {
            let t = &plan.templates[b.template];
            let wb = rotate_back(b.orientation, b.angular_velocity);
            let lb: Vec3 = std::array::from_fn(|a| t.inertia[a] * wb[a]);
            set.angular_momentum.push(rotate(b.orientation, lb));
            set.members.extend(b.first..b.first + t.offsets.len());
            set.start.push(set.members.len());
        }
        set
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// The template (mass properties) of body `b`.
    pub fn template_of(&self, b: usize) -> &Template {
        &self.templates[self.template[b]]
    }

    /// Angular velocity of body `b` in the space frame, rad/s.
    pub fn angular_velocity(&self, b: usize) -> Vec3 {
        let t = &self.templates[self.template[b]];
        let q = self.orientation[b];
        let l = rotate_back(q, self.angular_momentum[b]);
        rotate(q, std::array::from_fn(|a| l[a] / t.inertia[a]))
    }

    /// Kinetic energy of the bodies (translation + rotation), J.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|b| {
                let t = &self.templates[self.template[b]];
                let l = rotate_back(self.orientation[b], self.angular_momentum[b]);
                let rot: f64 = (0..3).map(|a| 0.5 * l[a] * l[a] / t.inertia[a]).sum();
                0.5 * t.mass * vec3::dot(self.velocity[b], self.velocity[b]) + rot
            })
            .sum()
    }

    /// Renumbers the members after the particles were put in a new order.
    pub fn renumber(&mut self, new_index: &[u32]) {
        for m in self.members.iter_mut() {
            *m = new_index[*m] as usize;
        }
    }

    /// The clump of each dense particle index (`u32::MAX`: none).
    pub fn clump_of(&self, n: usize) -> Vec<u32> {
        let mut of = vec![u32::MAX; n];
        for b in 0..self.len() {
            for &m in &self.members[self.start[b]..self.start[b + 1]] {
                of[m] = b as u32;
            }
        }
        of
    }

    /// Removes the pairs of members of one clump from a neighbour list (CSR with its
    /// histories; a removed pair never had a contact, so no history is lost).
    pub fn exclude_internal(&self, list: &mut NeighbourList, n: usize) {
        let of = self.clump_of(n);
        if list.offsets.len() != n + 1 {
            return;
        }
        let (shear, roll) = (!list.shear.is_empty(), !list.roll.is_empty());
        let mut w = 0usize;
        let mut start = 0usize;
        for i in 0..n {
            let end = list.offsets[i + 1] as usize;
            for e in start..end {
                let j = list.neighbours[e] as usize;
                if of[i] != u32::MAX && of[i] == of[j] {
                    continue;
                }
                list.neighbours[w] = list.neighbours[e];
                if shear {
                    list.shear[w] = list.shear[e];
                }
                if roll {
                    list.roll[w] = list.roll[e];
                }
                w += 1;
            }
            start = end;
            list.offsets[i + 1] = w as u32;
        }
        list.neighbours.truncate(w);
        if shear {
            list.shear.truncate(w);
        }
        if roll {
            list.roll.truncate(w);
        }
    }

    /// Sums the member forces and torques (about the centre of mass) to the bodies, with the
    /// members' implicit drag `K (u_f - v)` summed explicitly for the torque and kept as a
    /// total coefficient for the semi-implicit translation.
    pub fn gather(
        &mut self,
        x: &[Vec3],
        v: &[Vec3],
        force: &[Vec3],
        torque: &[Vec3],
        drag: Option<(&[f64], &[Vec3])>,
    ) {
        for b in 0..self.len() {
            let (mut f, mut tq, mut k) = ([0.0; 3], [0.0; 3], 0.0);
            for &m in &self.members[self.start[b]..self.start[b + 1]] {
                let r = vec3::sub(x[m], self.position[b]);
                let mut fm = force[m];
                vec3::add_assign(&mut f, fm);
                if let Some((kd, uf)) = drag {
                    if let (Some(km), Some(um)) = (kd.get(m), uf.get(m)) {
                        k += km;
                        // The translation is implicit in v_body: the force here is the part
                        // K (u_f - omega x r); the torque takes the whole K (u_f - v_m).
                        let rel = vec3::sub(*um, v[m]);
                        let rot = vec3::sub(v[m], self.velocity[b]);
                        vec3::add_assign(&mut f, vec3::scale(vec3::sub(*um, rot), *km));
                        fm = vec3::add(fm, vec3::scale(rel, *km));
                    }
                }
                vec3::add_assign(&mut tq, vec3::cross(r, fm));
                if let Some(t) = torque.get(m) {
                    vec3::add_assign(&mut tq, *t);
                }
            }
            self.force[b] = f;
            self.torque[b] = tq;
            self.drag[b] = k;
        }
    }

    /// Half kick of the bodies with the gathered forces: v' = (v + h (F/M + g)) / (1 + h K/M)
    /// (the members' drag implicit in the translation, as the spheres' kick does), L += h T.
    pub fn kick(&mut self, h: f64, gravity: Vec3) {
        for b in 0..self.len() {
            let m = self.templates[self.template[b]].mass;
            let denom = 1.0 + h * self.drag[b] / m;
            for a in 0..3 {
                self.velocity[b][a] =
                    (self.velocity[b][a] + h * (self.force[b][a] / m + gravity[a])) / denom;
            }
            vec3::add_assign(
                &mut self.angular_momentum[b],
                vec3::scale(self.torque[b], h),
            );
        }
    }

    /// Drift: centres move by dt v; orientations by the free-rotor splitting over dt.
    pub fn drift(&mut self, dt: f64) {
        for b in 0..self.len() {
            vec3::add_assign(&mut self.position[b], vec3::scale(self.velocity[b], dt));
            let inertia = self.templates[self.template[b]].inertia;
            let mut q = self.orientation[b];
            let mut l = rotate_back(q, self.angular_momentum[b]);
            for (axis, f) in [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)] {
                let angle = f * dt * l[axis] / inertia[axis];
                free_rotation(&mut q, &mut l, axis, angle);
            }
            q = renormalize(q);
            self.orientation[b] = q;
        }
    }

    /// Members' positions (when `positions`), velocities and angular velocities from the
    /// bodies.
    pub fn place_members(&self, x: &mut [Vec3], v: &mut [Vec3], w: &mut [Vec3], positions: bool) {
        for b in 0..self.len() {
            let t = &self.templates[self.template[b]];
            let q = self.orientation[b];
            let omega = self.angular_velocity(b);
            for (k, &m) in self.members[self.start[b]..self.start[b + 1]]
                .iter()
                .enumerate()
            {
                let r = rotate(q, t.offsets[k]);
                if positions {
                    x[m] = vec3::add(self.position[b], r);
                }
                v[m] = vec3::add(self.velocity[b], vec3::cross(omega, r));
                if let Some(wm) = w.get_mut(m) {
                    *wm = omega;
                }
            }
        }
    }
}

impl ClumpSet {
    /// Saves the bodies' state (bit-exact restart) into a checkpoint.
    pub fn save(&self, cp: &mut crate::output::checkpoint::Checkpoint) {
        cp.put_vec3("clump.position", &self.position);
        cp.put_vec3("clump.velocity", &self.velocity);
        cp.put_f64(
            "clump.orientation",
            &self
                .orientation
                .iter()
                .flat_map(|q| wxyz(*q))
                .collect::<Vec<_>>(),
        );
        cp.put_vec3("clump.angular_momentum", &self.angular_momentum);
        cp.put_vec3("clump.force", &self.force);
        cp.put_vec3("clump.torque", &self.torque);
        cp.put_f64("clump.drag", &self.drag);
        cp.put_u64(
            "clump.members",
            &self.members.iter().map(|m| *m as u64).collect::<Vec<_>>(),
        );
    }

    /// Restores what [`ClumpSet::save`] wrote, for the same scene (`n` particles).
    pub fn restore(
        &mut self,
        cp: &crate::output::checkpoint::Checkpoint,
        n: usize,
    ) -> Result<(), String> {
        let e = |e: crate::output::OutputError| e.to_string();
        let nb = self.len();
        let position = cp.get_vec3("clump.position").map_err(e)?;
        let velocity = cp.get_vec3("clump.velocity").map_err(e)?;
        let orientation = cp.get_f64("clump.orientation").map_err(e)?;
        let momentum = cp.get_vec3("clump.angular_momentum").map_err(e)?;
        let force = cp.get_vec3("clump.force").map_err(e)?;
        let torque = cp.get_vec3("clump.torque").map_err(e)?;
        let drag = cp.get_f64("clump.drag").map_err(e)?;
        let members = cp.get_u64("clump.members").map_err(e)?;
        let lengths = [
            position.len(),
            velocity.len(),
            momentum.len(),
            force.len(),
            torque.len(),
            drag.len(),
        ];
        if lengths.iter().any(|l| *l != nb)
            || orientation.len() != 4 * nb
            || members.len() != self.members.len()
            || members.iter().any(|m| *m as usize >= n)
        {
            return Err(format!(
                "clump sections do not match the scene's {nb} clumps of {} members",
                self.members.len()
            ));
        }
        self.position = position;
        self.velocity = velocity;
        self.orientation = orientation
            .chunks(4)
            .map(|q| from_wxyz([q[0], q[1], q[2], q[3]]))
            .collect();
        self.angular_momentum = momentum;
        self.force = force;
        self.torque = torque;
        self.drag = drag.to_vec();
        self.members = members.iter().map(|m| *m as usize).collect();
        Ok(())
    }
}

/// An exact rotation of the body by `angle` about its principal axis `axis`: the quaternion
/// turns by `angle`, the body-frame angular momentum by `-angle` (the space-frame one is
/// unchanged).
fn free_rotation(q: &mut Quat, l: &mut Vec3, axis: usize, angle: f64) {
    let (s, c) = (0.5 * angle).sin_cos();
    let mut r = [c, 0.0, 0.0, 0.0];
    r[axis + 1] = s;
    *q *= from_wxyz(r);
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    let (sa, ca) = angle.sin_cos();
    let (li, lj) = (l[i], l[j]);
    l[i] = ca * li + sa * lj;
    l[j] = -sa * li + ca * lj;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::insert::clump_template::template;
    use crate::particles::insert::clumps::ClumpInit;
    use crate::scene::clump::ClumpSpec;

    fn spec(members: &[(Vec3, f64)]) -> ClumpSpec {
        ClumpSpec::of_members(members)
    }

    /// Drag per member summed to the body: a dimer at rest, members with drag coefficients
    /// K1, K2 in fluid velocities u1 = (0, U, 0) and u2 = 0 along the dimer's axis x. One half
    /// kick h: v' = h K1 U / (M (1 + h (K1 + K2) / M)) (the semi-implicit translation), and
    /// the torque about the centre r1 x K1 u1 turns the body about z.
    #[test]
    fn member_drag_gives_body_force_and_torque() {
        let r = 0.001;
        let t = template(
            &spec(&[([0.0, 0.0, 0.0], 2.0 * r), ([2.0 * r, 0.0, 0.0], 2.0 * r)]),
            0,
            1000.0,
        );
        let plan = ClumpPlan {
            templates: vec![t.clone()],
            bodies: vec![ClumpInit {
                template: 0,
                first: 0,
                position: [0.0; 3],
                velocity: [0.0; 3],
                orientation: crate::particles::quaternion::identity(),
                angular_velocity: [0.0; 3],
            }],
        };
        let mut set = ClumpSet::new(&plan);
        let mut x = vec![[0.0; 3]; 2];
        let mut v = vec![[0.0; 3]; 2];
        let mut w = vec![[0.0; 3]; 2];
        set.place_members(&mut x, &mut v, &mut w, true);
        let (k1, k2, u, h) = (2e-3, 1e-3, 0.5, 1e-4);
        let kd = [k1, k2];
        let uf = [[0.0, u, 0.0], [0.0, 0.0, 0.0]];
        set.gather(&x, &v, &[[0.0; 3]; 2], &[], Some((&kd, &uf)));
        set.kick(h, [0.0; 3]);
        let m = t.mass;
        let expect = h * k1 * u / (m * (1.0 + h * (k1 + k2) / m));
        assert!(
            (set.velocity[0][1] - expect).abs() < 1e-12 * expect,
            "{:?}",
            set.velocity[0]
        );
        let lz = vec3::cross(x[0], [0.0, k1 * u, 0.0])[2] * h;
        assert!((set.angular_momentum[0][2] - lz).abs() < 1e-12 * lz.abs());
        assert!(lz != 0.0);
    }
}
