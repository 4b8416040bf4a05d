//! Momentum equation of one velocity component on its faces: assembly of
//! a_P u_P = sum_nb a_nb u_nb + b - c_p dp/dx (time derivative, upwind convection, viscous
//! Laplacian, implicit drag, gravity, sources), the PISO operator H(u) = b + sum a_nb u_nb,
//! and the Gauss-Seidel momentum predictor (slab-ordered on the larger grids so that it runs
//! on the fluid's threads, `par`; the assembly on pieces of faces).
//!
//! Per unit volume of a face's control volume (the half cells on either side):
//!   rho eps (u - u^n)/dt + rho [div(eps u u) - u div(eps u)] = -c_p dp/dx + div(c_v mu grad u)
//!     + c_g rho g + K_e (U_s - u) + S
//! with model A: c_p = c_v = c_g = eps, K_e = K_sl; model B: c_p = c_v = c_g = 1,
//! K_e = K_sl / eps (docs/models.md, "Fluid"). The convection is the non-conservative form (the
//! conservative one minus u times the mass balance, like OpenFOAM's
//! `fvm::div(phi,U) - fvm::Sp(fvc::div(phi),U)`), upwinded with the mass fluxes of the
//! previous step, which keeps a_P >= sum a_nb (bounded, diagonally dominant) for any dt.

use super::faces::{FaceKind, FaceSet, INLET, NONE, WALL};
use super::par::{self, piece, Par, SharedMut, PIECE};
use crate::fluid::spec::{Convection, Formulation};
use crate::vec3::Vec3;
use rayon::prelude::*;

/// The assembled equations of one component, one entry per face (fixed faces: a_P = 1,
/// no neighbours, b = the fixed value).
#[derive(Debug, Clone, Default)]
pub(crate) struct MomentumSystem {
    pub ap: Vec<f64>,
    pub an: Vec<[f64; 6]>,
    pub b: Vec<f64>,
    /// c_p / a_P: the face velocity's response to the pressure gradient, m^3 s / kg.
    pub dp: Vec<f64>,
}

impl MomentumSystem {
    pub fn new(n: usize) -> MomentumSystem {
        MomentumSystem {
            ap: vec![1.0; n],
            an: vec![[0.0; 6]; n],
            b: vec![0.0; n],
            dp: vec![0.0; n],
        }
    }
}

/// What the assembly reads besides the face layout and velocities.
pub(crate) struct MomentumInputs<'a> {
    pub density: f64,
    pub viscosity: f64,
    pub formulation: Formulation,
    pub convection: Convection,
    pub gravity: Vec3,
    pub dt: f64,
    pub spacing: Vec3,
    /// This step's void fraction per cell.
    pub eps: &'a [f64],
    pub ksl: &'a [f64],
    pub particle_velocity: &'a [Vec3],
    pub explicit_source: &'a [Vec3],
    /// Inlet velocity of each boundary face at the new time (zero elsewhere), [axis][side].
    pub inlet: [[Vec3; 2]; 3],
    /// Mass flux density rho eps u on the faces of each component, kg/(m^2 s), previous step.
    pub mass_flux: &'a [Vec<f64>; 3],
}

/// Assembles the equations of component `fs.axis` from the velocities `u` (this component's
/// faces, at the old time), on pieces of faces (element-wise: the same bits on any count).
pub(crate) fn assemble(
    par: Par,
    fs: &FaceSet,
    u: &[f64],
    inp: &MomentumInputs,
    sys: &mut MomentumSystem,
) {
    let n = fs.len();
    let MomentumSystem { ap, an, b, dp } = sys;
    let run = |p: usize, ap: &mut [f64], an: &mut [[f64; 6]], b: &mut [f64], dp: &mut [f64]| {
        for (k, f) in piece(p, n).enumerate() {
            let row = assemble_face(fs, u, inp, f);
            (ap[k], an[k], b[k], dp[k]) = row;
        }
    };
    if par != Par::SEQUENTIAL && n > PIECE {
        (
            ap.par_chunks_mut(PIECE),
            an.par_chunks_mut(PIECE),
            b.par_chunks_mut(PIECE),
            dp.par_chunks_mut(PIECE),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(p, (ap, an, b, dp))| run(p, ap, an, b, dp));
    } else {
        let chunks = ap
            .chunks_mut(PIECE)
            .zip(an.chunks_mut(PIECE))
            .zip(b.chunks_mut(PIECE))
            .zip(dp.chunks_mut(PIECE));
        for (p, (((ap, an), b), dp)) in chunks.enumerate() {
            run(p, ap, an, b, dp);
        }
    }
}

/// The equation of face `f`: (a_P, a_nb, b, c_p / a_P).
#[inline(always)]
fn assemble_face(
    fs: &FaceSet,
    u: &[f64],
    inp: &MomentumInputs,
    f: usize,
) -> (f64, [f64; 6], f64, f64) {
    let d = fs.axis;
    let rho = inp.density;
    let mu = inp.viscosity;
    let model_a = matches!(inp.formulation, Formulation::A);
    let inv_dx = inp.spacing.map(|h| 1.0 / h);
    let inv_dx2 = inp.spacing.map(|h| 1.0 / (h * h));
    let eps = inp.eps;
    // Drag coefficient as it enters the equation: K_sl (A) or K_sl / eps (B).
    let k_eff = |c: usize| {
        if model_a {
            inp.ksl[c]
        } else {
            inp.ksl[c] / eps[c]
        }
    };
    {
        if fs.kind[f] == FaceKind::Fixed {
            return (1.0, [0.0; 6], u[f], 0.0);
        }
        let [lo, hi] = fs.cells[f];
        // Face averages of the two cells (one cell on an outlet face).
        let (mut eps_f, mut count) = (0.0, 0.0);
        for c in [lo, hi] {
            if c != NONE {
                eps_f += eps[c as usize];
                count += 1.0;
            }
        }
        let inv = 1.0 / count;
        eps_f *= inv;
        // Each half of the face's control volume holds its own cell's packing: its drag acts
        // on that half's interstitial velocity, the face's superficial velocity over the
        // cell's void fraction, u_c = r u_f with r = eps_f / eps_c, and (model A) its pressure
        // term is eps_c grad p, so that in the face's equation (eps_f grad p) the half counts
        // r K_c (U_s,c - r u_f); model B (grad p alone) counts K_c / eps_c (U_s,c - r u_f).
        // Where eps is uniform (r = 1) this is the plain average, and it differs from it by
        // O(dz^2) where eps varies smoothly; across a bed surface it makes a steady packed
        // bed's pressure drop exact (two resistances in series), where the plain average
        // gives the bed's half cell the face's looser void fraction (first-order error).
        let (mut ke, mut kus, mut src) = (0.0, 0.0, 0.0);
        for c in [lo, hi] {
            if c != NONE {
                let c = c as usize;
                let r = eps_f / eps[c];
                let k = if model_a { k_eff(c) * r } else { k_eff(c) };
                ke += k * r;
                kus += k * inp.particle_velocity[c][d];
                src += inp.explicit_source[c][d];
            }
        }
        ke *= inv;
        kus *= inv;
        src *= inv;
        let c_eps = if model_a { eps_f } else { 1.0 };
        let unsteady = rho * eps_f / inp.dt;
        let mut ap = unsteady + ke;
        let mut b = unsteady * u[f] + c_eps * rho * inp.gravity[d] + kus + src;
        let mut an = [0.0; 6];
        let nbs = fs.neighbours[f];
        for a in 0..3 {
            for s in 0..2 {
                let slot = 2 * a + s;
                let code = nbs[slot];
                if code == NONE {
                    continue;
                }
                // Mass flux density through this side of the control volume (positive along
                // +a), and the viscous coefficient there.
                let (m, visc) = if a == d {
                    let g = code as usize;
                    let c = if s == 0 { lo } else { hi } as usize;
                    let cv = if model_a { eps[c] } else { 1.0 };
                    (
                        0.5 * (inp.mass_flux[d][f] + inp.mass_flux[d][g]),
                        mu * cv * inv_dx2[d],
                    )
                } else {
                    let [f1, f2] = fs.flux_faces[f][slot];
                    let flux = &inp.mass_flux[a];
                    let m = match (f1 != NONE, f2 != NONE) {
                        (true, true) => 0.5 * (flux[f1 as usize] + flux[f2 as usize]),
                        (true, false) => flux[f1 as usize],
                        (false, true) => flux[f2 as usize],
                        (false, false) => 0.0,
                    };
                    let cv = if model_a {
                        // eps on the edge: the cells around it that exist.
                        let mut sum = 0.0;
                        let mut n = 0.0;
                        let mut add = |c: u32| {
                            if c != NONE {
                                sum += eps[c as usize];
                                n += 1.0;
                            }
                        };
                        add(lo);
                        add(hi);
                        if code != WALL && code != INLET {
                            let [l2, h2] = fs.cells[code as usize];
                            add(l2);
                            add(h2);
                        }
                        sum / n
                    } else {
                        1.0
                    };
                    (m, mu * cv * inv_dx2[a])
                };
                // Upwind: only inflow couples to the neighbour.
                let conv = if s == 0 { m.max(0.0) } else { (-m).max(0.0) } * inv_dx[a];
                if inp.convection == Convection::VanLeer && code < INLET {
                    b -= deferred_correction(fs, f, slot, u, m) * inv_dx[a];
                }
                match code {
                    WALL => ap += 2.0 * visc + conv,
                    INLET => {
                        let coef = 2.0 * visc + conv;
                        ap += coef;
                        b += coef * inp.inlet[a][s][d];
                    }
                    _ => {
                        an[slot] = visc + conv;
                        ap += visc + conv;
                    }
                }
            }
        }
        (ap, an, b, c_eps / ap)
    }
}

/// The deferred correction of the convection through side `slot` (= 2 a + s) of face `f`'s
/// control volume, m_out (phi_vL - phi_up), kg/(m^2 s) m/s: the non-conservative convection
/// is sum over the sides of m_out (phi_side - u_P) / dx, with m_out the mass flux density out
/// through the side (`m` is along +a) and phi_side the velocity there; upwind takes
/// phi_up = the upwind node's (u_P on an outflow side: no term), van Leer's TVD value
/// phi_vL = u_U + psi(r) (u_D - u_U) / 2, r = (u_U - u_UU) / (u_D - u_U),
/// psi(r) = (r + |r|) / (1 + |r|), with U, D the nodes upwind and downwind of the side and
/// UU the next one upwind. Zero where UU is a wall, an inlet or missing (first order next to
/// boundaries). `u` the old velocities; `slot`'s neighbour is a face.
fn deferred_correction(fs: &FaceSet, f: usize, slot: usize, u: &[f64], m: f64) -> f64 {
    let (a, s) = (slot / 2, slot % 2);
    let g = fs.neighbours[f][slot] as usize;
    let m_out = if s == 0 { -m } else { m };
    let (far, up, down) = if m_out > 0.0 {
        (fs.neighbours[f][2 * a + 1 - s], u[f], u[g])
    } else {
        (fs.neighbours[g][slot], u[g], u[f])
    };
    if far >= INLET || down == up {
        return 0.0;
    }
    let r = (up - u[far as usize]) / (down - up);
    let psi = (r + r.abs()) / (1.0 + r.abs());
    m_out * 0.5 * psi * (down - up)
}

/// H(u)/a_P = (b + sum a_nb u_nb) / a_P on the unknown faces; the fixed value elsewhere.
pub(crate) fn h_over_ap(par: Par, fs: &FaceSet, sys: &MomentumSystem, u: &[f64], out: &mut [f64]) {
    par.for_pieces(out, |faces, out| {
        for (o, f) in out.iter_mut().zip(faces) {
            *o = if fs.kind[f] == FaceKind::Fixed {
                u[f]
            } else {
                (sys.b[f] + neighbour_sum(&fs.neighbours[f], &sys.an[f], u)) / sys.ap[f]
            };
        }
    });
}

#[inline(always)]
fn neighbour_sum(nbs: &[u32; 6], an: &[f64; 6], u: &[f64]) -> f64 {
    let mut s = 0.0;
    for slot in 0..6 {
        let g = nbs[slot];
        if an[slot] != 0.0 {
            s += an[slot] * u[g as usize];
        }
    }
    s
}

/// Gauss-Seidel sweeps of a_P u = b + sum a_nb u_nb - a_P dp grad_p, in place, with the face
/// pressure gradients given by `grad`, until no face changes by more than `tolerance` (m/s)
/// in a sweep or `max_sweeps` are done. Returns the sweeps done. Slab-ordered on the larger
/// face sets ([`par::slab_phases`]: the slabs of one phase at once), lexicographic below.
pub(crate) fn predictor_sweeps(
    par: Par,
    fs: &FaceSet,
    sys: &MomentumSystem,
    grad: &[f64],
    max_sweeps: usize,
    tolerance: f64,
    u: &mut [f64],
) -> usize {
    let planes = fs.dims[2];
    let slabs = par::slab_ordered(fs.len(), planes);
    let phases = if slabs {
        par::slab_phases(planes, fs.periodic[2])
    } else {
        [std::iter::once(0..planes).collect(), Vec::new(), Vec::new()]
    };
    let plane = fs.dims[0] * fs.dims[1];
    let x = SharedMut::new(u);
    for sweep in 1..=max_sweeps {
        let mut change: f64 = 0.0;
        for slabs in &phases {
            let changes = par.map(slabs.len(), |s| {
                let mut change: f64 = 0.0;
                let faces = slabs[s].start * plane..slabs[s].end * plane;
                for f in faces {
                    if fs.kind[f] == FaceKind::Fixed {
                        continue;
                    }
                    // SAFETY: a slab writes its own faces only and reads its own and those
                    // of the planes next to it, which belong to slabs of other phases
                    // (`slab_phases`; one slab of all planes when sequential).
                    unsafe {
                        let (nbs, an) = (&fs.neighbours[f], &sys.an[f]);
                        let mut s = 0.0;
                        for slot in 0..6 {
                            if an[slot] != 0.0 {
                                s += an[slot] * x.get(nbs[slot] as usize);
                            }
                        }
                        let h = sys.b[f] + s;
                        let new = h / sys.ap[f] - sys.dp[f] * grad[f];
                        change = change.max((new - x.get(f)).abs());
                        x.set(f, new);
                    }
                }
                change
            });
            change = changes.into_iter().fold(change, f64::max);
        }
        if change <= tolerance {
            return sweep;
        }
    }
    max_sweeps
}
