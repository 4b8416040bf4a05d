//! The particle-wall contacts of the native DEM over the candidate list: the same contact
//! laws as the pairs (the wall of infinite mass and radius), with tangential and rolling
//! histories per candidate and the walls' total force on the particles.

use crate::particles::native::contact::{self, coefficients, elastic_energy};
use crate::particles::native::dem::NativeDem;
use crate::particles::native::pass_stats::PassStats;
use crate::particles::native::walls;
use crate::scene::{ContactModel, RollingModel};
use crate::vec3;

impl NativeDem {
    /// Particle-wall contacts over the candidate list.
    pub(super) fn wall_forces(&mut self) -> PassStats {
        let cfg = &self.cfg;
        let mut stats = PassStats::default();
        let hertz = cfg.contact.model == ContactModel::Hertz;
        let wl = &mut self.wall_list;
        for e in 0..wl.particle.len() {
            let i = wl.particle[e] as usize;
            let wall = &cfg.walls[wl.wall[e] as usize];
            let xi = self.state.position[i];
            let ri = self.state.radius[i];
            let Some((overlap, en)) = walls::contact(&wall.geometry, xi, ri) else {
                if cfg.friction {
                    wl.shear[e] = [0.0; 3];
                }
                if !wl.roll.is_empty() {
                    wl.roll[e] = [0.0; 3];
                }
                continue;
            };
            let mi = match self.contact_mass.get(i) {
                Some(m) => *m,
                None => self.state.mass[i],
            };
            let p = cfg.materials.pair(self.state.material[i], wall.material);
            let c = coefficients(hertz, p, overlap, ri, mi, &cfg.contact);
            let vr = self.state.velocity[i];
            let vn = vec3::dot(vr, en);
            let fnorm = contact::normal_force(&c, overlap, vn);
            let mut f = vec3::scale(en, fnorm);
            if cfg.friction {
                let vt = vec3::sub(vr, vec3::scale(en, vn));
                let vtr = if cfg.rotation {
                    let wr = vec3::scale(self.state.angular_velocity[i], ri);
                    vec3::sub(vt, vec3::cross(wr, en))
                } else {
                    vt
                };
                let ft = contact::tangential_force(
                    &mut wl.shear[e],
                    en,
                    vtr,
                    cfg.dt,
                    &c,
                    p.friction,
                    fnorm,
                );
                vec3::add_assign(&mut f, ft);
                if cfg.rotation {
                    let tor = vec3::cross(en, ft);
                    vec3::sub_assign(&mut self.torque[i], vec3::scale(tor, ri));
                }
            }
            if cfg.rotation && cfg.rolling != RollingModel::None && p.rolling_friction > 0.0 {
                let wrel = self.state.angular_velocity[i];
                let m = match cfg.rolling {
                    RollingModel::ConstantTorque => {
                        contact::rolling_cdt(wrel, p.rolling_friction, ri, fnorm)
                    }
                    RollingModel::Epsd => {
                        let wroll = vec3::sub(wrel, vec3::scale(en, vec3::dot(wrel, en)));
                        let ir = self.state.inertia[i] + mi * ri * ri;
                        contact::rolling_epsd(
                            &mut wl.roll[e],
                            en,
                            wroll,
                            cfg.dt,
                            c.kn,
                            p.rolling_friction,
                            ri,
                            fnorm,
                            ir,
                            cfg.contact.rolling_damping,
                        )
                    }
                    RollingModel::None => [0.0; 3],
                };
                vec3::add_assign(&mut self.torque[i], m);
            }
            vec3::add_assign(&mut self.force[i], f);
            vec3::add_assign(&mut stats.wall_force, f);
            stats.active += 1;
            if i == self.tracked {
                stats.first += 1;
            }
            stats.elastic += elastic_energy(hertz, c.kn, overlap);
            let frac = overlap / ri;
            if frac > stats.worst_overlap {
                stats.worst_overlap = frac;
                stats.worst_pair = (i as u32, u32::MAX - wl.wall[e] as u32);
            }
        }
        stats
    }
}
