//! `fluidize export openfoam CASE DIR`: the OpenFOAM case of a scene's fluid for our solver
//! `fluidizeFoam` (adapters/openfoam): blockMeshDict (one hex block over the domain, cells in
//! fluidize's order, x fastest), controlDict, fvSchemes, fvSolution, transportProperties and
//! the 0/ fields (U, p, eps, ksl, Us, source), with one patch per box face named as in the
//! scene (`x_min` ... `z_max`).
//!
//! Boundaries: velocity inlet -> U fixedValue (the superficial velocity; coupled, the solver
//! sets it to superficial / eps each step), p fixedFluxPressure; pressure outlet -> p
//! fixedValue (kinematic, p / rho), U zeroGradient; no-slip and slip walls -> noSlip / slip,
//! p fixedFluxPressure; periodic -> cyclic (empty when the axis has a single cell: the same
//! physics, no cell coupled to itself). Schemes as the native solver: backward Euler,
//! upwind convection, central (linear) diffusion and gradients. Fields are written in ASCII
//! at 17 significant digits, so every double reads back exactly (a restart starts from them).

use super::OpenFoamError;
use crate::fluid::boundary::Boundary;
use crate::fluid::spec::{Convection, FluidSpec, Formulation};
use std::fmt::Write as _;
use std::path::Path;

/// Names of the six box faces, in fluidize's order (x_min, x_max, y_min, ...).
pub const FACE_NAMES: [&str; 6] = ["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];

/// blockMesh's vertex numbers of each box face, outward normals (right-hand rule).
const FACE_VERTICES: [[usize; 4]; 6] = [
    [0, 4, 7, 3],
    [2, 6, 5, 1],
    [1, 5, 4, 0],
    [3, 7, 6, 2],
    [0, 3, 2, 1],
    [4, 5, 6, 7],
];

/// Absolute tolerance of the final pressure solve (kinematic pressure residual, OpenFOAM's
/// normalised measure); the correctors before the last stop at a relative drop of
/// [`PRESSURE_RELATIVE_TOLERANCE`], as the native solver's `pressure_relative_tolerance`.
pub const PRESSURE_TOLERANCE: f64 = 1e-10;
pub const PRESSURE_RELATIVE_TOLERANCE: f64 = 0.01;
/// Tolerance of the momentum predictor (symmetric Gauss-Seidel).
pub const MOMENTUM_TOLERANCE: f64 = 1e-12;

/// What a face is in the OpenFOAM case.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FaceKind {
    Inlet([f64; 3]),
    Outlet(f64),
    NoSlip,
    Slip,
    Cyclic,
    Empty,
}

fn face_kinds(config: &FluidSpec) -> [FaceKind; 6] {
    std::array::from_fn(|f| {
        let (axis, side) = (f / 2, f % 2);
        match &config.boundaries[axis][side] {
            Boundary::VelocityInlet { direction, speed } => {
                let s = speed.value(0.0);
                FaceKind::Inlet(direction.map(|d| d * s))
            }
            Boundary::PressureOutlet(p) => FaceKind::Outlet(*p),
            Boundary::NoSlip => FaceKind::NoSlip,
            Boundary::Slip => FaceKind::Slip,
            Boundary::Periodic if config.grid.cells[axis] == 1 => FaceKind::Empty,
            Boundary::Periodic => FaceKind::Cyclic,
        }
    })
}

/// Refuses what the OpenFOAM side cannot run in this version.
pub fn check_supported(config: &FluidSpec) -> Result<(), OpenFoamError> {
    if config.solid.iter().any(|&s| s) {
        return Err(OpenFoamError::Unsupported(
            "solid cells (fluid.solid) are not supported by the OpenFOAM fluid side in this version; run them with --fluid native".into(),
        ));
    }
    Ok(())
}

/// Writes the case into `dir` (created): a run of `steps` steps of `dt` s. Each file is
/// written atomically, so a solver (or a second export) never reads a half-written one.
pub fn write_case(
    config: &FluidSpec,
    dt: f64,
    steps: u64,
    dir: &Path,
) -> Result<(), OpenFoamError> {
    check_supported(config)?;
    let kinds = face_kinds(config);
    let files: Vec<(String, String)> = vec![
        (
            "system/blockMeshDict".into(),
            block_mesh_dict(config, &kinds),
        ),
        ("system/controlDict".into(), control_dict(dt, steps)),
        ("system/fvSchemes".into(), fv_schemes(config.convection)),
        ("system/fvSolution".into(), fv_solution(config)),
        (
            "constant/transportProperties".into(),
            transport_properties(config),
        ),
        ("0/U".into(), velocity_field(config, &kinds)),
        ("0/p".into(), pressure_field(config, &kinds)),
        (
            "0/eps".into(),
            passive_field("eps", "volScalarField", "[0 0 0 0 0 0 0]", "1", &kinds),
        ),
        (
            "0/ksl".into(),
            passive_field("ksl", "volScalarField", "[0 0 -1 0 0 0 0]", "0", &kinds),
        ),
        (
            "0/Us".into(),
            passive_field(
                "Us",
                "volVectorField",
                "[0 1 -1 0 0 0 0]",
                "(0 0 0)",
                &kinds,
            ),
        ),
        (
            "0/source".into(),
            passive_field(
                "source",
                "volVectorField",
                "[0 1 -2 0 0 0 0]",
                "(0 0 0)",
                &kinds,
            ),
        ),
    ];
    for (name, text) in files {
        let path = dir.join(&name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| OpenFoamError::io(parent, e))?;
        }
        crate::output::atomic::write_atomic_io(&path, |out| {
            std::io::Write::write_all(out, text.as_bytes())
        })
        .map_err(|e| OpenFoamError::io(&path, e))?;
    }
    Ok(())
}

pub(super) fn header(class: &str, location: &str, object: &str) -> String {
    format!(
        "/* written by fluidize (export openfoam) for adapters/openfoam/fluidizeFoam */\n\
         FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class {class};\n    location \"{location}\";\n    object {object};\n}}\n\n"
    )
}

fn num(x: f64) -> String {
    format!("{x:e}")
}

fn vector(v: [f64; 3]) -> String {
    format!("({} {} {})", num(v[0]), num(v[1]), num(v[2]))
}

fn block_mesh_dict(config: &FluidSpec, kinds: &[FaceKind; 6]) -> String {
    let g = &config.grid;
    let (lo, hi) = (g.min, g.max);
    let mut s = header("dictionary", "system", "blockMeshDict");
    s.push_str("scale 1;\n\nvertices\n(\n");
    for k in 0..2 {
        for (x, y) in [
            (lo[0], lo[1]),
            (hi[0], lo[1]),
            (hi[0], hi[1]),
            (lo[0], hi[1]),
        ] {
            let z = if k == 0 { lo[2] } else { hi[2] };
            let _ = writeln!(s, "    {}", vector([x, y, z]));
        }
    }
    let _ = write!(
        s,
        ");\n\nblocks\n(\n    hex (0 1 2 3 4 5 6 7) ({} {} {}) simpleGrading (1 1 1)\n);\n\nedges ();\n\nboundary\n(\n",
        g.cells[0], g.cells[1], g.cells[2]
    );
    for (f, kind) in kinds.iter().enumerate() {
        let v = FACE_VERTICES[f];
        let (ty, extra) = match kind {
            FaceKind::Inlet(_) | FaceKind::Outlet(_) => ("patch", String::new()),
            FaceKind::NoSlip | FaceKind::Slip => ("wall", String::new()),
            FaceKind::Cyclic => (
                "cyclic",
                format!("        neighbourPatch {};\n", FACE_NAMES[f ^ 1]),
            ),
            FaceKind::Empty => ("empty", String::new()),
        };
        let _ = write!(
            s,
            "    {}\n    {{\n        type {ty};\n{extra}        faces (({} {} {} {}));\n    }}\n",
            FACE_NAMES[f], v[0], v[1], v[2], v[3]
        );
    }
    s.push_str(");\n\nmergePatchPairs ();\n");
    s
}

pub(super) fn control_dict(dt: f64, steps: u64) -> String {
    let mut s = header("dictionary", "system", "controlDict");
    let _ = write!(
        s,
        "application fluidizeFoam;\nstartFrom startTime;\nstartTime 0;\nstopAt endTime;\n\
         endTime {};\ndeltaT {};\nwriteControl timeStep;\nwriteInterval {};\npurgeWrite 0;\n\
         writeFormat ascii;\nwritePrecision 17;\nwriteCompression off;\ntimeFormat general;\n\
         timePrecision 12;\nrunTimeModifiable false;\n",
        num(dt * steps as f64),
        num(dt),
        steps.max(1)
    );
    s
}

/// The schemes: Euler in time, linear gradients and Laplacians, and the momentum's
/// convection as the scene asks: `upwind`, or `vanLeerV` (OpenFOAM's van Leer TVD limiter
/// for vectors) for `van_leer`.
pub(super) fn fv_schemes(convection: Convection) -> String {
    let div = match convection {
        Convection::Upwind => "upwind",
        Convection::VanLeer => "vanLeerV",
    };
    let mut s = header("dictionary", "system", "fvSchemes");
    s.push_str(&format!(
        "ddtSchemes {{ default Euler; }}\n\
         gradSchemes {{ default Gauss linear; }}\n\
         divSchemes {{ default none; div(phi,U) Gauss {div}; }}\n\
         laplacianSchemes {{ default Gauss linear corrected; }}\n\
         interpolationSchemes {{ default linear; }}\n\
         snGradSchemes {{ default corrected; }}\n"
    ));
    s
}

pub(super) fn fv_solution(config: &FluidSpec) -> String {
    let mut s = header("dictionary", "system", "fvSolution");
    let _ = write!(
        s,
        "solvers\n{{\n    p {{ solver PCG; preconditioner DIC; tolerance {t}; relTol {r}; maxIter {m}; }}\n\
         \x20   pFinal {{ $p; relTol 0; }}\n\
         \x20   U {{ solver smoothSolver; smoother symGaussSeidel; tolerance {mt}; relTol 0; maxIter 1000; }}\n}}\n\n\
         PISO\n{{\n    nCorrectors {c};\n    nNonOrthogonalCorrectors 0;\n    pRefCell 0;\n    pRefValue 0;\n}}\n",
        t = num(PRESSURE_TOLERANCE),
        r = num(PRESSURE_RELATIVE_TOLERANCE),
        m = config.pressure_max_iterations,
        mt = num(MOMENTUM_TOLERANCE),
        c = config.piso_correctors,
    );
    s
}

pub(super) fn transport_properties(config: &FluidSpec) -> String {
    let mut s = header("dictionary", "constant", "transportProperties");
    let formulation = match config.formulation {
        Formulation::A => "A",
        Formulation::B => "B",
    };
    let _ = write!(
        s,
        "nu [0 2 -1 0 0 0 0] {};\nrho {};\ng [0 1 -2 0 0 0 0] {};\nformulation {formulation};\n",
        num(config.viscosity / config.density),
        num(config.density),
        vector(config.gravity)
    );
    s
}

fn field(name: &str, class: &str, dims: &str, internal: &str, patches: &[String]) -> String {
    let mut s = header(class, "0", name);
    let _ = write!(
        s,
        "dimensions {dims};\n\ninternalField uniform {internal};\n\nboundaryField\n{{\n"
    );
    for (f, body) in patches.iter().enumerate() {
        let _ = writeln!(s, "    {} {{ {body} }}", FACE_NAMES[f]);
    }
    s.push_str("}\n");
    s
}

fn constraint(kind: &FaceKind) -> Option<String> {
    match kind {
        FaceKind::Cyclic => Some("type cyclic;".into()),
        FaceKind::Empty => Some("type empty;".into()),
        _ => None,
    }
}

fn velocity_field(config: &FluidSpec, kinds: &[FaceKind; 6]) -> String {
    let patches: Vec<String> = kinds
        .iter()
        .map(|k| {
            constraint(k).unwrap_or_else(|| match k {
                FaceKind::Inlet(v) => format!("type fixedValue; value uniform {};", vector(*v)),
                FaceKind::Outlet(_) => "type zeroGradient;".into(),
                FaceKind::NoSlip => "type noSlip;".into(),
                _ => "type slip;".into(),
            })
        })
        .collect();
    field(
        "U",
        "volVectorField",
        "[0 1 -1 0 0 0 0]",
        &vector(config.initial_velocity),
        &patches,
    )
}

fn pressure_field(config: &FluidSpec, kinds: &[FaceKind; 6]) -> String {
    let patches: Vec<String> = kinds
        .iter()
        .map(|k| {
            constraint(k).unwrap_or_else(|| match k {
                FaceKind::Outlet(p) => format!(
                    "type fixedValue; value uniform {};",
                    num(p / config.density)
                ),
                _ => "type fixedFluxPressure; gradient uniform 0; value uniform 0;".into(),
            })
        })
        .collect();
    field("p", "volScalarField", "[0 2 -2 0 0 0 0]", "0", &patches)
}

fn passive_field(
    name: &str,
    class: &str,
    dims: &str,
    internal: &str,
    kinds: &[FaceKind; 6],
) -> String {
    let patches: Vec<String> = kinds
        .iter()
        .map(|k| constraint(k).unwrap_or_else(|| "type zeroGradient;".into()))
        .collect();
    field(name, class, dims, internal, &patches)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    fn config(cells: [usize; 3], periodic: [bool; 3]) -> FluidSpec {
        let grid = Grid::new([0.0; 3], [1.0, 2.0, 3.0], cells, periodic);
        FluidSpec::new(grid, 2.0, 1e-3)
    }

    #[test]
    fn faces_map_to_patches_cyclic_empty_inlet_outlet() {
        let mut c = config([4, 3, 1], [true, false, true]);
        c.boundaries[1] = [
            Boundary::inlet([0.0, 0.5, 0.0]),
            Boundary::PressureOutlet(3.0),
        ];
        let kinds = face_kinds(&c);
        assert_eq!(kinds[0], FaceKind::Cyclic);
        assert_eq!(kinds[2], FaceKind::Inlet([0.0, 0.5, 0.0]));
        assert_eq!(kinds[3], FaceKind::Outlet(3.0));
        // One periodic cell: empty, not a cell coupled to itself.
        assert_eq!(kinds[4], FaceKind::Empty);
        let bm = block_mesh_dict(&c, &kinds);
        assert!(bm.contains("(4 3 1) simpleGrading"), "{bm}");
        assert!(
            bm.contains("x_min\n    {\n        type cyclic;\n        neighbourPatch x_max;"),
            "{bm}"
        );
        let p = pressure_field(&c, &kinds);
        // Kinematic outlet pressure: 3 Pa / 2 kg/m^3.
        assert!(
            p.contains("y_max { type fixedValue; value uniform 1.5e0; }"),
            "{p}"
        );
        let t = transport_properties(&c);
        assert!(t.contains("nu [0 2 -1 0 0 0 0] 5e-4;"), "{t}");
    }

    #[test]
    fn solid_cells_are_refused() {
        let mut c = config([2, 2, 2], [false; 3]);
        c.solid = vec![false; 8];
        assert!(check_supported(&c).is_ok());
        c.solid[3] = true;
        let e = check_supported(&c).unwrap_err().to_string();
        assert!(
            e.contains("solid cells (fluid.solid) are not supported"),
            "{e}"
        );
    }

    #[test]
    fn case_files_are_replaced_atomically_not_rewritten_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let c = config([2, 2, 2], [false; 3]);
        write_case(&c, 1e-3, 10, dir.path()).unwrap();
        // A solver's hard link to the old 0/U: replaced by a rename, it keeps the old
        // complete file (written in place, it would see the new or a half-written one).
        let u = dir.path().join("0/U");
        std::fs::write(&u, "old\n").unwrap();
        let reader = dir.path().join("reader");
        std::fs::hard_link(&u, &reader).unwrap();
        write_case(&c, 1e-3, 10, dir.path()).unwrap();
        assert_eq!(std::fs::read_to_string(&reader).unwrap(), "old\n");
        assert!(std::fs::read_to_string(&u)
            .unwrap()
            .contains("volVectorField"));
        for sub in ["0", "system", "constant"] {
            for e in std::fs::read_dir(dir.path().join(sub)).unwrap() {
                let name = e.unwrap().file_name().into_string().unwrap();
                assert!(
                    !name.ends_with(".tmp"),
                    "temporary {sub}/{name} left behind"
                );
            }
        }
    }
}
