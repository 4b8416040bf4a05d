//! The contact laws as pure functions of numbers: a pair's effective moduli and damping
//! factor, the stiffness of the linear model, and the contact times that bound the DEM
//! step. The plan sizes the step with them; the native DEM's kernels compute forces with them.
//!
//! 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2, 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2;
//! beta = ln e / sqrt(ln^2 e + pi^2) (Tsuji, Tanaka & Ishida 1992, as in LIGGGHTS);
//! Rayleigh time (Li, Xu & Thornton 2005), Hertz contact time (Johnson 1985, sec. 11.4),
//! LIGGGHTS's `model hooke` stiffness, the damped linear spring's half period.

/// Coefficient of the Hertz contact duration, 2.87 (Johnson 1985, eq. 11.24: 2.868).
pub const HERTZ_TIME_COEFFICIENT: f64 = 2.87;

/// Contact properties of one pair of materials (or a material and a wall).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairProperties {
    /// Effective Young's modulus E*, Pa: 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2.
    pub youngs_effective: f64,
    /// Effective shear modulus G*, Pa: 1/G* = 2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2.
    pub shear_effective: f64,
    /// Restitution of the pair.
    pub restitution: f64,
    /// Damping factor beta = ln(e) / sqrt(ln(e)^2 + pi^2) (<= 0).
    pub beta: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Rolling friction coefficient.
    pub rolling_friction: f64,
}

/// The damping factor beta of the Hertz and linear models from a restitution coefficient.
pub fn damping_beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// The effective moduli (E*, G*), Pa, of two materials of Young's moduli E (Pa) and
/// Poisson ratios nu.
pub fn effective_moduli(
    youngs_a: f64,
    poisson_a: f64,
    youngs_b: f64,
    poisson_b: f64,
) -> (f64, f64) {
    let e =
        1.0 / ((1.0 - poisson_a * poisson_a) / youngs_a + (1.0 - poisson_b * poisson_b) / youngs_b);
    let g = 1.0
        / (2.0 * (2.0 - poisson_a) * (1.0 + poisson_a) / youngs_a
            + 2.0 * (2.0 - poisson_b) * (1.0 + poisson_b) / youngs_b);
    (e, g)
}

/// Rayleigh time of a sphere, s: t_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766)
/// (Li, Xu & Thornton 2005; as used by LIGGGHTS and EDEM).
pub fn rayleigh_time(radius: f64, density: f64, youngs: f64, poisson: f64) -> f64 {
    let shear = youngs / (2.0 * (1.0 + poisson));
    std::f64::consts::PI * radius * (density / shear).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Hertz contact duration of an elastic impact, s: t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5)
/// (Johnson 1985, Contact Mechanics, sec. 11.4).
pub fn hertz_contact_time(m_eff: f64, r_eff: f64, e_eff: f64, impact_velocity: f64) -> f64 {
    HERTZ_TIME_COEFFICIENT * (m_eff * m_eff / (r_eff * e_eff * e_eff * impact_velocity)).powf(0.2)
}

/// Normal stiffness of LIGGGHTS's `model hooke`, N/m:
/// k_n = 16/15 sqrt(R*) E* (15 m* V^2 / (16 sqrt(R*) E*))^(1/5), V the characteristic velocity.
pub fn hooke_stiffness(m_eff: f64, r_eff: f64, e_eff: f64, characteristic_velocity: f64) -> f64 {
    let s = r_eff.sqrt();
    16.0 / 15.0
        * s
        * e_eff
        * (15.0 * m_eff * characteristic_velocity * characteristic_velocity / (16.0 * s * e_eff))
            .powf(0.2)
}

/// Damped contact duration of the linear spring-dashpot, s: pi / (omega_0 sqrt(1 - zeta^2)).
pub fn linear_contact_time(stiffness: f64, m_eff: f64, restitution: f64) -> f64 {
    let b = damping_beta(restitution);
    let zeta = -b; // zeta = -ln e / sqrt(ln^2 e + pi^2)
    std::f64::consts::PI / ((stiffness / m_eff).sqrt() * (1.0 - zeta * zeta).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_limits() {
        assert_eq!(damping_beta(1.0), 0.0);
        assert!(damping_beta(0.5) < 0.0);
        // e -> 0: beta -> -1.
        assert!((damping_beta(1e-12) + 1.0).abs() < 0.01);
    }

    #[test]
    fn linear_contact_time_undamped_is_half_period() {
        let t = linear_contact_time(100.0, 1.0, 1.0);
        assert!((t - std::f64::consts::PI / 10.0).abs() < 1e-15);
    }

    #[test]
    fn rayleigh_time_of_glass() {
        // R = 1.5 mm, rho 2500, E 1e7, nu 0.3: G = 3.846e6, sqrt(rho/G) = 0.025495,
        // pi R sqrt = 1.2015e-4, / 0.92553 = 1.2982e-4 s.
        let t = rayleigh_time(1.5e-3, 2500.0, 1e7, 0.3);
        assert!((t - 1.2982e-4).abs() / 1.2982e-4 < 1e-3, "{t}");
    }
}
