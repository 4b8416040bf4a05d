//! The pair contacts of the native DEM: the kernel over the half neighbour list,
//! monomorphised over friction and rotation, and its run on T threads into private force
//! and torque buffers summed in thread order (bitwise reproducible for a thread count),
//! with chunks of equal numbers of neighbour entries.

use crate::particles::native::config::Config;
use crate::particles::native::contact::{self, coefficients, elastic_energy};
use crate::particles::native::dem::NativeDem;
use crate::particles::native::pass_stats::PassStats;
use crate::scene::{ContactModel, RollingModel};
use crate::vec3::{self, Vec3};
use rayon::prelude::*;

impl NativeDem {
    /// Dispatches the pair kernel on the plan's effects.
    pub(super) fn pair_forces(&mut self) -> PassStats {
        match (self.cfg.friction, self.cfg.rotation) {
            (false, false) => self.pair_forces_with::<false, false>(),
            (true, true) => self.pair_forces_with::<true, true>(),
            (false, true) => self.pair_forces_with::<false, true>(),
            (true, false) => self.pair_forces_with::<true, false>(),
        }
    }

    pub(super) fn pair_forces_with<const FRICTION: bool, const ROTATION: bool>(
        &mut self,
    ) -> PassStats {
        let n = self.state.len();
        let kernel = PairKernel {
            cfg: &self.cfg,
            x: &self.state.position,
            v: &self.state.velocity,
            w: &self.state.angular_velocity,
            r: &self.state.radius,
            m: if self.contact_mass.is_empty() {
                &self.state.mass
            } else {
                &self.contact_mass
            },
            inertia: &self.state.inertia,
            mat: &self.state.material,
            offsets: &self.list.offsets,
            neighbours: &self.list.neighbours,
            tracked: self.tracked,
        };
        if self.cfg.threads <= 1 {
            zero(&mut self.force);
            if ROTATION {
                zero(&mut self.torque);
            }
            return kernel.run::<FRICTION, ROTATION>(
                0..n,
                &mut self.force,
                &mut self.torque,
                &mut self.list.shear,
                &mut self.list.roll,
            );
        }
        // Threads: contiguous chunks of particles, each with private buffers.
        let threads = self.cfg.threads;
        if self.buffers.len() != threads || self.buffers[0].0.len() != n {
            self.buffers = (0..threads)
                .map(|_| {
                    (
                        vec![[0.0; 3]; n],
                        if ROTATION {
                            vec![[0.0; 3]; n]
                        } else {
                            Vec::new()
                        },
                    )
                })
                .collect();
        }
        // Chunks of equal numbers of neighbour entries (not of particles: in spatial order,
        // a settled bed puts all contacts into the low chunks).
        let entries = self.list.offsets[n] as usize;
        let mut bounds: Vec<usize> = (0..=threads)
            .map(|t| {
                self.list
                    .offsets
                    .partition_point(|&o| (o as usize) < t * entries / threads)
                    .min(n)
            })
            .collect();
        bounds[0] = 0;
        bounds[threads] = n;
        // Split the histories at the chunk boundaries.
        let mut shear_parts = split_by(&mut self.list.shear, &bounds, &self.list.offsets, FRICTION);
        let mut roll_parts = split_by(
            &mut self.list.roll,
            &bounds,
            &self.list.offsets,
            self.cfg.rolling == RollingModel::Epsd,
        );
        let buffers = &mut self.buffers;
        let pool = self.pool.as_ref().expect("a pool exists when threads > 1");
        let stats: Vec<PassStats> = pool.install(|| {
            buffers
                .par_iter_mut()
                .zip(shear_parts.par_iter_mut())
                .zip(roll_parts.par_iter_mut())
                .enumerate()
                .map(|(t, (((f, tq), sh), ro))| {
                    zero(f);
                    if ROTATION {
                        zero(tq);
                    }
                    kernel.run::<FRICTION, ROTATION>(bounds[t]..bounds[t + 1], f, tq, sh, ro)
                })
                .collect()
        });
        // Sum the buffers in thread order.
        let buffers = &self.buffers;
        let force = &mut self.force;
        let torque = &mut self.torque;
        pool.install(|| {
            force.par_iter_mut().enumerate().for_each(|(i, f)| {
                let mut s = buffers[0].0[i];
                for b in &buffers[1..] {
                    vec3::add_assign(&mut s, b.0[i]);
                }
                *f = s;
            });
            if ROTATION {
                torque.par_iter_mut().enumerate().for_each(|(i, f)| {
                    let mut s = buffers[0].1[i];
                    for b in &buffers[1..] {
                        vec3::add_assign(&mut s, b.1[i]);
                    }
                    *f = s;
                });
            }
        });
        let mut total = PassStats::default();
        for s in &stats {
            total.merge(s);
        }
        total
    }
}

/// Read-only inputs of the pair kernel.
struct PairKernel<'a> {
    cfg: &'a Config,
    x: &'a [Vec3],
    v: &'a [Vec3],
    w: &'a [Vec3],
    r: &'a [f64],
    m: &'a [f64],
    inertia: &'a [f64],
    mat: &'a [u16],
    offsets: &'a [u32],
    neighbours: &'a [u32],
    tracked: usize,
}

impl PairKernel<'_> {
    /// Pair forces of particles `range` (and their partners) into `force`/`torque`;
    /// `shear`/`roll` are the histories of exactly the entries of `range`.
    #[inline(never)]
    fn run<const FRICTION: bool, const ROTATION: bool>(
        &self,
        range: std::ops::Range<usize>,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        shear: &mut [Vec3],
        roll: &mut [Vec3],
    ) -> PassStats {
        let cfg = self.cfg;
        let hertz = cfg.contact.model == ContactModel::Hertz;
        let periodic = cfg.periodicity.any();
        let rolling = if ROTATION {
            cfg.rolling
        } else {
            RollingModel::None
        };
        let base = self.offsets[range.start] as usize;
        let nmat = cfg.materials.len();
        let mut stats = PassStats::default();
        for i in range {
            let xi = self.x[i];
            let vi = self.v[i];
            let ri = self.r[i];
            let mi = self.m[i];
            let mati = self.mat[i];
            let mut fi = [0.0; 3];
            let mut ti = [0.0; 3];
            for e in self.offsets[i] as usize..self.offsets[i + 1] as usize {
                let j = self.neighbours[e] as usize;
                let d = if periodic {
                    cfg.periodicity.displacement(xi, self.x[j])
                } else {
                    vec3::sub(xi, self.x[j])
                };
                let rj = self.r[j];
                let sum = ri + rj;
                let r2 = vec3::dot(d, d);
                if r2 >= sum * sum {
                    // Contact lost: forget its history (written only if there is one).
                    if FRICTION && shear[e - base] != [0.0; 3] {
                        shear[e - base] = [0.0; 3];
                    }
                    if rolling == RollingModel::Epsd && roll[e - base] != [0.0; 3] {
                        roll[e - base] = [0.0; 3];
                    }
                    continue;
                }
                let dist = r2.sqrt();
                let overlap = sum - dist;
                let en = vec3::scale(d, 1.0 / dist);
                let vr = vec3::sub(vi, self.v[j]);
                let vn = vec3::dot(vr, en);
                let mj = self.m[j];
                let r_eff = ri * rj / sum;
                let m_eff = mi * mj / (mi + mj);
                let pair_index = mati as usize * nmat + self.mat[j] as usize;
                let p = &cfg.materials.pairs[pair_index];
                let c = if hertz {
                    cfg.hertz[pair_index].coefficients(overlap, r_eff, m_eff)
                } else {
                    coefficients(false, p, overlap, r_eff, m_eff, &cfg.contact)
                };
                let fnorm = contact::normal_force(&c, overlap, vn);
                let mut f = vec3::scale(en, fnorm);
                if FRICTION {
                    let vt = vec3::sub(vr, vec3::scale(en, vn));
                    let vtr = if ROTATION {
                        let wr = vec3::add(vec3::scale(self.w[i], ri), vec3::scale(self.w[j], rj));
                        vec3::sub(vt, vec3::cross(wr, en))
                    } else {
                        vt
                    };
                    let ft = contact::tangential_force(
                        &mut shear[e - base],
                        en,
                        vtr,
                        cfg.dt,
                        &c,
                        p.friction,
                        fnorm,
                    );
                    vec3::add_assign(&mut f, ft);
                    if ROTATION {
                        let tor = vec3::cross(en, ft);
                        vec3::sub_assign(&mut ti, vec3::scale(tor, ri));
                        vec3::sub_assign(&mut torque[j], vec3::scale(tor, rj));
                    }
                }
                if ROTATION && rolling != RollingModel::None && p.rolling_friction > 0.0 {
                    let wrel = vec3::sub(self.w[i], self.w[j]);
                    let m = match rolling {
                        RollingModel::ConstantTorque => {
                            contact::rolling_cdt(wrel, p.rolling_friction, r_eff, fnorm)
                        }
                        RollingModel::Epsd => {
                            let wroll = vec3::sub(wrel, vec3::scale(en, vec3::dot(wrel, en)));
                            let a = self.inertia[i] + mi * ri * ri;
                            let b = self.inertia[j] + mj * rj * rj;
                            contact::rolling_epsd(
                                &mut roll[e - base],
                                en,
                                wroll,
                                cfg.dt,
                                c.kn,
                                p.rolling_friction,
                                r_eff,
                                fnorm,
                                a * b / (a + b),
                                cfg.contact.rolling_damping,
                            )
                        }
                        RollingModel::None => [0.0; 3],
                    };
                    vec3::add_assign(&mut ti, m);
                    vec3::sub_assign(&mut torque[j], m);
                }
                vec3::add_assign(&mut fi, f);
                vec3::sub_assign(&mut force[j], f);
                stats.active += 1;
                if i == self.tracked || j == self.tracked {
                    stats.first += 1;
                }
                stats.elastic += elastic_energy(hertz, c.kn, overlap);
                let frac = overlap / ri.min(rj);
                if frac > stats.worst_overlap {
                    stats.worst_overlap = frac;
                    stats.worst_pair = (i as u32, j as u32);
                }
            }
            vec3::add_assign(&mut force[i], fi);
            if ROTATION {
                vec3::add_assign(&mut torque[i], ti);
            }
        }
        stats
    }
}

fn zero(v: &mut [Vec3]) {
    for x in v.iter_mut() {
        *x = [0.0; 3];
    }
}

/// Splits `v` (one entry per neighbour-list entry) into the parts of each particle chunk.
fn split_by<'a>(
    v: &'a mut [Vec3],
    bounds: &[usize],
    offsets: &[u32],
    used: bool,
) -> Vec<&'a mut [Vec3]> {
    let chunks = bounds.len() - 1;
    if !used {
        return (0..chunks).map(|_| <&mut [Vec3]>::default()).collect();
    }
    let mut parts = Vec::with_capacity(chunks);
    let mut rest = v;
    for t in 0..chunks {
        let len = (offsets[bounds[t + 1]] - offsets[bounds[t]]) as usize;
        let (a, b) = rest.split_at_mut(len);
        parts.push(a);
        rest = b;
    }
    parts
}
