//! A case: a scene file with its `--set` overrides, validated and planned in one call; the
//! particle side it runs on, by the name the command line gives; and the one-line account
//! of why something failed. Prints nothing: the caller reports.

use crate::plan::{Plan, PlanError};
use crate::scene::{self, Scene, SceneError};
use std::path::Path;

/// Why a case could not be loaded. Both layers' errors name the file, the key and the
/// value. Exit code 2.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The scene file: unreadable, not TOML, an unknown key, a value out of range.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The plan: a time step above the stable limit, nothing to simulate, a fluid setting
    /// that cannot run.
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// Reads, overrides, validates and plans the scene at `path`; `set` are `KEY=VALUE`
/// overrides as `--set` takes them.
pub fn load(path: &Path, set: &[String]) -> Result<(Scene, Plan), CaseError> {
    let scene = scene::load(path, set)?;
    let plan = Plan::new(&scene)?;
    Ok((scene, plan))
}

/// An error and its sources on one line, each once (a source whose text the line already
/// holds is left out).
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(inner) = src {
        let t = inner.to_string();
        if !s.contains(&t) {
            s.push_str(": ");
            s.push_str(&t);
        }
        src = inner.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{FluidBackend, ParticleBackend};

    #[test]
    fn side_names_parse_to_the_sides_that_bear_them() {
        for name in ["native", "openfoam"] {
            assert_eq!(name.parse::<FluidBackend>().unwrap().name(), name);
        }
        assert_eq!(
            "cfx".parse::<FluidBackend>().unwrap_err(),
            "`cfx`: valid fluid sides are native, openfoam"
        );
        for name in ["native", "liggghts", "liggghts-files"] {
            assert_eq!(name.parse::<ParticleBackend>().unwrap().name(), name);
        }
        assert_eq!(
            "lammps".parse::<ParticleBackend>().unwrap_err(),
            "`lammps`: valid particle sides are native, liggghts, liggghts-files"
        );
    }

    #[test]
    fn chain_gives_each_source_once() {
        #[derive(Debug, thiserror::Error)]
        #[error("outer: {0}")]
        struct Repeats(#[source] std::io::Error);
        #[derive(Debug, thiserror::Error)]
        #[error("outer")]
        struct Hides(#[source] std::io::Error);
        let io = || std::io::Error::other("disk full");
        assert_eq!(chain(&Repeats(io())), "outer: disk full");
        assert_eq!(chain(&Hides(io())), "outer: disk full");
    }
}
