//! The contact property table of the plan: every pair of the scene's materials with its
//! effective moduli, restitution and damping factor, friction and rolling friction (a
//! `[[material_pairs]]` entry overrides the means of the two materials).

pub use crate::particles::contact_law::PairProperties;
use crate::particles::contact_law::{damping_beta, effective_moduli};
use crate::scene::{Material, Scene};

/// The pair property table, `n x n` over the scene's materials (alphabetical order).
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialTable {
    pub names: Vec<String>,
    /// Per material: density, kg/m^3; Young's modulus, Pa; Poisson's ratio (what an external
    /// DEM is given per atom type).
    pub density: Vec<f64>,
    pub youngs_modulus: Vec<f64>,
    pub poisson_ratio: Vec<f64>,
    pub pairs: Vec<PairProperties>,
}

impl MaterialTable {
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Properties of the pair (a, b).
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairProperties {
        &self.pairs[a as usize * self.names.len() + b as usize]
    }
    pub fn index(&self, name: &str) -> Option<u16> {
        self.names.iter().position(|n| n == name).map(|i| i as u16)
    }
}

/// The pair property table of the scene's materials.
pub fn material_table(scene: &Scene) -> MaterialTable {
    let names: Vec<String> = scene.materials.keys().cloned().collect();
    let mats: Vec<&Material> = scene.materials.values().collect();
    let n = names.len();
    let mut pairs = Vec::with_capacity(n * n);
    for a in 0..n {
        for b in 0..n {
            let (ma, mb) = (mats[a], mats[b]);
            let over = scene.material_pairs.iter().find(|p| {
                (p.materials[0] == names[a] && p.materials[1] == names[b])
                    || (p.materials[0] == names[b] && p.materials[1] == names[a])
            });
            let restitution = over
                .and_then(|p| p.restitution)
                .unwrap_or(0.5 * (ma.restitution + mb.restitution));
            let friction = over
                .and_then(|p| p.friction)
                .unwrap_or(0.5 * (ma.friction + mb.friction));
            let rolling_friction = over
                .and_then(|p| p.rolling_friction)
                .unwrap_or(0.5 * (ma.rolling_friction + mb.rolling_friction));
            let (e, g) = effective_moduli(
                ma.youngs_modulus,
                ma.poisson_ratio,
                mb.youngs_modulus,
                mb.poisson_ratio,
            );
            pairs.push(PairProperties {
                youngs_effective: e,
                shear_effective: g,
                restitution,
                beta: damping_beta(restitution),
                friction,
                rolling_friction,
            });
        }
    }
    MaterialTable {
        names,
        density: mats.iter().map(|m| m.density).collect(),
        youngs_modulus: mats.iter().map(|m| m.youngs_modulus).collect(),
        poisson_ratio: mats.iter().map(|m| m.poisson_ratio).collect(),
        pairs,
    }
}
