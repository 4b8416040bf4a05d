//! `[fluid]` and `[coupling]`: the fluid's properties, grid, time step, boundaries (periodic
//! exactly where the domain is) and solid regions; the coupling models' parameters; and
//! `fluid.openfoam_case`, an OpenFOAM case whose own mesh is the fluid, with the models
//! that need no structured grid.

use crate::scene::fluid::{
    BoundarySpec, CouplingSpec, DragVoidFraction, InterpolationMethod, SolidRegion,
    TimeFunctionSpec, VoidFractionModel,
};
use crate::scene::names::FluidForceName;
use crate::scene::validate::checker::{number, quoted, Check, Checker, Rule, AXES};
use crate::scene::{AutoOr, FaceKind, Scene};

/// `[fluid]`: properties, grid, time step, boundaries, solid regions.
pub fn fluid_section(c: &Checker, scene: &Scene) -> Check {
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
    // Checked: [2^32, 2^32, 1] wraps to 0 cells in u64.
    let total = f
        .cells
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n as u64));
    if total.is_none_or(|t| t > 50_000_000) {
        let product = total
            .map(|t| t.to_string())
            .unwrap_or_else(|| number(f.cells.iter().map(|&n| n as f64).product::<f64>()));
        return Err(c.fail(
            "fluid.cells",
            format!("[{}, {}, {}]", f.cells[0], f.cells[1], f.cells[2]),
            format!("{product} cells is beyond what this machine can hold; at most 5e7"),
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
                // The face's inward direction: +axis on a min face, -axis on a max face.
                let inward = if side == 0 { velocity[a] } else { -velocity[a] };
                if inward < 0.0 {
                    return Err(c.fail(
                        &format!("{key}.velocity"),
                        format!("[{}, {}, {}]", number(velocity[0]), number(velocity[1]), number(velocity[2])),
                        format!(
                            "an inlet's velocity points into the domain: on {name} its {} component must be {} 0 (a flow out through this face is a pressure_outlet)",
                            ["x", "y", "z"][a],
                            if side == 0 { ">=" } else { "<=" }
                        ),
                    ));
                }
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
pub fn openfoam_case(c: &Checker, scene: &Scene) -> Check {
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
    if k.drag_void_fraction != DragVoidFraction::Cell {
        return Err(c.fail(
            "coupling.drag_void_fraction",
            quoted(k.drag_void_fraction.name()),
            "the neighbourhood kernel and the profile work on fluidize's box grid; with fluid.openfoam_case use \"cell\"",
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
pub fn coupling_section(c: &Checker, scene: &Scene) -> Check {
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
    c.optional(
        "coupling.neighbourhood_width",
        k.neighbourhood_width,
        Rule::Positive,
    )?;
    if k.drag_void_fraction == DragVoidFraction::Neighbourhood {
        let why = "the neighbourhood kernel normalises by its share inside the domain's box: it does not know the inside of a [[walls]] cylinder or plane, solid cells or a large body's volume";
        if !scene.walls.is_empty() {
            return Err(c.fail(
                "coupling.drag_void_fraction",
                quoted(k.drag_void_fraction.name()),
                format!(
                    "{why}; this scene has {} [[walls]]: use \"cell\"",
                    scene.walls.len()
                ),
            ));
        }
        if !scene.bodies.is_empty() {
            return Err(c.fail(
                "coupling.drag_void_fraction",
                quoted(k.drag_void_fraction.name()),
                format!("{why}; this scene has [[bodies]]: use \"cell\""),
            ));
        }
        if scene.fluid.as_ref().is_some_and(|f| !f.solid.is_empty()) {
            return Err(c.fail(
                "coupling.drag_void_fraction",
                quoted(k.drag_void_fraction.name()),
                format!("{why}; this scene has fluid.solid regions: use \"cell\""),
            ));
        }
    } else if k.drag_void_fraction == DragVoidFraction::Profile {
        profile_needs(c, scene, k)?;
    }
    if k.drag_void_fraction != DragVoidFraction::Neighbourhood && k.neighbourhood_width.is_some() {
        return Err(c.fail(
            "coupling.neighbourhood_width",
            number(k.neighbourhood_width.unwrap_or(f64::NAN)),
            "the half-width of the neighbourhood kernel is used only with coupling.drag_void_fraction = \"neighbourhood\"; remove it or set that",
        ));
    }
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

/// `coupling.drag_void_fraction = "profile"` resolves each cell's solid along gravity from
/// where its particles' volumes lie: it needs gravity, shares placed where the particles
/// are (`centre`, `divided`), no smoothing (which moves solid away from its particles) and
/// no [[bodies]] (spread by their own model).
fn profile_needs(c: &Checker, scene: &Scene, k: &CouplingSpec) -> Check {
    let value = quoted(k.drag_void_fraction.name());
    let why = "the profile resolves each cell's solid along gravity from where its particles' volumes lie";
    if scene.scene.gravity.iter().all(|g| *g == 0.0) {
        return Err(c.fail(
            "coupling.drag_void_fraction",
            value,
            format!("{why}: it needs scene.gravity, which is zero here; use \"cell\""),
        ));
    }
    if !matches!(
        k.void_fraction,
        VoidFractionModel::Centre | VoidFractionModel::Divided
    ) {
        return Err(c.fail(
            "coupling.void_fraction",
            quoted(k.void_fraction.name()),
            format!("{why}: with drag_void_fraction = \"profile\" use \"centre\" or \"divided\", which put each share where the particle is"),
        ));
    }
    if k.smoothing_length != 0.0 {
        return Err(c.fail(
            "coupling.smoothing_length",
            number(k.smoothing_length),
            format!("{why}, and smoothing moves the solid away from them: with drag_void_fraction = \"profile\" it must be 0"),
        ));
    }
    if !scene.bodies.is_empty() {
        return Err(c.fail(
            "coupling.drag_void_fraction",
            value,
            format!("{why}; this scene has [[bodies]], spread by their own model: use \"cell\""),
        ));
    }
    Ok(())
}
