//! What a contact on a member of a rigid clump sees of its body: the effective mass along
//! the contact normal, and the moment of inertia the rolling resistance's damping acts on.
//!
//! **Effective mass.** A normal impulse J n at a point r from the centre of mass of a rigid
//! body of mass M and inertia tensor I (space frame) changes the normal velocity of that
//! point by J / m_eff with
//!
//!     1/m_eff = 1/M + (r x n) . I^-1 (r x n)
//!
//! (the normal component of the body's inverse inertia matrix at the contact point:
//! Brach, Mechanical Impact Dynamics, Wiley 1991, ch. 3; Stronge, Impact Mechanics,
//! Cambridge 2000, sec. 5.1). Two partners combine as 1/m* = 1/m_a + 1/m_b (a wall: 1/m = 0).
//! A frictionless contact's normal relative velocity at the contact point then obeys
//! m* x'' = F_n(x, x') whatever the lever arm, so a damping designed with this m* gives
//! the material's restitution for an off-centre impact too; with the body's mass M it is
//! exact only for a contact through the centre of mass. A contact's normal passes through
//! its member's centre, so r x n is the same for any point on that line: r is taken from
//! the centre of mass to the member's centre.
//!
//! **Rolling inertia.** Ai, Chen, Rotter & Ooi (Powder Technol. 206, 2011, eq. 12) damp the
//! rolling spring of two spheres with I_r, 1/I_r = 1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2):
//! each sphere's moment of inertia about a tangent axis through the contact point. For a
//! member of a rigid body the body turns, not the sphere: the inertia the rolling torque
//! about the axis t meets, with the contact point held (the tangential spring), is
//! 1/I_t = t . I_c^-1 t with I_c = I + M (|c|^2 1 - c c^T) the body's inertia tensor about
//! the contact point c (parallel axes); for a single sphere it is Ai et al.'s I + m r^2.

use crate::particles::native::clump::ClumpSet;
use crate::particles::quaternion::rotate;
use crate::vec3::{self, Vec3};
use nalgebra::{Matrix3, Vector3};

/// No clump: the row is a free particle.
const FREE: u32 = u32::MAX;

/// Per row its clump, per clump its mass properties in the space frame; refreshed each
/// force evaluation (the bodies turn) and whenever the rows move.
#[derive(Debug, Clone, Default)]
pub struct RigidContacts {
    /// The clump of each row ([`FREE`]: none).
    body: Vec<u32>,
    /// Per clump: centre of mass, m.
    centre: Vec<Vec3>,
    /// Per clump: mass, kg.
    mass: Vec<f64>,
    /// Per clump: inertia tensor about the centre of mass, space frame, kg m^2.
    inertia: Vec<Matrix3<f64>>,
    /// Per clump: its inverse.
    inverse_inertia: Vec<Matrix3<f64>>,
}

impl RigidContacts {
    /// For the clumps of `clumps` among `n` rows.
    pub fn new(clumps: &ClumpSet, n: usize) -> RigidContacts {
        let mut r = RigidContacts::default();
        r.refresh_rows(clumps, n);
        r.refresh_bodies(clumps);
        r
    }

    /// The clump of each row, after the rows moved.
    pub fn refresh_rows(&mut self, clumps: &ClumpSet, n: usize) {
        self.body = clumps.clump_of(n);
    }

    /// The bodies' centres and space-frame inertia tensors, after they moved or turned.
    pub fn refresh_bodies(&mut self, clumps: &ClumpSet) {
        let nb = clumps.len();
        self.centre.clear();
        self.centre.extend_from_slice(&clumps.position);
        self.mass.clear();
        self.inertia.clear();
        self.inverse_inertia.clear();
        for b in 0..nb {
            let t = clumps.template_of(b);
            let q = clumps.orientation[b];
            let (mut i, mut inv) = (Matrix3::zeros(), Matrix3::zeros());
            for a in 0..3 {
                let mut e = [0.0; 3];
                e[a] = 1.0;
                let axis = Vector3::from(rotate(q, e));
                let outer = axis * axis.transpose();
                i += outer * t.inertia[a];
                inv += outer / t.inertia[a];
            }
            self.mass.push(t.mass);
            self.inertia.push(i);
            self.inverse_inertia.push(inv);
        }
    }

    /// Whether row `i` is a clump member.
    #[inline(always)]
    pub fn is_member(&self, i: usize) -> bool {
        self.body.get(i).is_some_and(|b| *b != FREE)
    }

    /// 1/m_eff of row `i` (at `x`) along the unit normal `n`: 1/M + (r x n) . I^-1 (r x n)
    /// for a clump member (r from its body's centre to `x`), else 1/`mass`.
    #[inline(always)]
    pub fn inverse_mass(&self, i: usize, x: Vec3, n: Vec3, mass: f64) -> f64 {
        match self.body.get(i) {
            Some(&b) if b != FREE => {
                let b = b as usize;
                let rn = Vector3::from(vec3::cross(vec3::sub(x, self.centre[b]), n));
                1.0 / self.mass[b] + rn.dot(&(self.inverse_inertia[b] * rn))
            }
            _ => 1.0 / mass,
        }
    }

    /// The effective mass m* of a pair contact along `n`: m_i m_j / (m_i + m_j) between two
    /// free particles (as without clumps), else 1 / (1/m_i,eff + 1/m_j,eff).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn pair_mass(
        &self,
        i: usize,
        j: usize,
        xi: Vec3,
        xj: Vec3,
        n: Vec3,
        mi: f64,
        mj: f64,
    ) -> f64 {
        if !self.is_member(i) && !self.is_member(j) {
            return mi * mj / (mi + mj);
        }
        1.0 / (self.inverse_mass(i, xi, n, mi) + self.inverse_mass(j, xj, n, mj))
    }

    /// The rolling inertia of row `i` about the unit axis `t` through the contact point
    /// `c`: 1 / (t . I_c^-1 t) of its body (I_c its inertia tensor about `c`) for a clump
    /// member, else the sphere's `own + mass r^2` (Ai et al. 2011), `r` its radius (also
    /// when `t` is zero: the body does not roll and the damping multiplies zero).
    #[inline(always)]
    pub fn rolling_inertia(&self, i: usize, c: Vec3, t: Vec3, own: f64, mass: f64, r: f64) -> f64 {
        match self.body.get(i) {
            Some(&b) if b != FREE => {
                let b = b as usize;
                let d = Vector3::from(vec3::sub(c, self.centre[b]));
                let about_c = self.inertia[b]
                    + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * self.mass[b];
                let t = Vector3::from(t);
                // No rolling (t = 0): the damping multiplies zero; any finite value will do.
                match about_c.try_inverse().map(|inv| t.dot(&(inv * t))) {
                    Some(q) if q > 0.0 => 1.0 / q,
                    _ => own + mass * r * r,
                }
            }
            _ => own + mass * r * r,
        }
    }

    /// Keeps the rows not `gone` (after particles were removed).
    pub fn retain_rows(&mut self, gone: &[bool]) {
        let mut k = 0;
        self.body.retain(|_| {
            k += 1;
            !gone[k - 1]
        });
    }
}

/// The unit vector along `w`, or `w` itself (zero) when it is zero.
#[inline(always)]
pub fn direction(w: Vec3) -> Vec3 {
    let n = vec3::norm(w);
    if n > 0.0 {
        vec3::scale(w, 1.0 / n)
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::insert::clump_template::template;
    use crate::particles::insert::clumps::{ClumpInit, ClumpPlan};
    use crate::particles::quaternion::from_wxyz;
    use crate::scene::clump::ClumpSpec;
    use std::f64::consts::PI;

    fn dimer(r: f64, q: crate::particles::quaternion::Quat) -> (ClumpSet, f64) {
        let spec =
            ClumpSpec::of_members(&[([0.0, 0.0, 0.0], 2.0 * r), ([2.0 * r, 0.0, 0.0], 2.0 * r)]);
        let t = template(&spec, 0, 1000.0);
        let m = t.mass / 2.0;
        let plan = ClumpPlan {
            templates: vec![t],
            bodies: vec![ClumpInit {
                template: 0,
                first: 0,
                position: [0.1, 0.2, 0.3],
                velocity: [0.0; 3],
                orientation: q,
                angular_velocity: [0.0; 3],
            }],
        };
        (ClumpSet::new(&plan), m)
    }

    /// A dimer of spheres of mass m, radius r (axis x): through the centre of mass (n along
    /// the axis) m_eff = M = 2m; a normal perpendicular to the axis at the member's centre,
    /// lever r, gives 1/m_eff = 1/(2m) + r^2 / I_perp with I_perp = 2 (2/5 + 1) m r^2, in
    /// any orientation of the body.
    #[test]
    fn dimer_effective_mass_by_hand() {
        let r = 0.005;
        let (s, c) = (0.3_f64.sin(), 0.3_f64.cos());
        for q in [
            crate::particles::quaternion::identity(),
            from_wxyz([c, s * 0.6, 0.0, s * 0.8]),
        ] {
            let (set, m) = dimer(r, q);
            let rc = RigidContacts::new(&set, 2);
            let x0 = vec3::add(set.position[0], rotate(q, set.template_of(0).offsets[0]));
            let axis = rotate(q, [1.0, 0.0, 0.0]);
            let along = 1.0 / rc.inverse_mass(0, x0, axis, m);
            assert!(
                (along - 2.0 * m).abs() < 1e-12 * m,
                "{along} vs {}",
                2.0 * m
            );
            let across = 1.0 / rc.inverse_mass(0, x0, rotate(q, [0.0, 0.0, 1.0]), m);
            let expect = 1.0 / (0.5 / m + r * r / (2.8 * m * r * r));
            assert!((across - expect).abs() < 1e-12 * m, "{across} vs {expect}");
            // A free particle keeps its own mass; two free ones the usual m* formula.
            let free = RigidContacts {
                body: vec![FREE; 2],
                ..rc.clone()
            };
            assert_eq!(free.pair_mass(0, 1, x0, x0, axis, 3.0, 6.0), 2.0);
        }
    }

    /// Rolling inertia, dimer of spheres of mass m, radius r along x, the contact point c
    /// below member 0 (d = c - centre = (-r, 0, -r)): I_c = I + M (|d|^2 1 - d d^T) =
    /// m r^2 [[2.8, 0, -2], [0, 6.8, 0], [-2, 0, 4.8]]. About y (a principal axis of I_c)
    /// 6.8 m r^2 = I_perp + M |d|^2; about x the torque turns it about z too:
    /// 1 / (I_c^-1)_xx = (2.8 * 4.8 - 4) / 4.8 m r^2. A free sphere: Ai et al.'s 7/5 m r^2.
    #[test]
    fn rolling_inertia_about_the_contact_point() {
        let r = 0.005;
        let (set, m) = dimer(r, crate::particles::quaternion::identity());
        let rc = RigidContacts::new(&set, 2);
        let t = set.template_of(0);
        let x0 = vec3::add(set.position[0], t.offsets[0]);
        let below = vec3::sub(x0, [0.0, 0.0, r]);
        let mr2 = m * r * r;
        for (axis, expect) in [
            ([0.0, 1.0, 0.0], 6.8 * mr2),
            ([1.0, 0.0, 0.0], (2.8 * 4.8 - 4.0) / 4.8 * mr2),
        ] {
            let got = rc.rolling_inertia(0, below, axis, 0.0, m, r);
            assert!(
                (got - expect).abs() < 1e-12 * expect,
                "{axis:?}: {got} vs {expect}"
            );
        }
        let mass = 1000.0 * 4.0 / 3.0 * PI * r * r * r;
        let sphere = rc.rolling_inertia(
            usize::MAX,
            below,
            [1.0, 0.0, 0.0],
            0.4 * mass * r * r,
            mass,
            r,
        );
        assert!((sphere - 1.4 * mass * r * r).abs() < 1e-15);
    }
}
