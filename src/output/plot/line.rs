//! Line plots: series against shared axes, a legend, optional log axes, markers and
//! ringed (highlighted) points, as for accuracy-versus-cost studies.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use crate::output::atomic::write_atomic;
use crate::output::plot::axis::{usable, Axis};
use crate::output::plot::svg::{
    draw_axes, draw_line, no_data, svg_open, Rect, COLOURS, HEIGHT, LEGEND_WIDTH, MARGIN_BOTTOM,
    MARGIN_LEFT, MARGIN_TOP, WIDTH,
};
use crate::output::xml::xml_escape;
use crate::output::OutputError;

/// The width of one character of a tick label, px (an estimate: SVG has no text metrics).
const TICK_CHAR_WIDTH: f64 = 7.5;

/// One line of a plot: its legend name and its (x, y) points, drawn in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// How to draw a plot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlotOptions {
    /// Logarithmic x axis (points with x <= 0 are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (points with y <= 0 are skipped).
    pub log_y: bool,
    /// A dot at every point.
    pub markers: bool,
    /// Points drawn as black rings on top of the lines (e.g. a Pareto front).
    pub highlight: Vec<(f64, f64)>,
}

pub(crate) fn usable_points(points: &[(f64, f64)], opts: &PlotOptions) -> Vec<(f64, f64)> {
    points
        .iter()
        .copied()
        .filter(|&(x, y)| usable(x, opts.log_x) && usable(y, opts.log_y))
        .collect()
}

/// The SVG text of a line plot (see [`line_plot_svg`]).
pub fn line_plot_svg_text(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    opts: &PlotOptions,
) -> String {
    let lines: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| usable_points(&s.points, opts))
        .collect();
    let highlight = usable_points(&opts.highlight, opts);
    let all = || lines.iter().flatten().chain(highlight.iter());
    let (Some(x), Some(y)) = (
        Axis::covering(all().map(|p| p.0), opts.log_x, 6),
        Axis::covering(all().map(|p| p.1), opts.log_y, 6),
    ) else {
        return no_data(title);
    };
    // The y label sits left of the widest tick label (12 px sans-serif: digits about
    // 7.5 px wide), the plotting area moving right when the labels need the room.
    let widest = y.ticks.iter().map(|(_, l)| l.chars().count()).max();
    let label_offset = 8.0 + TICK_CHAR_WIDTH * widest.unwrap_or(1) as f64 + 16.0;
    let left = MARGIN_LEFT.max(label_offset + 14.0);
    let area = Rect {
        left,
        top: MARGIN_TOP,
        width: WIDTH - left - LEGEND_WIDTH,
        height: HEIGHT - MARGIN_TOP - MARGIN_BOTTOM,
    };
    let mut svg = String::new();
    svg_open(&mut svg, WIDTH, HEIGHT, title);
    draw_axes(&mut svg, area, &x, &y, true);
    let _ = writeln!(
        svg,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
        area.left + area.width / 2.0,
        HEIGHT - 18.0,
        xml_escape(x_label)
    );
    let _ = writeln!(
        svg,
        r#"<text transform="translate({:.2},{:.2}) rotate(-90)" text-anchor="middle">{}</text>"#,
        area.left - label_offset,
        area.top + area.height / 2.0,
        xml_escape(y_label)
    );
    for (i, points) in lines.iter().enumerate() {
        if !points.is_empty() {
            let colour = COLOURS[i % COLOURS.len()];
            draw_line(&mut svg, area, &x, &y, points, colour, opts.markers);
        }
    }
    for &(px, py) in &highlight {
        let _ = writeln!(
            svg,
            r#"<circle class="highlight" cx="{:.2}" cy="{:.2}" r="6" fill="none" stroke="black" stroke-width="1.5"/>"#,
            area.x(&x, px),
            area.y(&y, py)
        );
    }
    // Legend.
    let legend_x = area.left + area.width + 15.0;
    let mut legend_y = area.top + 8.0;
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let note = if lines[i].is_empty() {
            " (no data)"
        } else {
            ""
        };
        let _ = writeln!(
            svg,
            r#"<line x1="{legend_x:.2}" y1="{legend_y:.2}" x2="{:.2}" y2="{legend_y:.2}" stroke="{colour}" stroke-width="2"/>"#,
            legend_x + 22.0
        );
        let _ = writeln!(
            svg,
            r#"<text class="legend" x="{:.2}" y="{:.2}">{}{note}</text>"#,
            legend_x + 28.0,
            legend_y + 4.0,
            xml_escape(&s.name)
        );
        legend_y += 18.0;
    }
    if !highlight.is_empty() {
        let _ = writeln!(
            svg,
            r#"<circle cx="{:.2}" cy="{legend_y:.2}" r="6" fill="none" stroke="black" stroke-width="1.5"/>"#,
            legend_x + 11.0
        );
        let _ = writeln!(
            svg,
            r#"<text class="legend" x="{:.2}" y="{:.2}">highlighted</text>"#,
            legend_x + 28.0,
            legend_y + 4.0
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Writes a line plot of `series` as SVG (atomically). Points that are not finite (or
/// not positive on a log axis) are skipped; with no point left the file says "no data".
pub fn line_plot_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    opts: PlotOptions,
) -> Result<(), OutputError> {
    let svg = line_plot_svg_text(title, x_label, y_label, series, &opts);
    write_atomic(path, |out| out.write_all(svg.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::plot::svg::read_back::{count, parse, tick_labels};

    #[test]
    fn one_polyline_per_series_with_legend() {
        let series = vec![
            Series {
                name: "native".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0), (2.0, 1.5)],
            },
            Series {
                name: "liggghts & <co>".into(),
                points: vec![
                    (0.0, 1.1),
                    (f64::NAN, 3.0),
                    (2.0, f64::INFINITY),
                    (3.0, 1.4),
                ],
            },
            Series {
                name: "reference".into(),
                points: vec![(0.5, 0.5)],
            },
        ];
        let svg = line_plot_svg_text(
            "Bed height",
            "time (s)",
            "height (m)",
            &series,
            &PlotOptions::default(),
        );
        let doc = parse(&svg);
        assert_eq!(count(&doc, "polyline"), 3);
        let polylines: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("polyline"))
            .collect();
        // Non-finite points skipped.
        assert_eq!(
            polylines[1].attribute("points").unwrap().split(' ').count(),
            2
        );
        let legend: Vec<_> = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("legend"))
            .map(|n| n.text().unwrap().to_string())
            .collect();
        assert_eq!(legend, ["native", "liggghts & <co>", "reference"]);
        let colours: std::collections::HashSet<_> = polylines
            .iter()
            .map(|p| p.attribute("stroke").unwrap())
            .collect();
        assert_eq!(colours.len(), 3);
        let labels = tick_labels(&doc);
        assert!(labels.contains(&"0.5".to_string()), "{labels:?}");
        assert!(svg.contains("Bed height") && svg.contains("height (m)"));
    }

    #[test]
    fn empty_plot_says_no_data() {
        let svg = line_plot_svg_text("t", "x", "y", &[], &PlotOptions::default());
        parse(&svg);
        assert!(svg.contains("no data"));
        let only_nan = vec![Series {
            name: "a".into(),
            points: vec![(f64::NAN, 1.0)],
        }];
        let svg = line_plot_svg_text("t", "x", "y", &only_nan, &PlotOptions::default());
        let doc = parse(&svg);
        assert!(svg.contains("no data"));
        assert_eq!(count(&doc, "polyline"), 0);
    }

    #[test]
    fn log_log_axes_with_markers_and_highlight() {
        let series = vec![Series {
            name: "error vs cost".into(),
            points: vec![
                (0.1, 1e-2),
                (1.0, 1e-3),
                (10.0, 2e-4),
                (100.0, 1e-4),
                (-1.0, 1.0),
                (5.0, 0.0),
            ],
        }];
        let opts = PlotOptions {
            log_x: true,
            log_y: true,
            markers: true,
            highlight: vec![(1.0, 1e-3), (100.0, 1e-4)],
        };
        let svg = line_plot_svg_text("study", "wall time (s)", "error", &series, &opts);
        let doc = parse(&svg);
        assert_eq!(count(&doc, "polyline"), 1);
        let rings = doc
            .descendants()
            .filter(|n| n.attribute("class") == Some("highlight"))
            .count();
        assert_eq!(rings, 2);
        // 4 markers for the 4 positive points.
        let markers = doc
            .descendants()
            .filter(|n| n.has_tag_name("circle") && n.attribute("r") == Some("2.5"))
            .count();
        assert_eq!(markers, 4);
        let labels = tick_labels(&doc);
        for expected in ["0.1", "1", "10", "100", "0.001", "1e-4"] {
            assert!(
                labels.contains(&expected.to_string()),
                "{expected} in {labels:?}"
            );
        }
        // Sub-decade log axis: linear nice ticks.
        let narrow = vec![Series {
            name: "n".into(),
            points: vec![(2.0, 2.0), (7.0, 3.0)],
        }];
        let opts = PlotOptions {
            log_x: true,
            ..PlotOptions::default()
        };
        let svg = line_plot_svg_text("n", "x", "y", &narrow, &opts);
        let labels = tick_labels(&parse(&svg));
        assert!(labels.contains(&"4".to_string()), "{labels:?}");
    }
}
