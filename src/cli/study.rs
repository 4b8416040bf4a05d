//! `fluidize study CASE`: the accuracy-against-time study of a scene; its table on stdout.

use crate::cli::error::CliError;
use crate::study::{self, StudyOptions, StudyReport, CSV_FILE, SVG_FILE, VALUES_SVG_FILE};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// The scene file.
    case: PathBuf,
    /// KEY=V1,V2,...: a dotted scene key and its TOML values, coarse to fine (commas
    /// inside [], {} and strings do not split: --vary fluid.cells=[5,5,15],[5,5,30]).
    /// Repeat for a Cartesian product; replaces the case's [study] vary.
    #[arg(long, value_name = "KEY=V1,V2,...")]
    vary: Vec<String>,
    /// analytic (the case's [study] reference or reference_formula), finest (the run
    /// with the finest setting, by convention the last value of every --vary list), or
    /// FILE, the summary.json of another run. Default: analytic when the case declares
    /// one for the metric, else finest.
    #[arg(long, value_name = "analytic|finest|FILE")]
    reference: Option<String>,
    /// The metric whose error is studied (one the case reports). Default: the case's
    /// [study] metric, or its reference's.
    #[arg(long, value_name = "NAME")]
    metric: Option<String>,
    /// Name the cheapest setting whose relative error is at most X.
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    target_error: Option<f64>,
    /// Output directory (default out/study/<scene name>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override a key in every run, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Runs the study and prints its table.
pub fn study(args: StudyArgs) -> Result<(), CliError> {
    if let Some(out) = &args.out {
        crate::cli::out_dir::prepare("--out", out)?;
    }
    let opts = StudyOptions {
        case: args.case,
        vary: args.vary,
        reference: args.reference,
        metric: args.metric,
        target_error: args.target_error,
        out: args.out,
        set: args.set,
    };
    let report = study::run(&opts).map_err(|source| CliError::Study {
        case: opts.case.clone(),
        source: Box::new(source),
    })?;
    print_report(&report);
    Ok(())
}

/// The study's table: one row per run, the Pareto front starred, the target's outcome and
/// the files written.
fn print_report(r: &StudyReport) {
    println!(
        "study `{}`: {} against {}, {} runs",
        r.case,
        r.metric.name(),
        r.reference.describe(),
        r.rows.len()
    );
    let setting_width = r
        .rows
        .iter()
        .map(|row| row.label().len())
        .max()
        .unwrap_or(0)
        .max(7);
    println!(
        "{:<8} {:<setting_width$} {:>13} {:>13} {:>10} {:>9} {:>10} {:>9} {:>6}",
        "run",
        "setting",
        r.metric.name(),
        "reference",
        "error",
        "wall s",
        "DEM steps",
        "CFD steps",
        "pareto"
    );
    for row in &r.rows {
        println!(
            "{:<8} {:<setting_width$} {:>13.6e} {:>13.6e} {:>10.3e} {:>9.3} {:>10} {:>9} {:>6}",
            row.run,
            row.label(),
            row.value,
            row.reference,
            row.error,
            row.wall_time_s,
            row.particle_steps,
            row.fluid_steps,
            if row.pareto { "*" } else { "" }
        );
        if let Some(why) = &row.failure {
            println!("         failed: {why}");
        }
    }
    if let Some(t) = &r.target {
        match (t.cheapest, t.best) {
            (Some(i), _) => {
                let row = &r.rows[i];
                println!(
                    "target error {:e}: the cheapest setting meeting it is {} ({}): error {:.3e} in {:.3} s",
                    t.target,
                    row.run,
                    row.label(),
                    row.error,
                    row.wall_time_s
                );
            }
            (None, Some(b)) => {
                let row = &r.rows[b];
                println!(
                    "target error {:e}: no setting reaches it; the best is {} ({}) with error {:.3e}",
                    t.target,
                    row.run,
                    row.label(),
                    row.error
                );
            }
            (None, None) => println!(
                "target error {:e}: no setting reaches it; no run has a finite error",
                t.target
            ),
        }
    }
    let csv = r.out_dir.join(CSV_FILE);
    let svg = r.out_dir.join(SVG_FILE);
    if r.values_svg {
        println!(
            "wrote {}, {} and {}",
            csv.display(),
            svg.display(),
            r.out_dir.join(VALUES_SVG_FILE).display()
        );
    } else {
        println!("wrote {} and {}", csv.display(), svg.display());
    }
}
