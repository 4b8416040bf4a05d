//! Contact force kernels of the native DEM: the normal laws (Hertz, linear spring-dashpot),
//! the tangential spring with history and Coulomb limit, and rolling resistance (constant
//! directional torque, EPSD). Pure functions of one contact's geometry, velocities and
//! history; the same formulas and damping as LIGGGHTS 3.8 so that the two can be compared.
//!
//! Hertz-Mindlin (Mindlin 1949; damping of Tsuji, Tanaka & Ishida 1992 as in LIGGGHTS):
//! k_n = 4/3 E* sqrt(R* d), k_t = 8 G* sqrt(R* d),
//! gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R* d),
//! gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*), S_t = 8 G* sqrt(R* d),
//! beta = ln e / sqrt(ln^2 e + pi^2).

use crate::particles::contact_law::{hooke_stiffness, PairProperties};
use crate::plan::contact::ContactPlan;
use crate::vec3::{self, Vec3};

/// sqrt(5/6), as in LIGGGHTS's normal_model_hertz.h.
const SQRT_FIVE_SIXTHS: f64 = 0.912_870_929_175_276_9;

/// Normal and tangential stiffness and damping of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactCoefficients {
    /// Normal stiffness k_n, N/m (secant for Hertz: F = k_n d).
    pub kn: f64,
    /// Normal damping gamma_n, kg/s (>= 0).
    pub gamman: f64,
    /// Tangential stiffness k_t, N/m.
    pub kt: f64,
    /// Tangential damping gamma_t, kg/s (>= 0).
    pub gammat: f64,
}

/// Hertz-Mindlin coefficients for overlap `overlap` (m), effective radius and mass.
#[inline(always)]
pub fn hertz_coefficients(
    p: &PairProperties,
    overlap: f64,
    r_eff: f64,
    m_eff: f64,
) -> ContactCoefficients {
    let sqrtval = (r_eff * overlap).sqrt();
    let sn = 2.0 * p.youngs_effective * sqrtval;
    let st = 8.0 * p.shear_effective * sqrtval;
    ContactCoefficients {
        kn: 4.0 / 3.0 * p.youngs_effective * sqrtval,
        gamman: -2.0 * SQRT_FIVE_SIXTHS * p.beta * (sn * m_eff).sqrt(),
        kt: st,
        gammat: -2.0 * SQRT_FIVE_SIXTHS * p.beta * (st * m_eff).sqrt(),
    }
}

/// The constant factors of [`hertz_coefficients`] for one pair of materials, computed once
/// so that a contact needs one square root for both dampings:
/// gamma = c sqrt(sqrt(R* d) m*), c_n = -2 sqrt(5/6) beta sqrt(2 E*), c_t = -2 sqrt(5/6) beta sqrt(8 G*).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzPair {
    kn: f64,
    kt: f64,
    gn: f64,
    gt: f64,
}

impl HertzPair {
    pub fn new(p: &PairProperties) -> HertzPair {
        HertzPair {
            kn: 4.0 / 3.0 * p.youngs_effective,
            kt: 8.0 * p.shear_effective,
            gn: -2.0 * SQRT_FIVE_SIXTHS * p.beta * (2.0 * p.youngs_effective).sqrt(),
            gt: -2.0 * SQRT_FIVE_SIXTHS * p.beta * (8.0 * p.shear_effective).sqrt(),
        }
    }

    /// The same coefficients as [`hertz_coefficients`] (to round-off), with 2 square roots.
    #[inline(always)]
    pub fn coefficients(&self, overlap: f64, r_eff: f64, m_eff: f64) -> ContactCoefficients {
        let sqrtval = (r_eff * overlap).sqrt();
        let g = (sqrtval * m_eff).sqrt();
        ContactCoefficients {
            kn: self.kn * sqrtval,
            gamman: self.gn * g,
            kt: self.kt * sqrtval,
            gammat: self.gt * g,
        }
    }
}

/// Linear spring-dashpot coefficients: gamma_n = 2 zeta sqrt(m* k_n) with
/// zeta = -beta, which gives the restitution e exactly (no force clipping);
/// k_n fixed or LIGGGHTS's hooke formula, k_t = ratio k_n, gamma_t = gamma_n.
#[inline(always)]
pub fn linear_coefficients(
    p: &PairProperties,
    r_eff: f64,
    m_eff: f64,
    stiffness: Option<f64>,
    tangential_ratio: f64,
    characteristic_velocity: f64,
) -> ContactCoefficients {
    let kn = match stiffness {
        Some(k) => k,
        None => hooke_stiffness(m_eff, r_eff, p.youngs_effective, characteristic_velocity),
    };
    let gamman = -2.0 * p.beta * (m_eff * kn).sqrt();
    ContactCoefficients {
        kn,
        gamman,
        kt: tangential_ratio * kn,
        gammat: gamman,
    }
}

/// Normal force magnitude along the contact normal (positive: repulsive):
/// F_n = k_n d - gamma_n v_n, with v_n = (v_i - v_j) . n (negative when approaching).
#[inline(always)]
pub fn normal_force(c: &ContactCoefficients, overlap: f64, normal_velocity: f64) -> f64 {
    c.kn * overlap - c.gamman * normal_velocity
}

/// The tangential spring with history (LIGGGHTS `tangential history`): adds
/// `slip_velocity dt` to the spring, keeps it in the tangent plane, caps the force at
/// mu |F_n| (then the spring is shortened to the cap, and no damping acts), else adds
/// the damping -gamma_t v_t. Returns the tangential force on particle i.
#[inline(always)]
pub fn tangential_force(
    shear: &mut Vec3,
    normal: Vec3,
    slip_velocity: Vec3,
    dt: f64,
    c: &ContactCoefficients,
    friction: f64,
    normal_force: f64,
) -> Vec3 {
    vec3::add_assign(shear, vec3::scale(slip_velocity, dt));
    let rsht = vec3::dot(*shear, normal);
    vec3::sub_assign(shear, vec3::scale(normal, rsht));
    let shrmag = vec3::norm(*shear);
    let mut ft = vec3::scale(*shear, -c.kt);
    let ft_shear = c.kt * shrmag;
    let ft_friction = friction * normal_force.abs();
    if ft_shear > ft_friction {
        if shrmag != 0.0 {
            let ratio = ft_friction / ft_shear;
            ft = vec3::scale(ft, ratio);
            *shear = vec3::scale(ft, -1.0 / c.kt);
        } else {
            ft = [0.0; 3];
        }
    } else {
        vec3::sub_assign(&mut ft, vec3::scale(slip_velocity, c.gammat));
    }
    ft
}

/// Constant directional torque rolling resistance (Zhou et al. 1999; LIGGGHTS `cdt`):
/// M_r = -mu_r R* |F_n| w_rel / |w_rel| on particle i, w_rel = w_i - w_j.
#[inline(always)]
pub fn rolling_cdt(
    relative_angular_velocity: Vec3,
    rolling_friction: f64,
    r_eff: f64,
    normal_force: f64,
) -> Vec3 {
    let w = vec3::norm(relative_angular_velocity);
    if w > 0.0 {
        vec3::scale(
            relative_angular_velocity,
            -rolling_friction * r_eff * normal_force.abs() / w,
        )
    } else {
        [0.0; 3]
    }
}

/// Elastic-plastic spring-dashpot rolling resistance (Ai, Chen, Rotter & Ooi, Powder
/// Technol. 206, 2011, model C): spring k_r = 2.25 k_n mu_r^2 R*^2 on the relative rolling
/// rotation, torque capped at M_m = mu_r R* |F_n|; viscous damping C_r = eta 2 sqrt(I_r k_r)
/// only while the spring is below the cap. `spring` is the contact's stored torque;
/// `rolling_angular_velocity` is w_i - w_j projected on the tangent plane. Returns the
/// torque on particle i.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn rolling_epsd(
    spring: &mut Vec3,
    normal: Vec3,
    rolling_angular_velocity: Vec3,
    dt: f64,
    kn: f64,
    rolling_friction: f64,
    r_eff: f64,
    normal_force: f64,
    rolling_inertia: f64,
    damping_ratio: f64,
) -> Vec3 {
    let kr = 2.25 * kn * rolling_friction * rolling_friction * r_eff * r_eff;
    // Keep the stored torque in the current tangent plane.
    let along = vec3::dot(*spring, normal);
    vec3::sub_assign(spring, vec3::scale(normal, along));
    vec3::sub_assign(spring, vec3::scale(rolling_angular_velocity, kr * dt));
    let cap = rolling_friction * r_eff * normal_force.abs();
    let mag = vec3::norm(*spring);
    if mag > cap {
        if mag > 0.0 {
            *spring = vec3::scale(*spring, cap / mag);
        }
        *spring
    } else {
        let cr = damping_ratio * 2.0 * (rolling_inertia * kr).sqrt();
        vec3::sub(*spring, vec3::scale(rolling_angular_velocity, cr))
    }
}

/// The contact coefficients of the plan's model.
#[inline(always)]
pub fn coefficients(
    hertz: bool,
    p: &PairProperties,
    overlap: f64,
    r_eff: f64,
    m_eff: f64,
    contact: &ContactPlan,
) -> ContactCoefficients {
    if hertz {
        hertz_coefficients(p, overlap, r_eff, m_eff)
    } else {
        linear_coefficients(
            p,
            r_eff,
            m_eff,
            contact.stiffness,
            contact.tangential_stiffness_ratio,
            contact.characteristic_velocity,
        )
    }
}

/// Elastic energy of the normal spring, J: 2/5 k_n d^2 (Hertz, k_n secant), 1/2 k_n d^2 (linear).
#[inline(always)]
pub fn elastic_energy(hertz: bool, kn: f64, overlap: f64) -> f64 {
    if hertz {
        0.4 * kn * overlap * overlap
    } else {
        0.5 * kn * overlap * overlap
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::contact_law::damping_beta;

    fn props(e: f64) -> PairProperties {
        PairProperties {
            youngs_effective: 1e7,
            shear_effective: 4e6,
            restitution: e,
            beta: damping_beta(e),
            friction: 0.5,
            rolling_friction: 0.1,
        }
    }

    #[test]
    fn hertz_force_is_derivative_of_energy() {
        // F = 4/3 E* sqrt(R*) d^(3/2) is -dU/dd of U = 8/15 E* sqrt(R*) d^(5/2).
        let p = props(1.0);
        let (r, d) = (1e-3_f64, 1e-5_f64);
        let u = |d: f64| 8.0 / 15.0 * p.youngs_effective * r.sqrt() * d.powf(2.5);
        let h = 1e-9;
        let du = (u(d + h) - u(d - h)) / (2.0 * h);
        let c = hertz_coefficients(&p, d, r, 1e-4);
        let f = normal_force(&c, d, 0.0);
        assert!((f - du).abs() / f < 1e-6, "{f} vs {du}");
        assert_eq!(c.gamman, 0.0, "e = 1 means no damping");
    }

    #[test]
    fn precomputed_hertz_matches_the_formula() {
        let p = props(0.6);
        let fast = HertzPair::new(&p).coefficients(3e-6, 7e-4, 2e-5);
        let slow = hertz_coefficients(&p, 3e-6, 7e-4, 2e-5);
        for (a, b) in [
            (fast.kn, slow.kn),
            (fast.kt, slow.kt),
            (fast.gamman, slow.gamman),
            (fast.gammat, slow.gammat),
        ] {
            assert!((a - b).abs() <= 1e-14 * b.abs(), "{a} vs {b}");
        }
    }

    #[test]
    fn damping_opposes_approach() {
        let p = props(0.5);
        let c = hertz_coefficients(&p, 1e-5, 1e-3, 1e-4);
        assert!(c.gamman > 0.0 && c.gammat > 0.0);
        assert!(normal_force(&c, 1e-5, -1.0) > normal_force(&c, 1e-5, 0.0));
    }

    #[test]
    fn linear_damping_gives_zeta() {
        let p = props(0.7);
        let c = linear_coefficients(&p, 1e-3, 2.0, Some(50.0), 1.0, 1.0);
        let zeta = c.gamman / (2.0 * (2.0_f64 * 50.0).sqrt());
        let e = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((e - 0.7).abs() < 1e-12);
    }

    #[test]
    fn tangential_spring_caps_at_coulomb() {
        let p = props(0.5);
        let c = hertz_coefficients(&p, 1e-5, 1e-3, 1e-4);
        let mut shear = [0.0; 3];
        let n = [0.0, 0.0, 1.0];
        let fnorm = 2.0;
        let mut ft = [0.0; 3];
        for _ in 0..10_000 {
            ft = tangential_force(&mut shear, n, [1.0, 0.0, 0.0], 1e-5, &c, p.friction, fnorm);
        }
        assert!((vec3::norm(ft) - p.friction * fnorm).abs() < 1e-12);
        assert!(ft[0] < 0.0, "friction opposes slip");
        assert_eq!(shear[2], 0.0, "spring stays in the tangent plane");
    }

    #[test]
    fn tangential_spring_sticks_below_cap() {
        let p = props(1.0);
        let c = hertz_coefficients(&p, 1e-5, 1e-3, 1e-4);
        let mut shear = [0.0; 3];
        let ft = tangential_force(
            &mut shear,
            [0.0, 0.0, 1.0],
            [1e-3, 0.0, 0.0],
            1e-6,
            &c,
            0.5,
            10.0,
        );
        assert!((ft[0] + c.kt * 1e-9).abs() < 1e-20);
    }

    #[test]
    fn cdt_torque_magnitude() {
        let m = rolling_cdt([0.0, 3.0, 0.0], 0.1, 1e-3, 2.0);
        assert!((m[1] + 0.1 * 1e-3 * 2.0).abs() < 1e-18);
        assert_eq!(rolling_cdt([0.0; 3], 0.1, 1e-3, 2.0), [0.0; 3]);
    }

    #[test]
    fn epsd_caps_and_damps() {
        let mut spring = [0.0; 3];
        let n = [0.0, 0.0, 1.0];
        let mut m = [0.0; 3];
        for _ in 0..100_000 {
            m = rolling_epsd(
                &mut spring,
                n,
                [1.0, 0.0, 0.0],
                1e-5,
                1e5,
                0.1,
                1e-3,
                1.0,
                1e-9,
                0.3,
            );
        }
        assert!((vec3::norm(m) - 0.1 * 1e-3 * 1.0).abs() < 1e-15, "{m:?}");
        assert!(m[0] < 0.0);
    }
}
