//! SVG plots of scenario runs, loop singular values and study results (plotters, no system fonts needed).

use crate::support::CliError;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line in the series' colour.
    Line,
    /// A thin, pale line drawn behind the others (a periodic run's wing-beat ripple under its beat mean).
    Trace,
    /// A dashed grey reference line (a command, a limit, a stability bound).
    Guide,
    /// A dashed vertical line in the series' colour at each point's x, across the axes (an answer).
    Mark,
}

/// One line of a panel.
pub struct Series {
    /// How it is drawn.
    pub style: Style,
    /// Legend label.
    pub label: String,
    /// `(x, y)` points; a non-finite `y` breaks a line there (a point with no value).
    pub points: Vec<(f64, f64)>,
    /// Its colour, by index into the palette, so that one quantity keeps its colour from figure to figure
    /// (`None`: the series' place in the panel).
    pub colour: Option<usize>,
}

/// One panel: title, axis labels, lines.
pub struct Panel {
    /// Title above the axes (empty: none; the figure's title says what they share).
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

/// The y range of the data, widened to a guide line only when it lies within one data span of it (a limit
/// far from the data would flatten the curves; it is then off the chart).
fn y_range(panel: &Panel) -> (f64, f64) {
    let data = || {
        panel
            .series
            .iter()
            .filter(|s| matches!(s.style, Style::Line | Style::Trace))
            .flat_map(|s| s.points.iter().map(|p| p.1))
    };
    if data().next().is_none() {
        return range(
            panel.series.iter().filter(|s| s.style == Style::Guide).flat_map(|s| s.points.iter().map(|p| p.1)),
        );
    }
    let (lo, hi) = range(data());
    let span = hi - lo;
    let near = panel
        .series
        .iter()
        .filter(|s| s.style == Style::Guide)
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|y| y.is_finite() && *y >= lo - span && *y <= hi + span);
    range(data().chain(near))
}

/// Ticks of a log axis on `[lo, hi]`: 1, 2 and 5 times each power of ten inside it (plotters' own choice
/// leaves a range such as 30–500 rad/s without a label below 100).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let mut ticks: Vec<f64> = (a..=b)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
        .filter(|t| *t >= lo * (1.0 - 1e-9) && *t <= hi * (1.0 + 1e-9))
        .collect();
    // Over many decades, the powers of ten alone.
    if ticks.len() > 12 {
        ticks.retain(|t| (t.log10() - t.log10().round()).abs() < 1e-9);
    }
    ticks
}

/// The mean of written samples over the wing beat (`per_beat` samples) ending at each sample, from the
/// first whole beat on: the line drawn over a periodic run's in-beat trace.
pub fn beat_mean_line(pts: &[(f64, f64)], per_beat: usize) -> Vec<(f64, f64)> {
    pts.windows(per_beat.max(1))
        .map(|w| (w[w.len() - 1].0, w.iter().map(|p| p.1).sum::<f64>() / w.len() as f64))
        .collect()
}

/// Writes the figure (a title over panels stacked vertically) to an `.svg` or `.png` file.
pub fn write_svg(path: &Path, title: &str, panels: &[Panel]) -> Result<(), CliError> {
    write_plot(path, &render_svg(title, panels)?)
}

/// Refuses, before any work, a plot path that cannot be written ([`crate::support::check_output_paths`])
/// or names neither an SVG nor a PNG file.
pub fn check_plot_path(path: Option<&Path>) -> Result<(), CliError> {
    crate::support::check_output_paths([path])?;
    path.map_or(Ok(()), |p| plot_format(p).map(|_| ()))
}

/// The formats a plot is written in, by the path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PlotFormat {
    Svg,
    Png,
}

fn plot_format(path: &Path) -> Result<PlotFormat, CliError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => Ok(PlotFormat::Svg),
        Some("png") => Ok(PlotFormat::Png),
        _ => Err(CliError::Input(hawkmoth::Error::Setting {
            name: "plot",
            expected: "plots are written as SVG or PNG: give a path ending in .svg or .png",
        })),
    }
}

/// Writes an SVG document to `path` as it is, or rasterised to PNG for a `.png` path.
fn write_plot(path: &Path, svg: &str) -> Result<(), CliError> {
    let bytes = match plot_format(path)? {
        PlotFormat::Svg => svg.as_bytes().to_vec(),
        PlotFormat::Png => png(svg)?,
    };
    std::fs::write(path, bytes)
        .map_err(|e| CliError::File { path: hawkmoth::echo(&path.display().to_string()), error: e.to_string() })
}

/// The font every plot's text is set in, shipped with the program (DejaVu Sans, under the Bitstream Vera
/// licence in `service/assets/`), so a PNG looks the same on a machine without fonts.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Pixels per SVG unit of a PNG: twice the SVG's size, for screens and print.
const PNG_SCALE: f32 = 2.0;

/// An SVG document rasterised by resvg (pure Rust) with the shipped font.
pub fn png(svg: &str) -> Result<Vec<u8>, CliError> {
    let mut opt = resvg::usvg::Options::default();
    let fonts = opt.fontdb_mut();
    fonts.load_font_data(FONT.to_vec());
    fonts.set_sans_serif_family("DejaVu Sans");
    let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| CliError::Other(format!("plot: {e}")))?;
    let size = tree.size();
    let (w, h) = ((size.width() * PNG_SCALE).ceil() as u32, (size.height() * PNG_SCALE).ceil() as u32);
    let mut pixels =
        resvg::tiny_skia::Pixmap::new(w, h).ok_or_else(|| CliError::Other(format!("plot: no {w}×{h} image")))?;
    pixels.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(&tree, resvg::tiny_skia::Transform::from_scale(PNG_SCALE, PNG_SCALE), &mut pixels.as_mut());
    // Opaque RGB (the page is white) with a filter chosen per row: a quarter of the RGBA file tiny-skia writes.
    let rgb: Vec<u8> = pixels.data().chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().map_err(err)?;
    writer.write_image_data(&rgb).map_err(err)?;
    writer.finish().map_err(err)?;
    Ok(bytes)
}

/// SVG units per pixel of a line plot. plotters' SVG backend writes whole units, so the panels are drawn
/// at this multiple of their size and the document says its size in pixels: a curve's points fall on
/// quarter pixels instead of whole ones (a staircase on the slow curves, a jagged wing-beat trace).
const SUB: u32 = 4;

/// Pixel sizes of a figure: its width, the legend column right of the axes (as wide as its longest label,
/// within these bounds), a panel's height, the title band.
const WIDTH: u32 = 900;
const LEGEND: (u32, u32) = (140, 340);
const PANEL: u32 = 200;
const TITLE: u32 = 34;

/// At most this many labelled ticks per axis.
const X_TICKS: usize = 10;
const Y_TICKS: usize = 6;

/// The figure (its title over the panels stacked vertically) as an SVG document.
pub fn render_svg(title: &str, panels: &[Panel]) -> Result<String, CliError> {
    let mut out = String::new();
    let (w, h) = draw_panels(&mut out, title, panels)?;
    in_pixels(out, (w, h), SUB)
}

/// The document drawn at `sub` units per pixel, its width and height restated in pixels (the view box
/// keeps the units). An error, not a plot `sub` times too large, if plotters' header is not the one expected.
fn in_pixels(svg: String, (w, h): (u32, u32), sub: u32) -> Result<String, CliError> {
    let drawn = format!(r#"<svg width="{w}" height="{h}" viewBox="0 0 {w} {h}""#);
    if !svg.contains(&drawn) {
        return Err(CliError::Other("plot: the SVG backend wrote an unexpected header".into()));
    }
    let shown = format!(r#"<svg width="{}" height="{}" viewBox="0 0 {w} {h}""#, w / sub, h / sub);
    Ok(svg.replacen(&drawn, &shown, 1))
}

/// The decimals the ticks of `[lo, hi]` need when at most `most` are drawn: plotters steps them by 1, 2 or 5
/// times a power of ten no finer than the span over `most`, so that power's decimals show every tick exactly.
fn tick_decimals(lo: f64, hi: f64, most: usize) -> usize {
    let span = (hi - lo).max(1e-300);
    (-(span / most as f64).log10().floor()).max(0.0) as usize
}

/// A tick's text: its decimals, and no `-0` (a tick at zero may be computed as a tiny negative number).
fn tick_text(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    if text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

/// The text of a log axis' tick (1, 2, 5, 10, 0.5, 2000): the shortest form of the value.
fn log_tick_text(v: f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    format!("{r}")
}

/// A dense trace (more points than pixel columns: a wing-beat ripple over a long run) as the band it
/// fills, the range of the trace over bins of at least [`BAND_BIN`] points (about a beat at the default
/// sampling) and a pixel: one polygon instead of thousands of strokes that merge into a band anyway. `None`
/// for a trace sparse enough to draw as a line.
fn envelope(points: &[(f64, f64)], (x0, x1): (f64, f64), columns: usize) -> Option<Vec<(f64, f64)>> {
    let pts: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    if pts.len() <= columns || columns == 0 || x1 <= x0 {
        return None;
    }
    let columns = columns.min(pts.len() / BAND_BIN).max(1);
    let col = |x: f64| (((x - x0) / (x1 - x0) * columns as f64).floor().max(0.0) as usize).min(columns - 1);
    let mut lo = vec![f64::INFINITY; columns];
    let mut hi = vec![f64::NEG_INFINITY; columns];
    // Each segment fills the columns it crosses with both its ends, so that the band has no gaps.
    for w in pts.windows(2) {
        let (a, b) = (col(w[0].0), col(w[1].0));
        for c in a.min(b)..=a.max(b) {
            lo[c] = lo[c].min(w[0].1.min(w[1].1));
            hi[c] = hi[c].max(w[0].1.max(w[1].1));
        }
    }
    let x = |c: usize| x0 + (c as f64 + 0.5) / columns as f64 * (x1 - x0);
    let filled: Vec<usize> = (0..columns).filter(|&c| lo[c] <= hi[c]).collect();
    let mut band: Vec<(f64, f64)> = filled.iter().map(|&c| (x(c), hi[c])).collect();
    band.extend(filled.iter().rev().map(|&c| (x(c), lo[c])));
    Some(band)
}

/// The fewest points of a trace a bin of its band holds.
const BAND_BIN: usize = 8;

/// The colour of a series: its own, or the one of its place in the panel.
fn colour_of(s: &Series, k: usize) -> RGBColor {
    COLORS[s.colour.unwrap_or(k) % COLORS.len()]
}

/// Draws the figure at [`SUB`] units per pixel; returns the document's size in units.
fn draw_panels(out: &mut String, title: &str, panels: &[Panel]) -> Result<(u32, u32), CliError> {
    let title_h = if title.is_empty() { 0 } else { TITLE };
    let size = (WIDTH * SUB, (title_h + PANEL * panels.len().max(1) as u32) * SUB);
    let font = |px: u32| ("sans-serif", px * SUB);
    let root = SVGBackend::with_string(out, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let body = if title.is_empty() { root.clone() } else { root.titled(title, font(17)).map_err(err)? };
    let areas = body.split_evenly((panels.len().max(1), 1));
    // About 7 pixels a character of 12-pixel text, after the 32 of the stroke.
    let longest = panels.iter().flat_map(|p| p.series.iter().map(|s| s.label.chars().count())).max().unwrap_or(0);
    let legend_width = (32 + 7 * longest as u32).clamp(LEGEND.0, LEGEND.1);
    for (panel, area) in panels.iter().zip(areas.iter()) {
        // The legend in a column of its own right of the axes, where it covers no data.
        let (plot_area, legend_area) = area.split_horizontally((WIDTH - legend_width) * SUB);
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
        let (y0, y1) = y_range(panel);
        let y_decimals = tick_decimals(y0, y1, Y_TICKS);
        let mut builder = ChartBuilder::on(&plot_area);
        if !panel.title.is_empty() {
            builder.caption(&panel.title, font(14));
        }
        builder.margin(8 * SUB).margin_right(16 * SUB).x_label_area_size(36 * SUB).y_label_area_size(64 * SUB);
        let columns = ((WIDTH - legend_width - 88) as usize).max(1);
        // The entries of the legend, in the panel's order: label, colour and stroke, dashed.
        let mut legend: Vec<(usize, (String, RGBAColor, u32, bool))> = Vec::new();
        // The same drawing for both axis kinds (their chart types differ).
        macro_rules! draw {
            ($chart:expr, $x_text:expr) => {{
                let mut chart = $chart;
                let y_text = |v: &f64| tick_text(*v, y_decimals);
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .x_labels(X_TICKS)
                    .y_labels(Y_TICKS)
                    .x_label_formatter(&$x_text)
                    .y_label_formatter(&y_text)
                    .label_style(font(12))
                    .axis_desc_style(font(12))
                    .bold_line_style(BLACK.mix(0.15).stroke_width(SUB))
                    .light_line_style(TRANSPARENT)
                    .axis_style(BLACK.stroke_width(SUB))
                    .set_all_tick_mark_size(5 * SUB)
                    .draw()
                    .map_err(err)?;
                // Bands and traces first, so that the lines over them stay visible.
                let order = panel
                    .series
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.style == Style::Trace)
                    .chain(panel.series.iter().enumerate().filter(|(_, s)| s.style != Style::Trace));
                for (k, s) in order {
                    let pts = s.points.iter().cloned().filter(|p| p.1.is_finite());
                    let colour = colour_of(s, k);
                    let entry = match s.style {
                        Style::Line => {
                            // A point without a value breaks the line: a gap stays a gap, and a point alone
                            // between gaps is drawn as a dot.
                            for run in s.points.split(|p| !p.1.is_finite()).filter(|r| !r.is_empty()) {
                                if let [p] = run {
                                    let dot = Circle::new(*p, 3 * SUB, colour.filled());
                                    chart.draw_series(std::iter::once(dot)).map_err(err)?;
                                } else {
                                    let c = colour.stroke_width(2 * SUB);
                                    chart.draw_series(LineSeries::new(run.iter().copied(), c)).map_err(err)?;
                                }
                            }
                            Some((colour.to_rgba(), 2, false))
                        }
                        Style::Trace => {
                            let pale = colour.mix(0.35);
                            match envelope(&s.points, (x0, x1), columns) {
                                Some(band) => {
                                    chart
                                        .draw_series(std::iter::once(Polygon::new(band, pale.filled())))
                                        .map_err(err)?;
                                }
                                None => {
                                    chart.draw_series(LineSeries::new(pts, pale.stroke_width(SUB))).map_err(err)?;
                                }
                            }
                            Some((pale, 4, false))
                        }
                        // A guide off the chart (a limit far from the data) is left out, legend and all.
                        Style::Guide if !s.points.iter().all(|p| (y0..=y1).contains(&p.1)) => None,
                        Style::Guide => {
                            let c = RGBColor(90, 90, 90).stroke_width(SUB);
                            chart.draw_series(DashedLineSeries::new(pts, 6 * SUB, 4 * SUB, c)).map_err(err)?;
                            Some((RGBColor(90, 90, 90).to_rgba(), 1, true))
                        }
                        Style::Mark => {
                            for p in &s.points {
                                let line = vec![(p.0, y0), (p.0, y1)];
                                chart
                                    .draw_series(DashedLineSeries::new(
                                        line,
                                        3 * SUB,
                                        3 * SUB,
                                        colour.stroke_width(2 * SUB),
                                    ))
                                    .map_err(err)?;
                            }
                            Some((colour.to_rgba(), 2, true))
                        }
                    };
                    if let (Some((c, width, dashed)), false) = (entry, s.label.is_empty()) {
                        legend.push((k, (s.label.clone(), c, width, dashed)));
                    }
                }
            }};
        }
        if panel.log_x {
            // No padding on a log axis: it would push the lower end to zero.
            let xs = || panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).filter(|x| *x > 0.0);
            let lo = xs().fold(f64::MAX, f64::min).min(1e9);
            let hi = xs().fold(f64::MIN, f64::max).max(lo * 10.0);
            let x_text = |v: &f64| log_tick_text(*v);
            draw!(
                builder
                    .build_cartesian_2d((lo..hi).log_scale().with_key_points(log_ticks(lo, hi)), y0..y1)
                    .map_err(err)?,
                x_text
            );
        } else {
            let x_decimals = tick_decimals(x0, x1, X_TICKS);
            let x_text = |v: &f64| tick_text(*v, x_decimals);
            draw!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?, x_text);
        }
        legend.sort_by_key(|e| e.0);
        draw_legend(&legend_area, &legend.into_iter().map(|e| e.1).collect::<Vec<_>>())?;
    }
    root.present().map_err(err)?;
    Ok(size)
}

/// A legend drawn in its own area: one row per entry, a stroke of the series' colour and its label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, RGBAColor, u32, bool)],
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", 12 * SUB).into_font();
    for (row, (label, colour, width, dashed)) in entries.iter().enumerate() {
        let y = ((16 + 18 * row as u32) * SUB) as i32;
        let (a, b) = (4 * SUB as i32, 26 * SUB as i32);
        let style = colour.stroke_width(width * SUB);
        if *dashed {
            let dash = 5 * SUB as i32;
            for x in (a..b).step_by(2 * dash as usize) {
                area.draw(&PathElement::new(vec![(x, y), ((x + dash).min(b), y)], style)).map_err(err)?;
            }
        } else {
            area.draw(&PathElement::new(vec![(a, y), (b, y)], style)).map_err(err)?;
        }
        area.draw(&Text::new(label.clone(), (b + 6 * SUB as i32, y - 6 * SUB as i32), font.clone())).map_err(err)?;
    }
    Ok(())
}

/// A map over a grid: one value per cell (row `j` at `y_values[j]`, column `i` at `x_values[i]`), drawn as
/// coloured cells with their values written in, `None` cells grey with their `missing` text.
pub struct Heatmap {
    /// Title.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Column values (the x axis is by column index, labelled with these).
    pub x_values: Vec<f64>,
    /// Row values.
    pub y_values: Vec<f64>,
    /// `values[j * nx + i]`.
    pub values: Vec<Option<f64>>,
    /// Text of a `None` cell.
    pub missing: String,
    /// Colours diverge from zero (errors) rather than run low to high.
    pub diverging: bool,
    /// Decimals of the cell text.
    pub digits: usize,
    /// A point to mark, in axis values, with its label.
    pub marker: Option<(f64, f64, String)>,
    /// Horizontal lines at a row value, with labels.
    pub hlines: Vec<(f64, String)>,
    /// Iso-lines of `values` at a level, with labels (marching squares through the cell centres).
    pub contours: Vec<(f64, String)>,
}

/// Where value `v` falls on the index axis of sorted `vals` (linear between neighbours).
fn index_of(vals: &[f64], v: f64) -> f64 {
    for k in 1..vals.len() {
        if v <= vals[k] || k == vals.len() - 1 {
            let (a, b) = (vals[k - 1], vals[k]);
            return (k - 1) as f64 + if b == a { 0.0 } else { (v - a) / (b - a) };
        }
    }
    0.0
}

/// Segments of the iso-line at `level` of the grid `z[j][i]` (cell centres at integer coordinates).
fn iso_segments(z: &[Vec<Option<f64>>], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for j in 0..z.len().saturating_sub(1) {
        for i in 0..z[j].len().saturating_sub(1) {
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let v: Option<Vec<f64>> = c.iter().map(|&(a, b)| z[b][a]).collect();
            let Some(v) = v else { continue };
            // Crossings on the four edges of the square, in order.
            let mut pts = Vec::new();
            for e in 0..4 {
                let (p, q) = (e, (e + 1) % 4);
                if (v[p] - level) * (v[q] - level) < 0.0 {
                    let s = (level - v[p]) / (v[q] - v[p]);
                    let (x0, y0) = (c[p].0 as f64, c[p].1 as f64);
                    let (x1, y1) = (c[q].0 as f64, c[q].1 as f64);
                    pts.push((x0 + s * (x1 - x0), y0 + s * (y1 - y0)));
                }
            }
            if pts.len() >= 2 {
                out.push([pts[0], pts[1]]);
            }
            if pts.len() == 4 {
                out.push([pts[2], pts[3]]);
            }
        }
    }
    out
}

fn heat_colour(t: f64, diverging: bool) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let mix = |a: (f64, f64, f64), b: (f64, f64, f64), s: f64| {
        RGBColor((a.0 + s * (b.0 - a.0)) as u8, (a.1 + s * (b.1 - a.1)) as u8, (a.2 + s * (b.2 - a.2)) as u8)
    };
    if diverging {
        // Blue (negative) through white to red (positive); t = 0.5 is zero.
        if t < 0.5 {
            mix((59.0, 76.0, 192.0), (247.0, 247.0, 247.0), t / 0.5)
        } else {
            mix((247.0, 247.0, 247.0), (180.0, 4.0, 38.0), (t - 0.5) / 0.5)
        }
    } else {
        mix((247.0, 251.0, 255.0), (8.0, 81.0, 156.0), t)
    }
}

/// Writes a [`Heatmap`] to an `.svg` or `.png` file.
pub fn write_heatmap(path: &Path, map: &Heatmap) -> Result<(), CliError> {
    let mut out = String::new();
    draw_heatmap(&mut out, map)?;
    write_plot(path, &out)
}

fn draw_heatmap(out: &mut String, m: &Heatmap) -> Result<(), CliError> {
    let (nx, ny) = (m.x_values.len(), m.y_values.len());
    let root = SVGBackend::with_string(out, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    // The map left, its colour bar right.
    let (map_area, _) = root.split_horizontally(900 - COLOUR_BAR);
    let mut chart = ChartBuilder::on(&map_area)
        .caption(&m.title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        // A band above the top row for the legend, so that it covers no cell.
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 + 0.6)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        // Every row and column labelled below, by hand: plotters' own ticks skip some.
        .x_labels(0)
        .y_labels(0)
        .x_desc(m.x_label.as_str())
        .y_desc(m.y_label.as_str())
        .draw()
        .map_err(err)?;
    let axis_text = |x: f64| if x.fract() == 0.0 { format!("{x:.0}") } else { format!("{x:.1}") };
    let tick_font = TextStyle::from(("sans-serif", 12).into_font());
    for (i, x) in m.x_values.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64, -0.5));
        let style = tick_font.clone().pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(axis_text(*x), (px, py + 6), style)).map_err(err)?;
    }
    for (j, y) in m.y_values.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(-0.5, j as f64));
        let style = tick_font.clone().pos(Pos::new(HPos::Right, VPos::Center));
        root.draw(&Text::new(axis_text(*y), (px - 6, py), style)).map_err(err)?;
    }
    let finite: Vec<f64> = m.values.iter().flatten().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    let scale = |v: f64| {
        if m.diverging {
            let a = lo.abs().max(hi.abs()).max(1e-300);
            0.5 + 0.5 * v / a
        } else if hi > lo {
            (v - lo) / (hi - lo)
        } else {
            0.5
        }
    };
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = (i as f64, j as f64);
            let v = m.values.get(j * nx + i).copied().flatten().filter(|v| v.is_finite());
            let fill = v.map_or(RGBColor(200, 200, 200), |v| heat_colour(scale(v), m.diverging));
            chart
                .draw_series(std::iter::once(Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], fill.filled())))
                .map_err(err)?;
            let text = v.map_or(m.missing.clone(), |v| format!("{v:.*}", m.digits));
            // White text on the dark end(s) of the colour scale.
            let dark = v.is_some_and(|v| if m.diverging { (scale(v) - 0.5).abs() > 0.3 } else { scale(v) > 0.55 });
            let colour = if dark { WHITE } else { BLACK };
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (x - 0.32, y + 0.1),
                    ("sans-serif", 11).into_font().color(&colour),
                )))
                .map_err(err)?;
        }
    }
    let rows = (chart.backend_coord(&(0.0, ny as f64 - 0.5)).1, chart.backend_coord(&(0.0, -0.5)).1);
    colour_bar(&root, rows, m, (lo, hi))?;
    let z: Vec<Vec<Option<f64>>> = (0..ny).map(|j| (0..nx).map(|i| m.values[j * nx + i]).collect()).collect();
    for (k, (level, text)) in m.contours.iter().enumerate() {
        let c = COLORS[(k + 2) % COLORS.len()];
        let segs = iso_segments(&z, *level);
        for s in &segs {
            chart.draw_series(std::iter::once(PathElement::new(s.to_vec(), c.stroke_width(3)))).map_err(err)?;
        }
        if !segs.is_empty() {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (0.0, 0.0)], c.stroke_width(3))))
                .map_err(err)?
                .label(text.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3)));
        }
    }
    for (k, (v, text)) in m.hlines.iter().enumerate() {
        let c = COLORS[(k + 4) % COLORS.len()];
        let y = index_of(&m.y_values, *v);
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(-0.5, y), (nx as f64 - 0.5, y)], c.stroke_width(2))))
            .map_err(err)?
            .label(text.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    if let Some((xv, yv, text)) = &m.marker {
        // A frame around the cell, so that its value stays readable.
        let (x, y) = (index_of(&m.x_values, *xv), index_of(&m.y_values, *yv));
        let frame = vec![
            (x - 0.47, y - 0.47),
            (x + 0.47, y - 0.47),
            (x + 0.47, y + 0.47),
            (x - 0.47, y + 0.47),
            (x - 0.47, y - 0.47),
        ];
        chart
            .draw_series(std::iter::once(PathElement::new(frame, BLACK.stroke_width(3))))
            .map_err(err)?
            .label(text.as_str())
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Pixels right of a map for its colour bar and the bar's labels.
const COLOUR_BAR: u32 = 110;

/// The colour bar of a map, beside its cells and as tall as its rows: the scale from `lo` to `hi` (from
/// `-a` to `a`, `a` the largest magnitude, when the colours diverge from zero), five values labelled.
fn colour_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    (top, bottom): (i32, i32),
    m: &Heatmap,
    (lo, hi): (f64, f64),
) -> Result<(), CliError>
where
    DB::ErrorType: 'static,
{
    if lo > hi {
        return Ok(());
    }
    let x = (900 - COLOUR_BAR + 16) as i32;
    let a = lo.abs().max(hi.abs());
    let value = |t: f64| if m.diverging { (2.0 * t - 1.0) * a } else { lo + t * (hi - lo) };
    let steps = 100;
    for k in 0..steps {
        let (t0, t1) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        let y = |t: f64| bottom - ((bottom - top) as f64 * t).round() as i32;
        let fill = heat_colour((t0 + t1) / 2.0, m.diverging);
        root.draw(&Rectangle::new([(x, y(t1)), (x + 18, y(t0))], fill.filled())).map_err(err)?;
    }
    root.draw(&Rectangle::new([(x, top), (x + 18, bottom)], BLACK.stroke_width(1))).map_err(err)?;
    let style = TextStyle::from(("sans-serif", 12).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for k in 0..=4 {
        let t = k as f64 / 4.0;
        let y = bottom - ((bottom - top) as f64 * t).round() as i32;
        root.draw(&PathElement::new(vec![(x + 18, y), (x + 23, y)], BLACK.stroke_width(1))).map_err(err)?;
        root.draw(&Text::new(format!("{:.*}", m.digits, value(t)), (x + 26, y), style.clone())).map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_document_is_restated_in_pixels_or_refused() {
        let svg = r#"<svg width="3600" height="1040" viewBox="0 0 3600 1040" xmlns="x"></svg>"#;
        let shown = in_pixels(svg.into(), (3600, 1040), 4).unwrap();
        assert!(shown.starts_with(r#"<svg width="900" height="260" viewBox="0 0 3600 1040""#), "{shown}");
        assert!(in_pixels(r#"<svg width="10" height="10">"#.into(), (3600, 1040), 4).is_err());
    }

    #[test]
    fn ticks_read_as_numbers_are_written() {
        assert_eq!(tick_text(-1e-17, 2), "0.00");
        assert_eq!(tick_text(-0.0, 0), "0");
        assert_eq!(tick_text(10000.0, tick_decimals(0.0, 12000.0, 6)), "10000");
        assert_eq!(tick_text(-0.012, tick_decimals(-0.013, 0.0, 6)), "-0.012");
        assert_eq!(log_tick_text(0.5), "0.5");
        assert_eq!(log_tick_text(2000.0), "2000");
    }

    #[test]
    fn a_dense_trace_is_drawn_as_its_band_and_a_sparse_one_as_a_line() {
        let ripple: Vec<(f64, f64)> = (0..3000).map(|k| (k as f64 * 1e-3, (k as f64).sin())).collect();
        let band = envelope(&ripple, (0.0, 3.0), 600).expect("dense");
        // Upper edge then lower edge; the band spans the ripple.
        let (hi, lo) = band.split_at(band.len() / 2);
        assert!(hi.iter().all(|p| p.1 > 0.8) && lo.iter().all(|p| p.1 < -0.8), "{band:?}");
        assert!(envelope(&ripple[..500], (0.0, 0.5), 600).is_none());
    }
}
