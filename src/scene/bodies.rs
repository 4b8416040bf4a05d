//! `[[bodies]]`: large spheres among the bed particles (1-1000 times larger), DEM bodies
//! that collide with the bed and the walls, with the model of their momentum exchange with
//! the fluid (fictitious particles, big-particle void fraction or volume penalization), and
//! their validation (the body fits the domain, parameters in range).

use super::names::{closest, named_enum, unknown_name_message};
use super::validate::checker::{number, vector, Checker, AXES};
use super::{FaceKind, MetricName, Scene, SceneError, Vec3, WallSpec};
use serde::{Deserialize, Serialize};

named_enum!(
    /// How a large body exchanges momentum with the fluid.
    BodyModel, "body model", default = Auto, {
        /// Penalization without a bed, fictitious particles with one (`fluidize check`
        /// says which and why).
        Auto => "auto",
        /// Fictitious particle method (Tsuji et al., AIChE J. 2014): the body is, for the
        /// fluid only, an agglomerate of particles of `d_fic` at solid fraction `alpha_fic`,
        /// with a binary-mixture drag over the cells it covers.
        Fictitious => "fictitious",
        /// The body as one particle: its volume over the cells whose centres it holds, one
        /// drag law of the scene's `coupling.drag` at its own diameter (needs ~8 cells per
        /// body diameter).
        BigParticle => "big_particle",
        /// Volume penalization (Kolomenskiy & Schneider, J. Comput. Phys. 2009): the fluid
        /// inside the body is forced to its velocity, f = rho / eta (U_s - u); for a single
        /// body in a fluid with no bed.
        Penalization => "penalization",
    }
);

/// Solid fraction of the densest packing of equal spheres, pi / sqrt(18) (Kepler; Hales
/// 2005): the largest `alpha_fic` fictitious particles can have.
pub const DENSEST_PACKING: f64 = 0.740_480_489_693_061;

/// Default `alpha_fic`, Tsuji et al. (2014).
pub const DEFAULT_ALPHA_FIC: f64 = 0.74;

/// Default penalization time eta, s: the body's slip against the fluid inside it is
/// (rho_s / rho - 1) g eta, 0.1 mm/s for a body twice as dense as the fluid.
pub const DEFAULT_PENALIZATION_TIME: f64 = 1e-5;

/// One `[[bodies]]` entry.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Material name (density and contact properties).
    pub material: String,
    /// Diameter, m, > 0.
    pub diameter: f64,
    /// Centre at the start, m; the whole sphere inside the domain and the walls.
    pub position: Vec3,
    /// Initial velocity, m/s. Default zero.
    #[serde(default)]
    pub velocity: Vec3,
    /// Fluid momentum exchange model. Default `auto`.
    #[serde(default)]
    pub model: BodyModel,
    /// Fictitious particle diameter, m, in (0, diameter / 2]. Default: half the smallest
    /// bed particle diameter (Tsuji et al. 2014).
    #[serde(default)]
    pub d_fic: Option<f64>,
    /// Fictitious particles' solid fraction, in (0, 0.7405]. Default 0.74.
    #[serde(default = "default_alpha_fic")]
    pub alpha_fic: f64,
    /// Penalization time eta, s (> 0): permeability over viscosity. Default 1e-5 s.
    #[serde(default = "default_eta")]
    pub eta: f64,
    /// A measured history of the body's vertical velocity to compare with (metric
    /// `velocity_history_error`): a CSV file, relative to the scene file, of time (s) and
    /// velocity (m/s) rows in increasing time, after `#` comment lines and one header line.
    #[serde(default)]
    pub reference_velocity: Option<String>,
}

/// Reads a velocity history (`reference_velocity`): lines starting with `#` are comments,
/// the first other line is a header, then `time, velocity` rows, at least two, times
/// increasing. The error says what is wrong, and where.
pub fn read_velocity_series(path: &std::path::Path) -> Result<Vec<(f64, f64)>, String> {
    let text = crate::scene::input_file::read_text(path, crate::scene::input_file::MAX_DATA_BYTES)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut rows: Vec<(f64, f64)> = Vec::new();
    let mut header = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !header {
            header = true;
            continue;
        }
        let bad = || {
            format!(
                "{} line {}: `{line}` is not two numbers `time, velocity`",
                path.display(),
                n + 1
            )
        };
        let mut parts = line.split(',').map(|x| x.trim().parse::<f64>());
        let (Some(Ok(t)), Some(Ok(u)), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad());
        };
        if !(t.is_finite() && u.is_finite()) {
            return Err(bad());
        }
        if let Some(&(last, _)) = rows.last() {
            if t <= last {
                return Err(format!(
                    "{} line {}: time {t} s does not increase (the row before: {last} s)",
                    path.display(),
                    n + 1
                ));
            }
        }
        rows.push((t, u));
    }
    if rows.len() < 2 {
        return Err(format!(
            "{}: needs at least two `time, velocity` rows after the header, found {}",
            path.display(),
            rows.len()
        ));
    }
    Ok(rows)
}

fn default_alpha_fic() -> f64 {
    DEFAULT_ALPHA_FIC
}
fn default_eta() -> f64 {
    DEFAULT_PENALIZATION_TIME
}

/// The model a body uses in a scene, and why (what `fluidize check` prints).
pub fn resolve_model(scene: &Scene, body: &BodySpec) -> (BodyModel, String) {
    let has_bed = scene
        .particles
        .iter()
        .any(|g| g.count > 0 || g.file.is_some());
    let d_p = smallest_bed_diameter(scene);
    match body.model {
        BodyModel::Auto if !has_bed => (
            BodyModel::Penalization,
            "auto: no bed particles, so the limit of small, dense fictitious particles: volume penalization".into(),
        ),
        BodyModel::Auto => (
            BodyModel::Fictitious,
            match d_p {
                Some(d) => format!(
                    "auto: a bed is present and the body is {:.1} times its smallest particles: fictitious particles",
                    body.diameter / d
                ),
                None => "auto: a bed is present: fictitious particles".into(),
            },
        ),
        m => (m, "chosen in the scene (`model`)".into()),
    }
}

/// The smallest diameter a bed group declares (fixed, or the distribution's minimum), m.
pub fn smallest_bed_diameter(scene: &Scene) -> Option<f64> {
    use super::Diameter;
    scene
        .particles
        .iter()
        .filter_map(|g| match &g.diameter {
            Some(Diameter::Fixed(d)) => Some(*d),
            Some(Diameter::Distribution(dd)) => dd
                .min
                .or(dd.mean)
                .or_else(|| dd.values.iter().cloned().reduce(f64::min)),
            None => None,
        })
        .reduce(f64::min)
}

/// The fictitious diameter a body uses: its `d_fic`, or half the smallest bed diameter.
pub fn fictitious_diameter(scene: &Scene, body: &BodySpec) -> Option<f64> {
    body.d_fic
        .or_else(|| smallest_bed_diameter(scene).map(|d| 0.5 * d))
}

/// Checks every `[[bodies]]` entry; the first problem found is returned.
pub fn validate(scene: &Scene) -> Result<(), SceneError> {
    let c = Checker::new(scene);
    // The metrics of the first body need one (and its fluid force a fluid).
    for m in &scene.scene.metrics {
        if *m == MetricName::VelocityHistoryError
            && scene
                .bodies
                .first()
                .and_then(|b| b.reference_velocity.as_ref())
                .is_none()
        {
            return Err(c.fail(
                "scene.metrics",
                format!("{:?}", m.name()),
                "compares the first [[bodies]] entry's vertical velocity with its measured history: needs bodies.0.reference_velocity (a CSV file of time and velocity)",
            ));
        }
        let needs_fluid = *m == MetricName::SphereFluidForceZ;
        let body_metric = needs_fluid || *m == MetricName::SphereHeightMean;
        if body_metric && (scene.bodies.is_empty() || (needs_fluid && scene.fluid.is_none())) {
            return Err(c.fail(
                "scene.metrics",
                format!("{:?}", m.name()),
                if needs_fluid {
                    "measures the fluid's force on the first [[bodies]] entry: needs a [[bodies]] entry and a [fluid]"
                } else {
                    "measures the first [[bodies]] entry: needs a [[bodies]] entry"
                },
            ));
        }
    }
    for (i, b) in scene.bodies.iter().enumerate() {
        let at = format!("bodies.{i}");
        if !scene.materials.contains_key(&b.material) {
            let names: Vec<&str> = scene.materials.keys().map(String::as_str).collect();
            let hint = closest(&b.material, &names)
                .map(|c| format!(" (did you mean {c:?}?)"))
                .unwrap_or_default();
            return Err(c.fail(
                &format!("{at}.material"),
                format!("{:?}", b.material),
                format!(
                    "no material of that name; valid names: {}{hint}",
                    names.join(", ")
                ),
            ));
        }
        if !(b.diameter.is_finite() && b.diameter > 0.0) {
            return Err(c.fail(
                &format!("{at}.diameter"),
                number(b.diameter),
                "must be a finite number > 0 (m)",
            ));
        }
        for (key, v) in [("position", b.position), ("velocity", b.velocity)] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(c.fail(
                    &format!("{at}.{key}"),
                    vector(v),
                    "every component must be a finite number",
                ));
            }
        }
        fits(&c, scene, &at, b)?;
        let r = 0.5 * b.diameter;
        for (j, o) in scene.bodies.iter().enumerate().take(i) {
            let d = crate::vec3::norm(crate::vec3::sub(b.position, o.position));
            if d < r + 0.5 * o.diameter {
                return Err(c.fail(
                    &format!("{at}.position"),
                    vector(b.position),
                    format!(
                        "the body overlaps bodies.{j} (centres {} m apart, radii sum {} m)",
                        number(d),
                        number(r + 0.5 * o.diameter)
                    ),
                ));
            }
        }
        if !(b.alpha_fic.is_finite() && b.alpha_fic > 0.0 && b.alpha_fic <= DENSEST_PACKING) {
            return Err(c.fail(
                &format!("{at}.alpha_fic"),
                number(b.alpha_fic),
                format!(
                    "must be in (0, {DENSEST_PACKING:.4}]: a solid fraction of fictitious spheres, at most the densest packing pi/sqrt(18)"
                ),
            ));
        }
        if !(b.eta.is_finite() && b.eta > 0.0) {
            return Err(c.fail(
                &format!("{at}.eta"),
                number(b.eta),
                "must be a finite number > 0 (s): the penalization time, permeability over viscosity",
            ));
        }
        if let Some(d) = b.d_fic {
            if !(d.is_finite() && d > 0.0 && d <= r) {
                return Err(c.fail(
                    &format!("{at}.d_fic"),
                    number(d),
                    format!(
                        "must be in (0, {}]: a fictitious particle is at most half the body's diameter",
                        number(r)
                    ),
                ));
            }
        }
        if let Some(file) = &b.reference_velocity {
            read_velocity_series(&scene.base_dir().join(file)).map_err(|why| {
                c.fail(
                    &format!("{at}.reference_velocity"),
                    format!("{file:?}"),
                    format!(
                        "a CSV file of the measured velocity, relative to the scene file: {why}"
                    ),
                )
            })?;
        }
        let (model, _) = resolve_model(scene, b);
        let has_bed = scene
            .particles
            .iter()
            .any(|g| g.count > 0 || g.file.is_some());
        match model {
            BodyModel::Penalization if has_bed => {
                return Err(c.fail(
                    &format!("{at}.model"),
                    "\"penalization\"".into(),
                    "volume penalization is for a body in a fluid with no bed particles; with a bed use \"fictitious\" or \"big_particle\"",
                ))
            }
            BodyModel::Fictitious if fictitious_diameter(scene, b).is_none() => {
                return Err(c.fail(
                    &format!("{at}.d_fic"),
                    "(missing)".into(),
                    "the fictitious model needs d_fic (m) when there are no bed particles to take d_p / 2 from",
                ))
            }
            _ => {}
        }
    }
    Ok(())
}

/// The body lies inside the domain (along axes that are not periodic) and on the particle
/// side of every extra wall.
fn fits(c: &Checker, scene: &Scene, at: &str, b: &BodySpec) -> Result<(), SceneError> {
    let r = 0.5 * b.diameter;
    let faces = scene.domain.faces.by_axis();
    for a in 0..3 {
        let (lo, hi) = (scene.domain.min[a], scene.domain.max[a]);
        if faces[a][0] == FaceKind::Periodic {
            if b.diameter > hi - lo {
                return Err(c.fail(
                    &format!("{at}.diameter"),
                    number(b.diameter),
                    format!(
                        "the body is wider than the periodic domain along {} ({} m)",
                        AXES[a],
                        number(hi - lo)
                    ),
                ));
            }
            continue;
        }
        let x = b.position[a];
        if x - r < lo || x + r > hi {
            return Err(c.fail(
                &format!("{at}.position"),
                vector(b.position),
                format!(
                    "the body (radius {} m) does not fit the domain along {}: its centre must be in [{}, {}]",
                    number(r),
                    AXES[a],
                    number(lo + r),
                    number(hi - r)
                ),
            ));
        }
    }
    for (k, w) in scene.walls.iter().enumerate() {
        let (inside, what) = match w {
            WallSpec::Plane { point, normal, .. } => {
                let n = crate::vec3::norm(*normal);
                let dist = crate::vec3::dot(crate::vec3::sub(b.position, *point), *normal) / n;
                (dist >= r, format!("{} m from the plane", number(dist)))
            }
            WallSpec::Cylinder {
                point,
                axis,
                radius,
                ..
            } => {
                let n = crate::vec3::norm(*axis);
                let e = crate::vec3::scale(*axis, 1.0 / n);
                let d = crate::vec3::sub(b.position, *point);
                let radial = crate::vec3::sub(d, crate::vec3::scale(e, crate::vec3::dot(d, e)));
                let rho = crate::vec3::norm(radial);
                (
                    rho + r <= *radius,
                    format!(
                        "{} m from the axis of a cylinder of radius {} m",
                        number(rho),
                        number(*radius)
                    ),
                )
            }
        };
        if !inside {
            return Err(c.fail(
                &format!("{at}.position"),
                vector(b.position),
                format!(
                    "the body (radius {} m) crosses walls.{k}: its centre is {what}",
                    number(r)
                ),
            ));
        }
    }
    Ok(())
}
