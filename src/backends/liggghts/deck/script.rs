//! The input script of a deck: the box, the atom types' materials and pair properties, the
//! contact model, gravity, the walls and the run, all from the plan.

use super::{num, AXES};
use crate::backends::liggghts::LiggghtsError;
use crate::particles::InitialParticles;
use crate::plan::{Plan, Wall, WallGeometry, WallOrigin};
use crate::scene::{ContactModel, RollingModel};
use std::path::Path;

/// `fix ID all property/global NAME peratomtypepair n v11 v12 ...`.
fn pair_fix(id: &str, name: &str, n: usize, values: &[f64]) -> String {
    let mut s = format!("fix {id} all property/global {name} peratomtypepair {n}");
    for v in values {
        s.push(' ');
        s.push_str(&num(*v));
    }
    s
}

/// The `model ...` words shared by `pair_style gran` and `fix wall/gran`.
fn model_words(plan: &Plan) -> Result<String, LiggghtsError> {
    let contact = &plan.dem.contact;
    let mut words = match contact.model {
        ContactModel::Hertz => "model hertz tangential history".to_string(),
        ContactModel::Linear => {
            if let Some(k) = contact.stiffness {
                return Err(LiggghtsError::Unsupported {
                    what: format!("contact.stiffness = {k}"),
                    why: "the deck maps the linear model to LIGGGHTS `model hooke`, which derives the stiffness from youngs_modulus and contact.characteristic_velocity; remove contact.stiffness".into(),
                });
            }
            if contact.tangential_stiffness_ratio != 1.0 {
                return Err(LiggghtsError::Unsupported {
                    what: format!(
                        "contact.tangential_stiffness_ratio = {}",
                        contact.tangential_stiffness_ratio
                    ),
                    why: "LIGGGHTS `model hooke` uses a tangential stiffness equal to the normal one (ratio 1)".into(),
                });
            }
            "model hooke tangential history".to_string()
        }
    };
    match contact.rolling {
        RollingModel::None => {}
        RollingModel::ConstantTorque => words.push_str(" rolling_friction cdt"),
        RollingModel::Epsd => words.push_str(" rolling_friction epsd"),
    }
    Ok(words)
}

/// The axis a unit vector lies along, if any.
fn aligned_axis(v: [f64; 3]) -> Option<usize> {
    let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if norm == 0.0 {
        return None;
    }
    (0..3).find(|&a| (0..3).all(|b| b == a || v[b].abs() <= 1e-12 * norm))
}

/// The LIGGGHTS primitive of a wall: `xplane 0.1` or `zcylinder 0.05 0 0`.
fn wall_primitive(wall: &Wall) -> Result<String, LiggghtsError> {
    match wall.geometry {
        WallGeometry::Plane { point, normal } => match aligned_axis(normal) {
            Some(a) => Ok(format!("{}plane {}", AXES[a], num(point[a]))),
            None => Err(LiggghtsError::Unsupported {
                what: format!("{} (plane with normal {normal:?})", scene_key(wall)),
                why: "LIGGGHTS primitive planes are xplane, yplane and zplane: the normal must lie along an axis".into(),
            }),
        },
        WallGeometry::Cylinder {
            point,
            axis,
            radius,
        } => match aligned_axis(axis) {
            // LIGGGHTS gives the centre in the two other axes in cyclic order:
            // x: (y, z), y: (z, x), z: (x, y).
            Some(a) => Ok(format!(
                "{}cylinder {} {} {}",
                AXES[a],
                num(radius),
                num(point[(a + 1) % 3]),
                num(point[(a + 2) % 3])
            )),
            None => Err(LiggghtsError::Unsupported {
                what: format!("{} (cylinder with axis {axis:?})", scene_key(wall)),
                why: "LIGGGHTS primitive cylinders are xcylinder, ycylinder and zcylinder: the axis must lie along an axis".into(),
            }),
        },
    }
}

/// The scene key of a wall, as messages name it: `walls[2]`, `domain.faces.z_min`.
fn scene_key(wall: &Wall) -> String {
    match wall.origin {
        WallOrigin::Scene(k) => format!("walls[{k}]"),
        WallOrigin::DomainFace { .. } => wall.label.clone(),
    }
}

/// The fix id of a wall: `wall_z_min` for a box face, `wall_2` for `[[walls]]` entry 2.
fn wall_fix_id(wall: &Wall) -> String {
    match wall.origin {
        WallOrigin::DomainFace { axis, side } => {
            format!(
                "wall_{}_{}",
                AXES[axis],
                if side == 0 { "min" } else { "max" }
            )
        }
        WallOrigin::Scene(k) => format!("wall_{k}"),
    }
}

/// A path for an input-script command, quoted when it holds white space.
pub(crate) fn script_path(path: &Path) -> String {
    let s = path.display().to_string();
    if s.contains(char::is_whitespace) {
        format!("\"{s}\"")
    } else {
        s
    }
}

/// The text of the input script; `data` is the data file it reads.
pub fn input_script(
    plan: &Plan,
    particles: &InitialParticles,
    dt: f64,
    steps: u64,
    data: &Path,
) -> Result<String, LiggghtsError> {
    let materials = &plan.materials;
    let n_types = materials.len();
    let model = model_words(plan)?;
    let contact = &plan.dem.contact;
    let mut s = String::new();
    let mut line = |text: &str| {
        s.push_str(text);
        s.push('\n');
    };

    line(&format!(
        "# LIGGGHTS 3.8 deck written by fluidize {} for scene `{}`",
        env!("CARGO_PKG_VERSION"),
        plan.name
    ));
    line(&format!(
        "# {} particles, {} types, dt = {} s, {} steps",
        particles.len(),
        n_types,
        num(dt),
        steps
    ));
    line("atom_style granular");
    line("atom_modify map array");
    let letter = |a: usize| if plan.periodic[a] { "p" } else { "f" };
    line(&format!(
        "boundary {} {} {}",
        letter(0),
        letter(1),
        letter(2)
    ));
    line("newton off");
    line("communicate single vel yes");
    line("units si");
    if materials.youngs_modulus.iter().any(|e| *e > 1e9) {
        // LIGGGHTS refuses youngsModulus above 1e9 Pa in SI units without this.
        line("hard_particles yes");
    }
    line(&format!("read_data {}", script_path(data)));

    // The native DEM's Verlet skin; LIGGGHTS needs a positive one (with no particles any
    // will do).
    let skin = if plan.dem.skin > 0.0 {
        plan.dem.skin
    } else {
        1e-3
    };
    line(&format!("neighbor {} bin", num(skin)));
    line("neigh_modify delay 0");

    let per_type = |values: &[f64]| values.iter().map(|v| num(*v)).collect::<Vec<_>>().join(" ");
    line(&format!(
        "fix m1 all property/global youngsModulus peratomtype {}",
        per_type(&materials.youngs_modulus)
    ));
    line(&format!(
        "fix m2 all property/global poissonsRatio peratomtype {}",
        per_type(&materials.poisson_ratio)
    ));
    let pairs = |f: &dyn Fn(&crate::plan::PairProperties) -> f64| {
        materials.pairs.iter().map(f).collect::<Vec<f64>>()
    };
    line(&pair_fix(
        "m3",
        "coefficientRestitution",
        n_types,
        &pairs(&|p| p.restitution),
    ));
    line(&pair_fix(
        "m4",
        "coefficientFriction",
        n_types,
        &pairs(&|p| p.friction),
    ));
    if contact.rolling != RollingModel::None {
        line(&pair_fix(
            "m5",
            "coefficientRollingFriction",
            n_types,
            &pairs(&|p| p.rolling_friction),
        ));
    }
    if contact.rolling == RollingModel::Epsd {
        line(&pair_fix(
            "m6",
            "coefficientRollingViscousDamping",
            n_types,
            &vec![contact.rolling_damping; n_types * n_types],
        ));
    }
    if contact.model == ContactModel::Linear {
        line(&format!(
            "fix m7 all property/global characteristicVelocity scalar {}",
            num(contact.characteristic_velocity)
        ));
    }

    line(&format!("pair_style gran {model}"));
    line("pair_coeff * *");
    line(&format!("timestep {}", num(dt)));

    let g = plan.gravity;
    let g_norm = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    if g_norm > 0.0 {
        line(&format!(
            "fix gravi all gravity {} vector {} {} {}",
            num(g_norm),
            num(g[0] / g_norm),
            num(g[1] / g_norm),
            num(g[2] / g_norm)
        ));
    }

    for wall in &plan.walls {
        line(&format!(
            "fix {} all wall/gran {model} primitive type {} {}",
            wall_fix_id(wall),
            wall.material as usize + 1,
            wall_primitive(wall)?
        ));
    }

    line("fix integr all nve/sphere");
    let open = plan.open.iter().flatten().any(|o| *o);
    line("thermo_style custom step atoms ke");
    line(&format!("thermo {}", (steps / 10).max(1)));
    if open {
        // Particles leaving through an open face are deleted, as the native side does.
        line("thermo_modify lost ignore norm no");
        line("compute_modify thermo_temp dynamic yes");
    } else {
        line("thermo_modify norm no");
    }
    line(&format!("run {steps}"));
    Ok(s)
}
