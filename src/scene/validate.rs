//! Validation of a deserialised scene: every value in range, every name known, every
//! region inside the domain. Errors name the file, the key, the value and what is valid.
//!
//! The checks are tables of `(key, value, Rule)` per section; [`Rule`] says what is valid
//! and how to say so. Stability of the time step is not judged here: the plan does that,
//! with the contact-time limits in hand.

use super::names::closest;
use super::{
    AutoOr, ContactSpec, DemSpec, Diameter, DiameterDistribution, DiameterDistributionKind,
    FaceKind, OutputSpec, ParticleGroup, Scene, SceneError, Vec3, WallSpec,
};
use std::path::Path;

/// Axis names, in component order.
pub(crate) const AXES: [&str; 3] = ["x", "y", "z"];

/// Checks a scene; the first problem found is returned.
pub fn validate(scene: &Scene) -> Result<(), SceneError> {
    let c = Checker {
        file: &scene.source,
    };
    header(&c, scene)?;
    domain(&c, scene)?;
    materials(&c, scene)?;
    walls(&c, scene)?;
    for (index, group) in scene.particles.iter().enumerate() {
        particle_group(&c, scene, index, group)?;
    }
    super::bodies::validate(scene)?;
    super::clump::validate(scene)?;
    contact(&c, &scene.contact)?;
    dem(&c, &scene.dem)?;
    output(&c, &scene.output)?;
    fluid_section(&c, scene)?;
    coupling_section(&c, scene)?;
    openfoam_case(&c, scene)?;
    study_section(&c, scene)
}

/// What a number must be. Every rule also requires a finite number.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// `> 0`.
    Positive,
    /// `>= 0`.
    NonNegative,
    /// `lo < v < hi`.
    Open(f64, f64),
    /// `lo < v <= hi`.
    OpenClosed(f64, f64),
    /// `lo <= v <= hi`.
    Closed(f64, f64),
}

impl Rule {
    fn holds(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Rule::Positive => v > 0.0,
                Rule::NonNegative => v >= 0.0,
                Rule::Open(lo, hi) => lo < v && v < hi,
                Rule::OpenClosed(lo, hi) => lo < v && v <= hi,
                Rule::Closed(lo, hi) => lo <= v && v <= hi,
            }
    }

    fn describe(self) -> String {
        match self {
            Rule::Positive => "must be a finite number > 0".into(),
            Rule::NonNegative => "must be a finite number >= 0".into(),
            Rule::Open(lo, hi) => {
                format!("must be in ({lo}, {hi}): greater than {lo} and less than {hi}")
            }
            Rule::OpenClosed(lo, hi) => {
                format!("must be in ({lo}, {hi}]: greater than {lo} and at most {hi}")
            }
            Rule::Closed(lo, hi) => {
                format!("must be in [{lo}, {hi}]: at least {lo} and at most {hi}")
            }
        }
    }
}

/// A number as a message shows it: plain for ordinary magnitudes, else scientific.
pub(crate) fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A vector as a message shows it, `[0, 0, -9.81]`.
pub(crate) fn vector(v: Vec3) -> String {
    format!("[{}, {}, {}]", number(v[0]), number(v[1]), number(v[2]))
}

fn quoted(s: &str) -> String {
    format!("{s:?}")
}

/// Makes the errors of one scene file.
struct Checker<'a> {
    file: &'a Path,
}

type Check = Result<(), SceneError>;

impl Checker<'_> {
    fn fail(&self, key: &str, value: String, expected: impl Into<String>) -> SceneError {
        SceneError::OutOfRange {
            file: self.file.to_path_buf(),
            key: key.to_string(),
            value,
            expected: expected.into(),
        }
    }

    fn number(&self, key: &str, value: f64, rule: Rule) -> Check {
        if rule.holds(value) {
            Ok(())
        } else {
            Err(self.fail(key, number(value), rule.describe()))
        }
    }

    fn optional(&self, key: &str, value: Option<f64>, rule: Rule) -> Check {
        value.map_or(Ok(()), |v| self.number(key, v, rule))
    }

    /// Checks `prefix.name` for every `(name, value, rule)` of a table.
    fn fields(&self, prefix: &str, table: &[(&str, f64, Rule)]) -> Check {
        table.iter().try_for_each(|&(name, value, rule)| {
            self.number(&format!("{prefix}.{name}"), value, rule)
        })
    }

    /// As [`Checker::fields`], for values that may be absent.
    fn optional_fields(&self, prefix: &str, table: &[(&str, Option<f64>, Rule)]) -> Check {
        table.iter().try_for_each(|&(name, value, rule)| {
            self.optional(&format!("{prefix}.{name}"), value, rule)
        })
    }

    fn finite_vector(&self, key: &str, v: Vec3) -> Check {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(self.fail(key, vector(v), "must be three finite numbers"))
        }
    }

    fn nonzero_vector(&self, key: &str, v: Vec3) -> Check {
        self.finite_vector(key, v)?;
        if v.iter().any(|&x| x != 0.0) {
            Ok(())
        } else {
            Err(self.fail(
                key,
                vector(v),
                "must be a non-zero direction, e.g. [0, 0, 1]",
            ))
        }
    }

    /// `max` must exceed `min` on every axis.
    fn ordered_box(&self, min_key: &str, min: Vec3, max_key: &str, max: Vec3) -> Check {
        self.finite_vector(min_key, min)?;
        self.finite_vector(max_key, max)?;
        match (0..3).find(|&a| max[a] <= min[a]) {
            None => Ok(()),
            Some(a) => Err(self.fail(
                max_key,
                vector(max),
                format!(
                    "must exceed {min_key} = {} on every axis; on {}, {} is not greater than {}",
                    vector(min),
                    AXES[a],
                    number(max[a]),
                    number(min[a])
                ),
            )),
        }
    }

    /// `name` must be a material of the scene.
    fn material_ref(&self, key: &str, name: &str, scene: &Scene) -> Check {
        if scene.materials.contains_key(name) {
            return Ok(());
        }
        let valid: Vec<&str> = scene.materials.keys().map(String::as_str).collect();
        let mut expected = format!(
            "no material of that name; valid names: {}",
            valid.join(", ")
        );
        if let Some(c) = closest(name, &valid) {
            expected.push_str(&format!(" (did you mean `{c}`?)"));
        }
        Err(self.fail(key, quoted(name), expected))
    }
}

fn header(c: &Checker, scene: &Scene) -> Check {
    let h = &scene.scene;
    if let Some(problem) = directory_name_problem(&h.name) {
        return Err(c.fail(
            "scene.name",
            quoted(&h.name),
            format!("{problem}; the name is used as the output directory out/<name>"),
        ));
    }
    c.number("scene.duration", h.duration, Rule::Positive)?;
    c.finite_vector("scene.gravity", h.gravity)
}

/// Why `name` cannot be one directory name, if it cannot.
fn directory_name_problem(name: &str) -> Option<&'static str> {
    const FORBIDDEN: &[char] = &['/', '\\', ':', '*', '?', '"', '<', '>', '|'];
    if name.trim().is_empty() {
        Some("must not be empty")
    } else if name == "." || name == ".." {
        Some("must not be `.` or `..`")
    } else if name.contains(FORBIDDEN) || name.chars().any(char::is_control) {
        Some("must not contain / \\ : * ? \" < > | or control characters")
    } else if name.trim() != name {
        Some("must not start or end with white space")
    } else {
        None
    }
}

fn domain(c: &Checker, scene: &Scene) -> Check {
    let d = &scene.domain;
    c.ordered_box("domain.min", d.min, "domain.max", d.max)?;
    for (axis, [low, high]) in AXES.iter().zip(d.faces.by_axis()) {
        if (low == FaceKind::Periodic) != (high == FaceKind::Periodic) {
            let (periodic, other, other_kind) = if low == FaceKind::Periodic {
                ("min", "max", high)
            } else {
                ("max", "min", low)
            };
            return Err(c.fail(
                &format!("domain.faces.{axis}_{periodic}"),
                quoted("periodic"),
                format!(
                    "periodic faces come in pairs, but domain.faces.{axis}_{other} is \"{other_kind}\": \
                     make both domain.faces.{axis}_min and domain.faces.{axis}_max periodic, or neither"
                ),
            ));
        }
    }
    // `wall_material` is checked with the materials (see `materials`).
    Ok(())
}

fn materials(c: &Checker, scene: &Scene) -> Check {
    let fluid_only = scene.fluid.is_some() && scene.particles.is_empty();
    if scene.materials.is_empty() && !fluid_only {
        return Err(c.fail(
            "materials",
            "{}".into(),
            "needs at least one material, e.g. [materials.glass] with density, youngs_modulus, \
             poisson_ratio and restitution",
        ));
    }
    for (name, m) in &scene.materials {
        c.fields(
            &format!("materials.{name}"),
            &[
                ("density", m.density, Rule::Positive),
                ("youngs_modulus", m.youngs_modulus, Rule::Positive),
                ("poisson_ratio", m.poisson_ratio, Rule::Open(-1.0, 0.5)),
                ("restitution", m.restitution, Rule::OpenClosed(0.0, 1.0)),
                ("friction", m.friction, Rule::NonNegative),
                ("rolling_friction", m.rolling_friction, Rule::NonNegative),
            ],
        )?;
    }
    if let Some(m) = &scene.domain.wall_material {
        c.material_ref("domain.wall_material", m, scene)?;
    }
    let mut seen: Vec<([&str; 2], usize)> = Vec::new();
    for (i, pair) in scene.material_pairs.iter().enumerate() {
        let at = format!("material_pairs.{i}");
        for (j, name) in pair.materials.iter().enumerate() {
            c.material_ref(&format!("{at}.materials.{j}"), name, scene)?;
        }
        let mut names = [pair.materials[0].as_str(), pair.materials[1].as_str()];
        names.sort_unstable();
        if let Some((_, first)) = seen.iter().find(|(n, _)| *n == names) {
            return Err(c.fail(
                &format!("{at}.materials"),
                format!("[{:?}, {:?}]", names[0], names[1]),
                format!(
                    "this pair is already given by material_pairs.{first}; give each pair once"
                ),
            ));
        }
        seen.push((names, i));
        c.optional_fields(
            &at,
            &[
                ("restitution", pair.restitution, Rule::OpenClosed(0.0, 1.0)),
                ("friction", pair.friction, Rule::NonNegative),
                ("rolling_friction", pair.rolling_friction, Rule::NonNegative),
            ],
        )?;
    }
    Ok(())
}

fn walls(c: &Checker, scene: &Scene) -> Check {
    for (i, wall) in scene.walls.iter().enumerate() {
        let at = format!("walls.{i}");
        let material = match wall {
            WallSpec::Plane {
                point,
                normal,
                material,
            } => {
                c.finite_vector(&format!("{at}.point"), *point)?;
                c.nonzero_vector(&format!("{at}.normal"), *normal)?;
                material
            }
            WallSpec::Cylinder {
                point,
                axis,
                radius,
                material,
            } => {
                c.finite_vector(&format!("{at}.point"), *point)?;
                c.nonzero_vector(&format!("{at}.axis"), *axis)?;
                c.number(&format!("{at}.radius"), *radius, Rule::Positive)?;
                material
            }
        };
        if let Some(m) = material {
            c.material_ref(&format!("{at}.material"), m, scene)?;
        }
    }
    Ok(())
}

fn particle_group(c: &Checker, scene: &Scene, index: usize, g: &ParticleGroup) -> Check {
    let at = format!("particles.{index}");
    c.material_ref(&format!("{at}.material"), &g.material, scene)?;
    match (&g.diameter, &g.file) {
        (None, None) => {
            return Err(c.fail(
                &format!("{at}.diameter"),
                "(missing)".into(),
                "a particle group needs either `diameter` (a number, m, or a distribution table) \
                 or `file` (a CSV of particles)",
            ))
        }
        (Some(_), Some(file)) => return Err(c.fail(
            &format!("{at}.file"),
            quoted(&file.display().to_string()),
            "give either `diameter` or `file`, not both: the file gives every particle's diameter",
        )),
        (Some(Diameter::Fixed(d)), None) => {
            c.number(&format!("{at}.diameter"), *d, Rule::Positive)?
        }
        (Some(Diameter::Distribution(dist)), None) => {
            distribution(c, &format!("{at}.diameter"), dist)?
        }
        (None, Some(_)) => {}
    }
    if g.file.is_none() && g.count == 0 {
        return Err(c.fail(
            &format!("{at}.count"),
            "0".into(),
            "must be at least 1 (or give `file` to read the particles from a CSV file)",
        ));
    }
    if let Some(region) = &g.region {
        let (min_key, max_key) = (format!("{at}.region.min"), format!("{at}.region.max"));
        c.ordered_box(&min_key, region.min, &max_key, region.max)?;
        let d = &scene.domain;
        for a in 0..3 {
            let (key, v, problem) = if region.min[a] < d.min[a] {
                (&min_key, region.min, "below domain.min")
            } else if region.max[a] > d.max[a] {
                (&max_key, region.max, "above domain.max")
            } else {
                continue;
            };
            return Err(c.fail(
                key,
                vector(v),
                format!(
                    "the region must lie inside the domain {} .. {}; on {}, {} is {problem}",
                    vector(d.min),
                    vector(d.max),
                    AXES[a],
                    number(v[a])
                ),
            ));
        }
    }
    c.finite_vector(&format!("{at}.velocity"), g.velocity)?;
    c.finite_vector(&format!("{at}.angular_velocity"), g.angular_velocity)
}

/// A size distribution: the keys its kind needs, in range, and no key it does not use.
fn distribution(c: &Checker, at: &str, d: &DiameterDistribution) -> Check {
    use DiameterDistributionKind as Kind;
    let kind = d.distribution;
    let given = [
        ("min", d.min.is_some()),
        ("max", d.max.is_some()),
        ("mean", d.mean.is_some()),
        ("std", d.std.is_some()),
        ("values", !d.values.is_empty()),
        ("weights", !d.weights.is_empty()),
    ];
    let (required, optional): (&[&str], &[&str]) = match kind {
        Kind::Uniform => (&["min", "max"], &[]),
        Kind::Normal => (&["mean", "std"], &["min", "max"]),
        Kind::Discrete => (&["values", "weights"], &[]),
    };
    let uses = format!(
        "a {kind} distribution takes {}",
        uses_list(required, optional)
    );
    for (name, present) in given {
        if present && !required.contains(&name) && !optional.contains(&name) {
            return Err(c.fail(
                &format!("{at}.{name}"),
                "(given)".into(),
                format!("not used: {uses}"),
            ));
        }
        if !present && required.contains(&name) {
            return Err(c.fail(
                &format!("{at}.{name}"),
                "(missing)".into(),
                format!("required: {uses}"),
            ));
        }
    }
    let min_max_ordered = |min: f64, max: f64| {
        if min < max {
            Ok(())
        } else {
            Err(c.fail(
                &format!("{at}.max"),
                number(max),
                format!("must be greater than {at}.min = {}", number(min)),
            ))
        }
    };
    match kind {
        Kind::Uniform => {
            let (min, max) = (d.min.unwrap_or_default(), d.max.unwrap_or_default());
            c.fields(
                at,
                &[("min", min, Rule::Positive), ("max", max, Rule::Positive)],
            )?;
            min_max_ordered(min, max)
        }
        Kind::Normal => {
            let mean = d.mean.unwrap_or_default();
            c.fields(
                at,
                &[
                    ("mean", mean, Rule::Positive),
                    ("std", d.std.unwrap_or_default(), Rule::NonNegative),
                ],
            )?;
            c.optional_fields(
                at,
                &[
                    ("min", d.min, Rule::Positive),
                    ("max", d.max, Rule::Positive),
                ],
            )?;
            if let (Some(min), Some(max)) = (d.min, d.max) {
                min_max_ordered(min, max)?;
            }
            // Truncation bounds on either side of the mean keep the rejection sampling cheap.
            if let Some(min) = d.min.filter(|&m| m > mean) {
                return Err(c.fail(
                    &format!("{at}.min"),
                    number(min),
                    format!("must be at most the mean {}", number(mean)),
                ));
            }
            if let Some(max) = d.max.filter(|&m| m < mean) {
                return Err(c.fail(
                    &format!("{at}.max"),
                    number(max),
                    format!("must be at least the mean {}", number(mean)),
                ));
            }
            Ok(())
        }
        Kind::Discrete => {
            if d.weights.len() != d.values.len() {
                return Err(c.fail(
                    &format!("{at}.weights"),
                    format!("({} weights)", d.weights.len()),
                    format!("must give one weight per value ({} values)", d.values.len()),
                ));
            }
            for (i, (&v, &w)) in d.values.iter().zip(&d.weights).enumerate() {
                c.number(&format!("{at}.values.{i}"), v, Rule::Positive)?;
                c.number(&format!("{at}.weights.{i}"), w, Rule::NonNegative)?;
            }
            let sum: f64 = d.weights.iter().sum();
            if sum > 0.0 {
                Ok(())
            } else {
                Err(c.fail(
                    &format!("{at}.weights"),
                    format!("(sum {})", number(sum)),
                    "the weights (number fractions) must have a positive sum",
                ))
            }
        }
    }
}

fn uses_list(required: &[&str], optional: &[&str]) -> String {
    let mut s = required.join(" and ");
    if !optional.is_empty() {
        s.push_str(&format!(", and optionally {}", optional.join(" and ")));
    }
    s
}

fn contact(c: &Checker, s: &ContactSpec) -> Check {
    c.optional("contact.stiffness", s.stiffness, Rule::Positive)?;
    c.fields(
        "contact",
        &[
            (
                "tangential_stiffness_ratio",
                s.tangential_stiffness_ratio,
                Rule::Positive,
            ),
            (
                "characteristic_velocity",
                s.characteristic_velocity,
                Rule::Positive,
            ),
            ("rolling_damping", s.rolling_damping, Rule::Closed(0.0, 1.0)),
        ],
    )
}

fn dem(c: &Checker, s: &DemSpec) -> Check {
    let value = |a: AutoOr| match a {
        AutoOr::Auto => None,
        AutoOr::Value(v) => Some(v),
    };
    c.optional_fields(
        "dem",
        &[
            ("time_step", value(s.time_step), Rule::Positive),
            ("impact_velocity", value(s.impact_velocity), Rule::Positive),
        ],
    )?;
    c.fields(
        "dem",
        &[
            ("auto_fraction", s.auto_fraction, Rule::OpenClosed(0.0, 0.2)),
            ("skin", s.skin, Rule::OpenClosed(0.0, 1.0)),
        ],
    )
}

fn output(c: &Checker, s: &OutputSpec) -> Check {
    c.optional_fields(
        "output",
        &[
            ("interval", s.interval, Rule::Positive),
            ("checkpoint_interval", s.checkpoint_interval, Rule::Positive),
        ],
    )
}

/// `[fluid]`: properties, grid, time step, boundaries, solid regions.
fn fluid_section(c: &Checker, scene: &Scene) -> Check {
    use super::fluid::{BoundarySpec, SolidRegion, TimeFunctionSpec};
    let Some(f) = &scene.fluid else {
        return Ok(());
    };
    for (key, value) in [
        ("fluid.density", f.density),
        ("fluid.viscosity", f.viscosity),
    ] {
        match value {
            None => {
                return Err(c.fail(
                    key,
                    "(missing)".into(),
                    "a scene with a [fluid] needs it: a finite number > 0 (kg/m^3 for density, Pa s for the dynamic viscosity)",
                ))
            }
            Some(v) => c.number(key, v, Rule::Positive)?,
        }
    }
    for (a, n) in f.cells.iter().enumerate() {
        if *n == 0 {
            return Err(c.fail(
                "fluid.cells",
                format!("[{}, {}, {}]", f.cells[0], f.cells[1], f.cells[2]),
                format!("every axis needs at least one cell; {} has none", AXES[a]),
            ));
        }
    }
    let total = f.cells[0] as u64 * f.cells[1] as u64 * f.cells[2] as u64;
    if total > 50_000_000 {
        return Err(c.fail(
            "fluid.cells",
            format!("[{}, {}, {}]", f.cells[0], f.cells[1], f.cells[2]),
            format!("{total} cells is beyond what this machine can hold; at most 5e7"),
        ));
    }
    if let AutoOr::Value(v) = f.time_step {
        c.number("fluid.time_step", v, Rule::Positive)?;
    }
    c.fields(
        "fluid",
        &[
            ("cfl", f.cfl, Rule::OpenClosed(0.0, 1.0)),
            (
                "pressure_tolerance",
                f.pressure_tolerance,
                Rule::Open(0.0, 1.0),
            ),
        ],
    )?;
    if f.correctors < 2 {
        return Err(c.fail(
            "fluid.correctors",
            f.correctors.to_string(),
            "PISO needs at least 2 correctors (Issa 1986)",
        ));
    }
    c.finite_vector("fluid.initial_velocity", f.initial_velocity)?;
    let faces = scene.domain.faces.by_axis();
    for (a, sides) in f.boundaries.by_axis().iter().enumerate() {
        for (side, (name, spec)) in sides.iter().enumerate() {
            let key = format!("fluid.boundaries.{name}");
            let domain_periodic = faces[a][side] == FaceKind::Periodic;
            let fluid_periodic =
                matches!(spec, Some(BoundarySpec::Periodic)) || (spec.is_none() && domain_periodic);
            if fluid_periodic != domain_periodic {
                return Err(c.fail(
                    &key,
                    spec.map(|s| format!("{{ type = \"{}\" }}", s.type_name()))
                        .unwrap_or_else(|| "(not given: no_slip)".into()),
                    format!(
                        "the fluid is periodic on a face exactly when the domain is: domain.faces.{name} is {}",
                        faces[a][side]
                    ),
                ));
            }
            if let Some(BoundarySpec::VelocityInlet { velocity, function }) = spec {
                c.finite_vector(&format!("{key}.velocity"), *velocity)?;
                if let Some(func) = function {
                    let fk = format!("{key}.function");
                    match func {
                        TimeFunctionSpec::Constant { value } => c.number(
                            &format!("{fk}.value"),
                            *value,
                            Rule::Closed(f64::MIN, f64::MAX),
                        )?,
                        TimeFunctionSpec::Ramp { from, to, duration } => {
                            c.number(&format!("{fk}.duration"), *duration, Rule::Positive)?;
                            c.number(
                                &format!("{fk}.from"),
                                *from,
                                Rule::Closed(f64::MIN, f64::MAX),
                            )?;
                            c.number(&format!("{fk}.to"), *to, Rule::Closed(f64::MIN, f64::MAX))?;
                        }
                        TimeFunctionSpec::Table { points } => {
                            if points.is_empty() {
                                return Err(c.fail(
                                    &format!("{fk}.points"),
                                    "[]".into(),
                                    "needs at least one [time, value] point",
                                ));
                            }
                            for (k, w) in points.windows(2).enumerate() {
                                if w[1][0].partial_cmp(&w[0][0])
                                    != Some(std::cmp::Ordering::Greater)
                                {
                                    return Err(c.fail(
                                        &format!("{fk}.points.{}", k + 1),
                                        format!("[{}, {}]", number(w[1][0]), number(w[1][1])),
                                        format!(
                                            "times must increase; the point before is at t = {}",
                                            number(w[0][0])
                                        ),
                                    ));
                                }
                            }
                            for (k, p) in points.iter().enumerate() {
                                if !p[0].is_finite() || !p[1].is_finite() {
                                    return Err(c.fail(
                                        &format!("{fk}.points.{k}"),
                                        format!("[{}, {}]", p[0], p[1]),
                                        "must be finite numbers",
                                    ));
                                }
                            }
                        }
                        TimeFunctionSpec::Pulsed { a, b, frequency } => {
                            c.number(&format!("{fk}.frequency"), *frequency, Rule::Positive)?;
                            c.number(&format!("{fk}.a"), *a, Rule::Closed(f64::MIN, f64::MAX))?;
                            c.number(&format!("{fk}.b"), *b, Rule::Closed(f64::MIN, f64::MAX))?;
                        }
                    }
                }
            }
            if let Some(BoundarySpec::PressureOutlet { pressure }) = spec {
                c.number(
                    &format!("{key}.pressure"),
                    *pressure,
                    Rule::Closed(f64::MIN, f64::MAX),
                )?;
            }
        }
    }
    for (i, r) in f.solid.iter().enumerate() {
        let key = format!("fluid.solid.{i}");
        match r {
            SolidRegion::Box { min, max } => {
                c.ordered_box(&format!("{key}.min"), *min, &format!("{key}.max"), *max)?
            }
            SolidRegion::OutsideCylinder {
                point,
                axis,
                radius,
            } => {
                c.finite_vector(&format!("{key}.point"), *point)?;
                c.nonzero_vector(&format!("{key}.axis"), *axis)?;
                c.number(&format!("{key}.radius"), *radius, Rule::Positive)?;
            }
        }
    }
    Ok(())
}

/// `fluid.openfoam_case`: an existing OpenFOAM case folder with a mesh (or a blockMeshDict)
/// and the initial U and p; on its mesh only the coupling models that need no structured
/// grid are available (the centre void fraction, the cell's values, no smoothing, the
/// pressure-gradient or buoyancy force), and no solid cells.
fn openfoam_case(c: &Checker, scene: &Scene) -> Check {
    use super::names::FluidForceName;
    use crate::coupling::interpolate::InterpolationMethod;
    use crate::coupling::void_fraction::VoidFractionModel;
    let Some(f) = &scene.fluid else {
        return Ok(());
    };
    let Some(case) = &f.openfoam_case else {
        return Ok(());
    };
    let key = "fluid.openfoam_case";
    let dir = scene.base_dir().join(case);
    let shown = dir.display();
    if !dir.is_dir() {
        return Err(c.fail(
            key,
            quoted(case),
            format!("an OpenFOAM case folder, relative to the scene file; {shown} is not a folder"),
        ));
    }
    if !dir.join("constant/polyMesh").is_dir() && !dir.join("system/blockMeshDict").is_file() {
        return Err(c.fail(
            key,
            quoted(case),
            format!("an OpenFOAM case with its mesh: {shown} has neither constant/polyMesh nor system/blockMeshDict"),
        ));
    }
    for field in ["0/U", "0/p"] {
        if !dir.join(field).is_file() {
            return Err(c.fail(
                key,
                quoted(case),
                format!("the case needs its initial fields with the boundary conditions of its patches: {shown} has no {field}"),
            ));
        }
    }
    if !f.solid.is_empty() {
        return Err(c.fail(
            "fluid.solid",
            format!("({} region(s))", f.solid.len()),
            "solid cells are fluidize's grid; with fluid.openfoam_case the case's mesh is the fluid: remove fluid.solid",
        ));
    }
    if !scene.bodies.is_empty() {
        return Err(c.fail(
            "bodies",
            format!("({} large bodies)", scene.bodies.len()),
            "large bodies spread over fluidize's grid cells; with fluid.openfoam_case the case's mesh is the fluid: remove [[bodies]] or fluid.openfoam_case",
        ));
    }
    let Some(k) = &scene.coupling else {
        return Ok(());
    };
    if k.void_fraction != VoidFractionModel::Centre {
        return Err(c.fail(
            "coupling.void_fraction",
            quoted(k.void_fraction.name()),
            "on an OpenFOAM case's own mesh (fluid.openfoam_case) only \"centre\" is available: each particle's volume into the cell OpenFOAM locates its centre in; the other models need fluidize's structured grid",
        ));
    }
    if k.interpolation != InterpolationMethod::Cell {
        return Err(c.fail(
            "coupling.interpolation",
            quoted(k.interpolation.name()),
            "on an OpenFOAM case's own mesh (fluid.openfoam_case) only \"cell\" is available (the values of the cell holding the particle)",
        ));
    }
    if k.smoothing_length != 0.0 {
        return Err(c.fail(
            "coupling.smoothing_length",
            number(k.smoothing_length),
            "smoothing works on fluidize's structured grid; with fluid.openfoam_case it must be 0",
        ));
    }
    for (i, force) in k.forces.iter().enumerate() {
        if !matches!(
            force,
            FluidForceName::PressureGradient | FluidForceName::Buoyancy
        ) {
            return Err(c.fail(
                &format!("coupling.forces.{i}"),
                quoted(force.name()),
                "on an OpenFOAM case's own mesh (fluid.openfoam_case) the forces besides drag are \"pressure_gradient\" or \"buoyancy\"; the others need derived fields of fluidize's structured grid",
            ));
        }
    }
    Ok(())
}

/// `[coupling]`: only with a fluid; parameters in range.
fn coupling_section(c: &Checker, scene: &Scene) -> Check {
    use super::names::FluidForceName;
    let Some(k) = &scene.coupling else {
        return Ok(());
    };
    if scene.fluid.is_none() {
        return Err(c.fail(
            "coupling",
            "(a [coupling] section)".into(),
            "coupling needs a fluid: add a [fluid] section (density, viscosity, cells) or remove [coupling]",
        ));
    }
    c.optional("coupling.gaussian_sigma", k.gaussian_sigma, Rule::Positive)?;
    c.number(
        "coupling.smoothing_length",
        k.smoothing_length,
        Rule::NonNegative,
    )?;
    c.number(
        "coupling.min_void_fraction",
        k.min_void_fraction,
        Rule::Open(0.0, 1.0),
    )?;
    for (i, f) in k.forces.iter().enumerate() {
        if k.forces[..i].contains(f) {
            return Err(c.fail(
                &format!("coupling.forces.{i}"),
                quoted(f.name()),
                "each force may be listed once",
            ));
        }
    }
    if k.forces.contains(&FluidForceName::Buoyancy)
        && k.forces.contains(&FluidForceName::PressureGradient)
    {
        return Err(c.fail(
            "coupling.forces",
            "[\"pressure_gradient\", \"buoyancy\"]".into(),
            "the fluid pressure includes its hydrostatic part, so pressure_gradient already carries buoyancy: list one of them",
        ));
    }
    if let AutoOr::Value(v) = k.interval {
        if !(v >= 1.0 && v.fract() == 0.0 && v <= 1e9) {
            return Err(c.fail(
                "coupling.interval",
                number(v),
                "the coupling interval is a whole number of DEM steps per CFD step (1, 2, 3, ...) or \"auto\"",
            ));
        }
    }
    Ok(())
}

/// `[study]` on its own: something to vary with values, non-zero references, one
/// reference per metric, a positive target. Whether the rest of the scene can feed the study
/// (its metrics, a formula's inputs) is checked by `fluidize study` when it runs, so that
/// `fluidize run --set ...` is never refused because of the study section.
fn study_section(c: &Checker, scene: &Scene) -> Check {
    let Some(s) = &scene.study else {
        return Ok(());
    };
    for (i, v) in s.vary.iter().enumerate() {
        let at = format!("study.vary.{i}");
        if v.key.trim().is_empty() || v.key.split('.').any(|p| p.trim().is_empty()) {
            return Err(c.fail(
                &format!("{at}.key"),
                quoted(&v.key),
                "must be a dotted scene key as --set takes it, e.g. \"dem.auto_fraction\"",
            ));
        }
        if s.vary[..i].iter().any(|w| w.key == v.key) {
            return Err(c.fail(
                &format!("{at}.key"),
                quoted(&v.key),
                "each key may be varied once: list all its values in one entry",
            ));
        }
        if v.values.is_empty() {
            return Err(c.fail(
                &format!("{at}.values"),
                "[]".into(),
                "give at least one value, coarse to fine (the last is the finest)",
            ));
        }
    }
    for (&m, &v) in &s.reference {
        if !(v.is_finite() && v != 0.0) {
            return Err(c.fail(
                &format!("study.reference.{}", m.name()),
                number(v),
                "must be a finite, non-zero number (errors are relative to it)",
            ));
        }
    }
    if let Some(f) = s.reference_formula {
        let key = "study.reference_formula";
        let m = f.metric();
        if s.reference.contains_key(&m) {
            return Err(c.fail(
                key,
                quoted(f.name()),
                format!(
                    "study.reference.{} also gives a reference for `{}`: keep one of them",
                    m.name(),
                    m.name()
                ),
            ));
        }
        if let Some(chosen) = s.metric.filter(|&chosen| chosen != m) {
            return Err(c.fail(
                key,
                quoted(f.name()),
                format!(
                    "it is a reference for `{}`, not for study.metric = `{}`",
                    m.name(),
                    chosen.name()
                ),
            ));
        }
    }
    c.optional("study.target_error", s.target_error, Rule::Positive)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
[scene]
name = "demo"
duration = 0.1
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
[materials.glass]
density = 2500.0
youngs_modulus = 1e7
poisson_ratio = 0.3
restitution = 0.9
friction = 0.3
[[particles]]
material = "glass"
count = 100
diameter = 0.003
"#;

    fn load(extra: &[&str]) -> Result<Scene, SceneError> {
        let sets: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        crate::scene::from_str(MINIMAL, Path::new("demo.toml"), &sets)
    }

    fn key_of(e: SceneError) -> String {
        match e {
            SceneError::OutOfRange { key, .. } => key,
            other => panic!("expected OutOfRange, got {other}"),
        }
    }

    #[test]
    fn minimal_scene_is_valid() {
        load(&[]).unwrap();
    }

    #[test]
    fn rules_hold_at_their_bounds() {
        assert!(Rule::OpenClosed(0.0, 1.0).holds(1.0));
        assert!(!Rule::OpenClosed(0.0, 1.0).holds(0.0));
        assert!(!Rule::Open(-1.0, 0.5).holds(0.5));
        assert!(Rule::Closed(0.0, 1.0).holds(0.0));
        assert!(Rule::NonNegative.holds(0.0));
        assert!(!Rule::Positive.holds(0.0));
        assert!(!Rule::NonNegative.holds(f64::NAN));
        assert!(!Rule::Positive.holds(f64::INFINITY));
    }

    #[test]
    fn each_section_reports_its_key() {
        let cases = [
            ("scene.name=\"a/b\"", "scene.name"),
            ("scene.gravity=[0, 0, nan]", "scene.gravity"),
            ("domain.max=[0.1, 0.0, 0.1]", "domain.max"),
            ("domain.faces.y_max=\"periodic\"", "domain.faces.y_max"),
            ("domain.wall_material=\"steel\"", "domain.wall_material"),
            ("materials.glass.friction=-1", "materials.glass.friction"),
            ("walls=[{type=\"plane\", point=[0,0,0], normal=[0,0,0]}]", "walls.0.normal"),
            ("walls=[{type=\"cylinder\", point=[0,0,0], axis=[0,0,1], radius=0}]", "walls.0.radius"),
            ("material_pairs=[{materials=[\"glass\",\"glas\"]}]", "material_pairs.0.materials.1"),
            ("material_pairs=[{materials=[\"glass\",\"glass\"], friction=-0.1}]", "material_pairs.0.friction"),
            ("particles.0.count=0", "particles.0.count"),
            ("particles.0.diameter={distribution=\"uniform\", min=0.002}", "particles.0.diameter.max"),
            ("particles.0.diameter={distribution=\"uniform\", min=0.003, max=0.002}", "particles.0.diameter.max"),
            ("particles.0.diameter={distribution=\"normal\", mean=0.003, std=0.001, min=0.004}", "particles.0.diameter.min"),
            ("particles.0.diameter={distribution=\"normal\", mean=0.003, std=0.001, values=[1]}", "particles.0.diameter.values"),
            ("particles.0.diameter={distribution=\"discrete\", values=[0.001, 0.002], weights=[1]}", "particles.0.diameter.weights"),
            ("particles.0.diameter={distribution=\"discrete\", values=[0.001], weights=[0]}", "particles.0.diameter.weights"),
            ("particles.0.diameter={distribution=\"discrete\", values=[0.001, -1], weights=[1, 1]}", "particles.0.diameter.values.1"),
            ("particles.0.region={min=[0,0,0], max=[0.1,0.1,0.2]}", "particles.0.region.max"),
            ("particles.0.file=\"p.csv\"", "particles.0.file"),
            ("contact.rolling_damping=1.5", "contact.rolling_damping"),
            ("contact.stiffness=0", "contact.stiffness"),
            ("dem.auto_fraction=0.3", "dem.auto_fraction"),
            ("dem.time_step=-1e-6", "dem.time_step"),
            ("dem.skin=0", "dem.skin"),
            ("output.interval=0", "output.interval"),
            ("output.checkpoint_interval=-1", "output.checkpoint_interval"),
        ];
        for (set, key) in cases {
            assert_eq!(key_of(load(&[set]).unwrap_err()), key, "--set {set}");
        }
    }

    #[test]
    fn valid_variants_pass() {
        for set in [
            "particles.0.diameter={distribution=\"normal\", mean=0.003, std=0.0}",
            "particles.0.diameter={distribution=\"discrete\", values=[0.001, 0.002], weights=[0, 1]}",
            "domain.faces={x_min=\"periodic\", x_max=\"periodic\"}",
            "contact.rolling=\"epsd\"",
            "dem.time_step=1e-6",
        ] {
            load(&[set]).unwrap_or_else(|e| panic!("--set {set}: {e}"));
        }
    }

    #[test]
    fn numbers_print_readably() {
        assert_eq!(number(0.3), "0.3");
        assert_eq!(number(1e7), "1e7");
        assert_eq!(number(-2e-6), "-2e-6");
        assert_eq!(number(0.0), "0");
        assert_eq!(vector([0.0, 0.0, -9.81]), "[0, 0, -9.81]");
    }
}
