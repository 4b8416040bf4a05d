//! What a sweep of `fluidize bench` writes: its report as JSON and its log-log plot of
//! throughput against size, one line per side, shared by the fluid's (`--cells-sweep`) and
//! the DEM's (`--particles-sweep`) cost curves.

use crate::bench::error::BenchError;
use crate::output::plot::line::{line_plot_svg, PlotOptions, Series};
use serde::Serialize;
use std::path::Path;

/// A sweep's plot: title, axis labels (with units) and one series of (size, throughput) per
/// side; sides without points are left out.
pub struct SweepPlot<'a> {
    pub title: String,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series>,
}

/// Writes `report` to `out/json_file` and the log-log `plot` to `out/plot_file`.
pub fn write_sweep<R: Serialize>(
    out: &Path,
    json_file: &str,
    report: &R,
    plot_file: &str,
    plot: SweepPlot,
) -> Result<(), BenchError> {
    std::fs::create_dir_all(out).map_err(BenchError::write(out))?;
    let json = serde_json::to_string_pretty(report).expect("plain data serialises");
    let path = out.join(json_file);
    std::fs::write(&path, json).map_err(BenchError::write(&path))?;
    let svg = out.join(plot_file);
    let series: Vec<Series> = plot
        .series
        .into_iter()
        .filter(|s| !s.points.is_empty())
        .collect();
    line_plot_svg(
        &svg,
        &plot.title,
        plot.x_label,
        plot.y_label,
        &series,
        PlotOptions {
            log_x: true,
            log_y: true,
            markers: true,
            ..Default::default()
        },
    )
    .map_err(|e| BenchError::Write {
        path: svg.clone(),
        reason: e.to_string(),
    })?;
    eprintln!("wrote {} and {}", path.display(), svg.display());
    Ok(())
}
