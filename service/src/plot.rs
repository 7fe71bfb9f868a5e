//! SVG plots of scenario runs, loop singular values and study results (plotters, no system fonts needed).

use crate::support::CliError;
use plotters::prelude::*;
use std::path::Path;

/// One line of a panel.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
}

/// One panel: title, axis labels, lines.
pub struct Panel {
    /// Title.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Logarithmic x axis.
    pub log_x: bool,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn err(e: impl std::fmt::Display) -> CliError {
    CliError::Other(format!("plot: {e}"))
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals.filter(|v| v.is_finite()).fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

/// Writes the panels stacked vertically to an `.svg` file.
pub fn write_svg(path: &Path, panels: &[Panel]) -> Result<(), CliError> {
    if path.extension().and_then(|e| e.to_str()) != Some("svg") {
        return Err(CliError::Input(hawkmoth::Error::Setting {
            name: "plot",
            expected: "plots are written as SVG: give a path ending in .svg",
        }));
    }
    let svg = render_svg(panels)?;
    std::fs::write(path, svg)
        .map_err(|e| CliError::File { path: hawkmoth::echo(&path.display().to_string()), error: e.to_string() })
}

/// The panels stacked vertically, as an SVG document.
pub fn render_svg(panels: &[Panel]) -> Result<String, CliError> {
    let mut out = String::new();
    draw_panels(&mut out, panels)?;
    Ok(out)
}

fn draw_panels(out: &mut String, panels: &[Panel]) -> Result<(), CliError> {
    let height = 260 * panels.len() as u32;
    let root = SVGBackend::with_string(out, (900, height.max(260))).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
        let (y0, y1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
        let mut builder = ChartBuilder::on(area);
        builder.caption(&panel.title, ("sans-serif", 16)).margin(8).x_label_area_size(32).y_label_area_size(60);
        // The same drawing for both axis kinds (their chart types differ).
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .draw()
                    .map_err(err)?;
                for (k, s) in panel.series.iter().enumerate() {
                    let c = COLORS[k % COLORS.len()];
                    chart
                        .draw_series(LineSeries::new(
                            s.points.iter().cloned().filter(|p| p.1.is_finite()),
                            c.stroke_width(2),
                        ))
                        .map_err(err)?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(err)?;
            }};
        }
        if panel.log_x {
            // No padding on a log axis: it would push the lower end to zero.
            let xs = || panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).filter(|x| *x > 0.0);
            let lo = xs().fold(f64::MAX, f64::min).min(1e9);
            let hi = xs().fold(f64::MIN, f64::max).max(lo * 10.0);
            draw!(builder.build_cartesian_2d((lo..hi).log_scale(), y0..y1).map_err(err)?);
        } else {
            draw!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?);
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
