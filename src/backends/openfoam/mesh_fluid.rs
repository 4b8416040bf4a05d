//! An existing OpenFOAM case with its own mesh as the fluid side (`fluid.openfoam_case` with
//! `--fluid openfoam`): [`prepare_case`] copies the case into the run directory, writes the
//! dictionaries fluidizeFoam reads (controlDict, fvSchemes, fvSolution, transportProperties,
//! from the scene), adds the coupling fields it needs (eps, ksl, Us, source) when the case has
//! none, and runs blockMesh when the case has no constant/polyMesh; [`MeshFluid`] runs
//! fluidizeFoam on that mesh as a [`FluidSide`] whose cells are the mesh's
//! ([`FluidCells::Mesh`]: centres and volumes OpenFOAM sends at the start).
//!
//! Each coupling step OpenFOAM locates every particle centre ([`FluidSide::locate`]: a
//! locate-only exchange, fluidizeShm.H: dt = 0, POINTS -> POINT_CELLS); the engine's coupler
//! does the rest on the mesh's cells, as on the box grid (the centre void fraction, the drag
//! from the particle's cell, the exchange per cell volume). Only the models that need no
//! structured grid are allowed on such a mesh (the scene's checks refuse the others).

use super::case::{control_dict, fv_schemes, fv_solution, header, transport_properties};
use super::fluid::{find_program, run_utility, SolverProcess};
use super::shm::{Array, Segment};
use super::{OpenFoamError, OpenFoamOptions};
use crate::fluid::spec::FluidSpec;
use crate::fluid::{FluidCells, FluidError, FluidExchange, FluidSide, FluidStepReport, MeshCells};
use crate::grid::CellIndex;
use crate::vec3::Vec3;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The coupling fields fluidizeFoam reads besides U and p: name, class, dimensions, value.
const COUPLING_FIELDS: [(&str, &str, &str, &str); 4] = [
    ("eps", "volScalarField", "[0 0 0 0 0 0 0]", "1"),
    ("ksl", "volScalarField", "[0 0 -1 0 0 0 0]", "0"),
    ("Us", "volVectorField", "[0 1 -1 0 0 0 0]", "(0 0 0)"),
    ("source", "volVectorField", "[0 1 -2 0 0 0 0]", "(0 0 0)"),
];

/// Files of the case fluidize writes itself (from the scene), replacing the case's own.
pub const WRITTEN_FILES: [&str; 4] = [
    "system/controlDict",
    "system/fvSchemes",
    "system/fvSolution",
    "constant/transportProperties",
];

fn copy_dir(from: &Path, to: &Path) -> Result<(), OpenFoamError> {
    std::fs::create_dir_all(to).map_err(|e| OpenFoamError::io(to, e))?;
    for entry in std::fs::read_dir(from).map_err(|e| OpenFoamError::io(from, e))? {
        let entry = entry.map_err(|e| OpenFoamError::io(from, e))?;
        let src = entry.path();
        let dst = to.join(entry.file_name());
        let kind = entry.file_type().map_err(|e| OpenFoamError::io(&src, e))?;
        if kind.is_dir() {
            copy_dir(&src, &dst)?;
        } else {
            std::fs::copy(&src, &dst).map_err(|e| OpenFoamError::io(&src, e))?;
        }
    }
    Ok(())
}

/// The number of cells of the mesh in `case`, from the `note` of constant/polyMesh/owner
/// ("nPoints:... nCells:N ...", written by every OpenFOAM mesh generator).
pub fn mesh_cells(case: &Path) -> Result<usize, OpenFoamError> {
    let owner = case.join("constant/polyMesh/owner");
    let text = std::fs::read(&owner).map_err(|e| OpenFoamError::io(&owner, e))?;
    let head = String::from_utf8_lossy(&text[..text.len().min(4096)]).into_owned();
    head.split("nCells:")
        .nth(1)
        .and_then(|rest| {
            rest.trim_start()
                .split(|c: char| !c.is_ascii_digit())
                .next()
                .and_then(|n| n.parse().ok())
        })
        .ok_or_else(|| {
            OpenFoamError::Unsupported(format!(
                "{}: no `nCells:` in its header note; cannot size the exchange (write the mesh in ascii with a current OpenFOAM utility)",
                owner.display()
            ))
        })
}

/// Copies the case `source` into `dest`, writes fluidize's dictionaries for a run of `steps`
/// steps of `dt`, adds the missing coupling fields, meshes it with blockMesh when it has no
/// mesh, and returns its number of cells.
pub fn prepare_case(
    config: &FluidSpec,
    source: &Path,
    dt: f64,
    steps: u64,
    dest: &Path,
) -> Result<usize, OpenFoamError> {
    if dest.exists() {
        std::fs::remove_dir_all(dest).map_err(|e| OpenFoamError::io(dest, e))?;
    }
    copy_dir(source, dest)?;
    for (name, text) in WRITTEN_FILES.iter().zip([
        control_dict(dt, steps),
        fv_schemes(config.convection),
        fv_solution(config),
        transport_properties(config),
    ]) {
        let path = dest.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| OpenFoamError::io(parent, e))?;
        }
        std::fs::write(&path, text).map_err(|e| OpenFoamError::io(&path, e))?;
    }
    for field in ["U", "p"] {
        let path = dest.join("0").join(field);
        if !path.is_file() {
            return Err(OpenFoamError::Unsupported(format!(
                "the case {} has no 0/{field}: fluidizeFoam needs U and p with the boundary conditions of the case's patches",
                source.display()
            )));
        }
    }
    for (name, class, dims, value) in COUPLING_FIELDS {
        let path = dest.join("0").join(name);
        if path.exists() {
            continue;
        }
        // zeroGradient on every patch, constraint patches (empty, cyclic, ...) by their type.
        let text = format!(
            "{}dimensions {dims};\ninternalField uniform {value};\nboundaryField\n{{\n    \".*\" {{ type zeroGradient; }}\n    #includeEtc \"caseDicts/setConstraintTypes\"\n}}\n",
            header(class, "0", name)
        );
        std::fs::write(&path, text).map_err(|e| OpenFoamError::io(&path, e))?;
    }
    if !dest.join("constant/polyMesh/owner").is_file() {
        run_utility("blockMesh", dest, &[])?;
    }
    mesh_cells(dest)
}

/// fluidizeFoam on an OpenFOAM case's own mesh, stepped through the segment.
pub struct MeshFluid {
    process: SolverProcess,
    case_dir: PathBuf,
    capacity: usize,
    /// The mesh's cell centres and volumes, as OpenFOAM sent them.
    mesh: MeshCells,
    velocity: Vec<Vec3>,
    pressure: Vec<f64>,
    pressure_gradient: Vec<Vec3>,
    cells_of: Vec<Option<CellIndex>>,
    time: f64,
    /// Seconds: OpenFOAM's steps, its locating, the copies into and out of the segment.
    seconds: [f64; 3],
}

/// Names of [`MeshFluid::timing`]'s stages.
pub const MESH_STAGES: [&str; 3] = ["fluid_openfoam", "locate_openfoam", "fluid_exchange"];

fn to_vec3(flat: &[f64]) -> Vec<Vec3> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

impl MeshFluid {
    /// Prepares the case `source` in `RUN_DIR/openfoam` and starts fluidizeFoam on it, with
    /// room to locate up to `particles` points per exchange.
    pub fn start(
        config: &FluidSpec,
        source: &Path,
        dt: f64,
        steps: u64,
        particles: usize,
        opts: &OpenFoamOptions,
    ) -> Result<MeshFluid, OpenFoamError> {
        let solver = find_program("fluidizeFoam")?;
        // Absolute: the solver runs in the case and gets it as `-case` too.
        let case_dir = opts.run_dir.join("openfoam");
        let case_dir =
            std::path::absolute(&case_dir).map_err(|e| OpenFoamError::io(&case_dir, e))?;
        let cells = prepare_case(config, source, dt, steps, &case_dir)?;
        let capacity = particles.max(1);
        let segment = match &opts.segment_dir {
            Some(d) => Segment::create(d, cells, capacity)?,
            None => Segment::create(&super::shm::default_dir(&opts.run_dir), cells, capacity)
                .or_else(|_| Segment::create(&opts.run_dir, cells, capacity))?,
        };
        let args: Vec<OsString> = vec!["-case".into(), case_dir.clone().into_os_string()];
        let log = case_dir.join("log.fluidizeFoam");
        let mut process = SolverProcess::start(&solver, &args, &case_dir, &log, segment)?;
        process.segment_mut().set_points_used(0)?;
        let seg = process.segment();
        let centres = to_vec3(seg.f64s(Array::CellCentres));
        let volumes = seg.f64s(Array::CellVolumes).to_vec();
        if let Some((c, v)) = volumes
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            return Err(OpenFoamError::MeshMismatch(format!(
                "cell {c} of {} has the volume {v:e} m^3",
                case_dir.display()
            )));
        }
        Ok(MeshFluid {
            process,
            case_dir,
            capacity,
            mesh: MeshCells { centres, volumes },
            velocity: vec![config.initial_velocity; cells],
            pressure: vec![0.0; cells],
            pressure_gradient: vec![[0.0; 3]; cells],
            cells_of: Vec::new(),
            time: 0.0,
            seconds: [0.0; 3],
        })
    }

    /// The cell of each point (None outside every cell), located by OpenFOAM.
    fn locate_points(&mut self, points: &[Vec3]) -> Result<(), OpenFoamError> {
        if points.len() > self.capacity {
            return Err(OpenFoamError::Unsupported(format!(
                "{} particles to locate, the exchange holds {} (the particles at the start); particles inserted during a run are not supported on an OpenFOAM case's own mesh in this version",
                points.len(),
                self.capacity
            )));
        }
        let t0 = Instant::now();
        let seg = self.process.segment_mut();
        seg.check()?;
        seg.set_points(points)?;
        seg.set_time(self.time, 0.0);
        let t1 = Instant::now();
        self.process.step(self.time)?;
        let t2 = Instant::now();
        self.cells_of.clear();
        self.cells_of.extend(
            self.process.segment().point_cells()[..points.len()]
                .iter()
                .map(|&c| (c >= 0).then_some(CellIndex(c as u32))),
        );
        self.seconds[1] += (t2 - t1).as_secs_f64();
        self.seconds[2] += (t1 - t0).as_secs_f64() + t2.elapsed().as_secs_f64();
        Ok(())
    }

    /// One fluid step of `dt` with the coupling fields per cell.
    fn step(&mut self, dt: f64, f: &FluidExchange) -> Result<FluidStepReport, OpenFoamError> {
        let t0 = Instant::now();
        let t_new = self.time + dt;
        {
            let seg = self.process.segment_mut();
            seg.check()?;
            seg.f64s_mut(Array::VoidFraction)
                .copy_from_slice(f.void_fraction);
            seg.f64s_mut(Array::VoidFractionOld)
                .copy_from_slice(f.void_fraction_old);
            seg.f64s_mut(Array::Ksl).copy_from_slice(f.ksl);
            for (which, field) in [
                (Array::ParticleVelocity, f.particle_velocity),
                (Array::ExplicitSource, f.explicit_source),
            ] {
                for (dst, v) in seg.f64s_mut(which).chunks_exact_mut(3).zip(field) {
                    dst.copy_from_slice(v);
                }
            }
            // The case's own patches keep their conditions: no box-face inlets.
            seg.f64s_mut(Array::InletVelocity).fill(0.0);
            seg.set_points_used(0)?;
            seg.set_time(t_new, dt);
        }
        let t1 = Instant::now();
        self.process.step(t_new)?;
        let t2 = Instant::now();
        let seg = self.process.segment();
        self.velocity = to_vec3(seg.f64s(Array::Velocity));
        self.pressure.copy_from_slice(seg.f64s(Array::Pressure));
        self.pressure_gradient = to_vec3(seg.f64s(Array::PressureGradient));
        let report = super::fluid::solver_report(seg.f64s(Array::SolverStats));
        self.time = t_new;
        self.seconds[0] += (t2 - t1).as_secs_f64();
        self.seconds[2] += (t1 - t0).as_secs_f64() + t2.elapsed().as_secs_f64();
        if let Some(c) = self
            .velocity
            .iter()
            .position(|u| !u.iter().all(|x| x.is_finite()))
        {
            return Err(OpenFoamError::Unsupported(format!(
                "non-finite velocity in OpenFOAM cell {c} at ({:.4e}, {:.4e}, {:.4e}) m, t = {:.6e} s (CFL {:.3}); lower fluid.time_step or fluid.cfl",
                self.mesh.centres[c][0], self.mesh.centres[c][1], self.mesh.centres[c][2], self.time, report.max_cfl
            )));
        }
        Ok(report)
    }

    /// The case folder fluidizeFoam runs in (its fields are written there at the end).
    pub fn case_dir(&self) -> &Path {
        &self.case_dir
    }
}

/// An OpenFOAM error as the fluid side's.
fn fluid_error(e: OpenFoamError) -> FluidError {
    FluidError::External {
        side: "openfoam",
        message: e.to_string(),
    }
}

impl FluidSide for MeshFluid {
    fn cells(&self) -> FluidCells<'_> {
        FluidCells::Mesh(&self.mesh)
    }
    fn locate(&mut self, points: &[Vec3]) -> Result<&[Option<CellIndex>], FluidError> {
        self.locate_points(points).map_err(fluid_error)?;
        Ok(&self.cells_of)
    }
    fn advance(
        &mut self,
        dt: f64,
        exchange: &FluidExchange,
    ) -> Result<FluidStepReport, FluidError> {
        self.step(dt, exchange).map_err(fluid_error)
    }
    fn velocity(&self) -> &[Vec3] {
        &self.velocity
    }
    fn pressure(&self) -> &[f64] {
        &self.pressure
    }
    fn pressure_gradient(&self) -> &[Vec3] {
        &self.pressure_gradient
    }
    /// No cell of a case's own mesh is solid: its walls are patches.
    fn solid(&self) -> &[bool] {
        &[]
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn timing(&self) -> Vec<(&'static str, f64)> {
        MESH_STAGES.iter().copied().zip(self.seconds).collect()
    }
    /// No box faces on a case's own mesh.
    fn boundary_flow_rate(&self, _axis: usize, _side: usize) -> f64 {
        f64::NAN
    }
    /// Stops the solver cleanly (it writes its last fields into the case).
    fn finish(&mut self) -> Result<(), FluidError> {
        self.process.stop().map(|_| ()).map_err(fluid_error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prepare_case_keeps_an_existing_mesh_and_fields_and_adds_the_missing_ones() {
        use crate::grid::Grid;
        let src = tempfile::tempdir().unwrap();
        let case = src.path();
        std::fs::create_dir_all(case.join("constant/polyMesh")).unwrap();
        std::fs::create_dir_all(case.join("0")).unwrap();
        std::fs::write(
            case.join("constant/polyMesh/owner"),
            "FoamFile\n{\n    note \"nPoints:16  nCells:7  nFaces:30  nInternalFaces:6\";\n}\n",
        )
        .unwrap();
        for f in ["U", "p", "eps"] {
            std::fs::write(case.join("0").join(f), format!("// the case's own {f}\n")).unwrap();
        }
        std::fs::write(case.join("system_note"), "kept").unwrap();
        let config = FluidSpec::new(
            Grid::new([0.0; 3], [1.0; 3], [1, 1, 7], [false; 3]),
            10.0,
            1e-4,
        );
        let out = tempfile::tempdir().unwrap();
        let dest = out.path().join("openfoam");
        // No blockMesh is needed (the mesh exists), so this runs without OpenFOAM.
        assert_eq!(prepare_case(&config, case, 1e-3, 5, &dest).unwrap(), 7);
        assert_eq!(
            std::fs::read_to_string(dest.join("0/eps")).unwrap(),
            "// the case's own eps\n"
        );
        assert!(std::fs::read_to_string(dest.join("0/U"))
            .unwrap()
            .contains("own U"));
        for f in ["ksl", "Us", "source"] {
            let text = std::fs::read_to_string(dest.join("0").join(f)).unwrap();
            assert!(text.contains("zeroGradient") && text.contains(&format!("object {f};")));
        }
        for f in WRITTEN_FILES {
            assert!(dest.join(f).is_file(), "{f}");
        }
        let control = std::fs::read_to_string(dest.join("system/controlDict")).unwrap();
        assert!(control.contains("fluidizeFoam"), "{control}");
        assert!(dest.join("system_note").is_file());
        // A case without 0/p is refused, naming it.
        std::fs::remove_file(case.join("0/p")).unwrap();
        let e = prepare_case(&config, case, 1e-3, 5, &dest)
            .unwrap_err()
            .to_string();
        assert!(e.contains("0/p"), "{e}");
    }

    #[test]
    fn mesh_cells_reads_the_owner_note() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = dir.path().join("constant/polyMesh");
        std::fs::create_dir_all(&mesh).unwrap();
        std::fs::write(
            mesh.join("owner"),
            "FoamFile\n{\n    note \"nPoints:5061  nCells:4480  nFaces:13984  nInternalFaces:12896\";\n}\n",
        )
        .unwrap();
        assert_eq!(mesh_cells(dir.path()).unwrap(), 4480);
        std::fs::write(mesh.join("owner"), "FoamFile\n{\n}\n").unwrap();
        let e = mesh_cells(dir.path()).unwrap_err().to_string();
        assert!(e.contains("nCells"), "{e}");
    }
}
