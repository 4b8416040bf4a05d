//! Time series plots: a CSV of columns over time drawn as stacked panels, one per
//! quantity, each with its own y axis, over a shared time axis.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use crate::output::atomic::write_atomic;
use crate::output::plot::axis::Axis;
use crate::output::plot::line::{usable_points, PlotOptions};
use crate::output::plot::svg::{
    draw_axes, draw_line, no_data, svg_open, Rect, COLOURS, LEGEND_WIDTH, MARGIN_BOTTOM,
    MARGIN_LEFT, MARGIN_TOP, PANEL_GAP, PANEL_HEIGHT, WIDTH,
};
use crate::output::xml::xml_escape;
use crate::output::OutputError;

/// The SVG text of stacked time series panels (see [`plot_time_series`]).
pub fn time_series_svg_text(title: &str, names: &[String], columns: &[Vec<f64>]) -> String {
    let Some((time, quantities)) = columns.split_first() else {
        return no_data(title);
    };
    let no_log = PlotOptions::default();
    let panels: Vec<Vec<(f64, f64)>> = quantities
        .iter()
        .map(|values| {
            let points: Vec<(f64, f64)> =
                time.iter().copied().zip(values.iter().copied()).collect();
            usable_points(&points, &no_log)
        })
        .collect();
    let Some(x) = Axis::covering(panels.iter().flatten().map(|p| p.0), false, 6) else {
        return no_data(title);
    };
    let time_label = names.first().map_or("time", String::as_str);
    let height = MARGIN_TOP + panels.len() as f64 * (PANEL_HEIGHT + PANEL_GAP) + MARGIN_BOTTOM
        - PANEL_GAP / 2.0;
    let width = WIDTH - LEGEND_WIDTH + 30.0;
    let mut svg = String::new();
    svg_open(&mut svg, width, height, title);
    for (i, points) in panels.iter().enumerate() {
        let area = Rect {
            left: MARGIN_LEFT,
            top: MARGIN_TOP + PANEL_GAP / 2.0 + i as f64 * (PANEL_HEIGHT + PANEL_GAP),
            width: width - MARGIN_LEFT - 30.0,
            height: PANEL_HEIGHT,
        };
        let last = i + 1 == panels.len();
        let name = names.get(i + 1).map_or("", String::as_str);
        let _ = writeln!(
            svg,
            r#"<text class="panel" x="{:.2}" y="{:.2}" font-weight="bold">{}</text>"#,
            area.left,
            area.top - 6.0,
            xml_escape(name)
        );
        match Axis::covering(points.iter().map(|p| p.1), false, 4) {
            Some(y) => {
                draw_axes(&mut svg, area, &x, &y, last);
                let colour = COLOURS[i % COLOURS.len()];
                draw_line(&mut svg, area, &x, &y, points, colour, false);
            }
            None => {
                let _ = writeln!(
                    svg,
                    r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="none" stroke="black"/>"#,
                    area.left, area.top, area.width, area.height
                );
                let _ = writeln!(
                    svg,
                    r##"<text x="{:.2}" y="{:.2}" text-anchor="middle" fill="#666">no data</text>"##,
                    area.left + area.width / 2.0,
                    area.top + area.height / 2.0
                );
            }
        }
        if last {
            let _ = writeln!(
                svg,
                r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
                area.left + area.width / 2.0,
                area.top + area.height + 36.0,
                xml_escape(time_label)
            );
        }
    }
    svg.push_str("</svg>\n");
    svg
}

/// Draws a time series CSV (first column time) as SVG: one panel per other column,
/// stacked over a shared time axis, each with its own y axis, so quantities in different
/// units stay readable.
pub fn plot_time_series(csv_path: &Path, svg_path: &Path, title: &str) -> Result<(), OutputError> {
    let (names, columns) = crate::output::csv::read_columns(csv_path)?;
    let svg = time_series_svg_text(title, &names, &columns);
    write_atomic(svg_path, |out| out.write_all(svg.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::plot::svg::read_back::{count, parse};

    #[test]
    fn time_series_has_one_panel_per_column() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("series.csv");
        let mut ts = crate::output::csv::TimeSeries::create(
            &csv,
            &["time", "bed_height", "pressure_drop", "empty"],
        )
        .unwrap();
        for i in 0..20 {
            let t = i as f64 * 0.01;
            ts.row(&[t, 0.1 + 0.001 * t, 1e4 * (1.0 + t), f64::NAN])
                .unwrap();
        }
        let svg_path = dir.path().join("series.svg");
        plot_time_series(&csv, &svg_path, "fluidized bed").unwrap();
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        let doc = parse(&svg);
        assert_eq!(count(&doc, "polyline"), 2);
        let panels: Vec<_> = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("panel"))
            .map(|n| n.text().unwrap().to_string())
            .collect();
        assert_eq!(panels, ["bed_height", "pressure_drop", "empty"]);
        assert!(svg.contains("no data"));
        assert!(svg.contains(">time</text>"));

        let only_time = dir.path().join("t.csv");
        std::fs::write(&only_time, "time\n0.0\n").unwrap();
        plot_time_series(&only_time, &svg_path, "nothing").unwrap();
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        parse(&svg);
        assert!(svg.contains("no data"));
    }
}
