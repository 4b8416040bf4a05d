//! Plots as SVG, written by hand: line plots with a legend, optional log axes, markers and
//! ringed points (study.svg: error against wall time, the Pareto front ringed), and time
//! series CSV files drawn as stacked panels over a shared time axis (timeseries.svg).
//!
//! Why no plotting crate: plotters 0.3.7 was tried on the same data (the settling sphere's
//! time series and study). Out of the box it labels small values `0.0` (kinetic energy of
//! 1e-11 J), puts no label on a log axis spanning less than a decade and a label at every
//! unit on a longer one, so its ticks would need our own (axis.rs) anyway; its PNG output
//! needs the `ttf` feature, which links the system's fontconfig and freetype (87 crates
//! in all), and without it the SVG backend guesses text widths. The hand-written writer
//! (1-2-5 ticks with as many digits as the step needs, decades on log axes, no system
//! library) stays; the SVG files convert to PNG with any SVG tool.

pub mod axis;
pub mod line;
mod svg;
pub mod time_series;

pub use axis::nice_ticks;
pub use line::{line_plot_svg, line_plot_svg_text, PlotOptions, Series};
pub use time_series::{plot_time_series, time_series_svg_text};
