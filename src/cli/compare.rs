//! `fluidize compare CASE --particles A,B --fluid A,B`: both pairs of sides checked before
//! any run, the two runs, the table on stdout and `DIR/compare.json`.

use crate::case;
use crate::cli::error::CliError;
use crate::compare;
use crate::engine::{FluidBackend, ParticleBackend};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct CompareArgs {
    case: PathBuf,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The two particle sides, e.g. native,liggghts.
    #[arg(long, value_delimiter = ',', default_value = "native,native")]
    particles: Vec<String>,
    /// The two fluid sides, e.g. native,native.
    #[arg(long, value_delimiter = ',', default_value = "native,native")]
    fluid: Vec<String>,
    /// Output directory (default out/<scene name>/compare); each run in DIR/<side>.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// The two values of a `--particles` or `--fluid` list.
fn pair(values: &[String], flag: &str) -> Result<[String; 2], String> {
    match values {
        [a, b] => Ok([a.clone(), b.clone()]),
        _ => Err(format!(
            "{flag} takes two sides separated by a comma (e.g. {flag} native,liggghts), got `{}`",
            values.join(",")
        )),
    }
}

/// Runs the comparison, prints the table and writes compare.json (its path on stderr).
pub fn compare(args: CompareArgs) -> Result<(), CliError> {
    let usage = |message| CliError::CompareUsage {
        case: args.case.clone(),
        message,
    };
    let particles = pair(&args.particles, "--particles").map_err(usage)?;
    let fluid = pair(&args.fluid, "--fluid").map_err(usage)?;
    let side = |flag| move |message| CliError::Side { flag, message };
    let fluid: [FluidBackend; 2] = [
        fluid[0].parse().map_err(side("--fluid"))?,
        fluid[1].parse().map_err(side("--fluid"))?,
    ];
    let (_, plan) = case::load(&args.case, &args.set)?;
    let particles = [
        particles[0]
            .parse::<ParticleBackend>()
            .map_err(side("--particles"))?,
        particles[1]
            .parse::<ParticleBackend>()
            .map_err(side("--particles"))?,
    ];
    let dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(&plan.name).join("compare"));
    crate::cli::out_dir::prepare("--out", &dir)?;
    let failed = |source| CliError::Compare {
        case: args.case.clone(),
        source: Box::new(source),
    };
    let comparison = compare::run(&plan, fluid, particles, &dir, args.quiet).map_err(failed)?;
    print!("{}", compare::table(&comparison));
    let path = compare::write(&comparison, &dir).map_err(failed)?;
    if !args.quiet {
        eprintln!("{}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_side_is_bad_usage() {
        let err = pair(&["native".into()], "--particles").unwrap_err();
        assert!(err.contains("--particles takes two sides"), "{err}");
    }
}
