//! SVG drawing for our plots: the page and its title, the frame, grid, ticks and labels of
//! a plotting area, a polyline with markers, the palette and the page geometry.

use std::fmt::Write as _;

use crate::output::plot::axis::Axis;
use crate::output::xml::xml_escape;

/// Line colours, cycled (colour-blind-friendly "tab10" order).
pub(crate) const COLOURS: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    "#7f7f7f", "#bcbd22",
];

pub(crate) const WIDTH: f64 = 760.0;
pub(crate) const HEIGHT: f64 = 480.0;
pub(crate) const MARGIN_LEFT: f64 = 80.0;
pub(crate) const MARGIN_TOP: f64 = 50.0;
pub(crate) const MARGIN_BOTTOM: f64 = 60.0;
pub(crate) const LEGEND_WIDTH: f64 = 170.0;
/// Height of one panel of a time series plot, and the gap above each.
pub(crate) const PANEL_HEIGHT: f64 = 130.0;
pub(crate) const PANEL_GAP: f64 = 36.0;

/// A rectangle of the drawing, in pixels (y grows downwards).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rect {
    pub(crate) left: f64,
    pub(crate) top: f64,
    pub(crate) width: f64,
    pub(crate) height: f64,
}

impl Rect {
    pub(crate) fn x(&self, axis: &Axis, value: f64) -> f64 {
        self.left + self.width * axis.fraction(value)
    }
    pub(crate) fn y(&self, axis: &Axis, value: f64) -> f64 {
        self.top + self.height * (1.0 - axis.fraction(value))
    }
}

pub(crate) fn svg_open(svg: &mut String, width: f64, height: f64, title: &str) {
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="28" text-anchor="middle" font-size="16">{}</text>"#,
        width / 2.0,
        xml_escape(title)
    );
}

pub(crate) fn no_data(title: &str) -> String {
    let mut svg = String::new();
    svg_open(&mut svg, WIDTH, HEIGHT, title);
    let _ = writeln!(
        svg,
        r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="14" fill="#666">no data</text>"##,
        WIDTH / 2.0,
        HEIGHT / 2.0
    );
    svg.push_str("</svg>\n");
    svg
}

/// Frame, grid lines, ticks and tick labels of one plotting area.
pub(crate) fn draw_axes(svg: &mut String, area: Rect, x: &Axis, y: &Axis, x_tick_labels: bool) {
    let _ = writeln!(svg, r##"<g stroke="#e0e0e0" stroke-width="1">"##);
    for (tick, _) in &x.ticks {
        let px = area.left + area.width * x.tick_fraction(*tick);
        let _ = writeln!(
            svg,
            r#"<line x1="{px:.2}" y1="{:.2}" x2="{px:.2}" y2="{:.2}"/>"#,
            area.top,
            area.top + area.height
        );
    }
    for (tick, _) in &y.ticks {
        let py = area.top + area.height * (1.0 - y.tick_fraction(*tick));
        let _ = writeln!(
            svg,
            r#"<line x1="{:.2}" y1="{py:.2}" x2="{:.2}" y2="{py:.2}"/>"#,
            area.left,
            area.left + area.width
        );
    }
    svg.push_str("</g>\n");
    let _ = writeln!(
        svg,
        r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="none" stroke="black" stroke-width="1"/>"#,
        area.left, area.top, area.width, area.height
    );
    let bottom = area.top + area.height;
    for (tick, label) in &x.ticks {
        let px = area.left + area.width * x.tick_fraction(*tick);
        let _ = writeln!(
            svg,
            r#"<line x1="{px:.2}" y1="{bottom:.2}" x2="{px:.2}" y2="{:.2}" stroke="black"/>"#,
            bottom + 5.0
        );
        if x_tick_labels {
            let _ = writeln!(
                svg,
                r#"<text class="tick" x="{px:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
                bottom + 18.0,
                xml_escape(label)
            );
        }
    }
    for (tick, label) in &y.ticks {
        let py = area.top + area.height * (1.0 - y.tick_fraction(*tick));
        let _ = writeln!(
            svg,
            r#"<line x1="{:.2}" y1="{py:.2}" x2="{:.2}" y2="{py:.2}" stroke="black"/>"#,
            area.left - 5.0,
            area.left
        );
        let _ = writeln!(
            svg,
            r#"<text class="tick" x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"#,
            area.left - 8.0,
            py + 4.0,
            xml_escape(label)
        );
    }
}

/// One polyline (and markers) for the usable points of a series.
pub(crate) fn draw_line(
    svg: &mut String,
    area: Rect,
    x: &Axis,
    y: &Axis,
    points: &[(f64, f64)],
    colour: &str,
    markers: bool,
) {
    let mut coordinates = String::new();
    for &(px, py) in points {
        let _ = write!(
            coordinates,
            "{}{:.2},{:.2}",
            if coordinates.is_empty() { "" } else { " " },
            area.x(x, px),
            area.y(y, py)
        );
    }
    let _ = writeln!(
        svg,
        r#"<polyline fill="none" stroke="{colour}" stroke-width="1.5" stroke-linejoin="round" points="{coordinates}"/>"#
    );
    // A lone point draws no line: always mark it.
    if markers || points.len() == 1 {
        for &(px, py) in points {
            let _ = writeln!(
                svg,
                r#"<circle cx="{:.2}" cy="{:.2}" r="2.5" fill="{colour}"/>"#,
                area.x(x, px),
                area.y(y, py)
            );
        }
    }
}

/// Reading our SVG back, for the tests of the plots.
#[cfg(test)]
pub(crate) mod read_back {
    pub(crate) fn parse(svg: &str) -> roxmltree::Document<'_> {
        roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{e}\n{svg}"))
    }

    pub(crate) fn count(doc: &roxmltree::Document, tag: &str) -> usize {
        doc.descendants().filter(|n| n.has_tag_name(tag)).count()
    }

    pub(crate) fn tick_labels(doc: &roxmltree::Document) -> Vec<String> {
        doc.descendants()
            .filter(|n| n.attribute("class") == Some("tick"))
            .map(|n| n.text().unwrap_or("").to_string())
            .collect()
    }
}
