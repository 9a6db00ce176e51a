//! The tool's charts (plotters): SVG, and PNG lettered with the bundled
//! DejaVu Sans (fonts/, its licence beside it), so that no system font is needed.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// The font every chart letters with, registered once as "sans-serif":
/// plotters' bitmap backend draws text only with a registered TrueType font.
pub fn lettering() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let font = include_bytes!("../fonts/DejaVuSans.ttf");
        if plotters::style::register_font("sans-serif", FontStyle::Normal, font).is_err() {
            eprintln!("warning: the bundled font did not load: PNG charts carry no lettering");
        }
    });
}

/// A PNG of `size` drawn by `draw` into plotters' bitmap backend.
pub fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), String> {
    lettering();
    let (w, h) = size;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area())?;
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .and_then(|mut wr| wr.write_image_data(&buf))
        .map_err(|e| e.to_string())
}

/// The discharged fraction over time, one line per series, the gate's
/// opening marked (the legend at the top left, where a discharge curve,
/// rising to the right, never is).
pub fn discharge_chart(
    path: &Path,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
    gate: Option<f64>,
) -> Result<(), String> {
    let t_max = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_max, 0.0..1.0)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("discharged fraction of the fill mass")
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, (label, points)) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(line_key(colour));
    }
    if let Some(t) = gate.filter(|t| *t > 0.0 && *t < t_max) {
        let grey = RGBColor(110, 110, 110);
        let dashes = (0..20).map(|k| {
            let (a, b) = (k as f64 / 20.0, (k as f64 + 0.5) / 20.0);
            PathElement::new(vec![(t, a), (t, b)], grey.stroke_width(1))
        });
        chart.draw_series(dashes).map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(Text::new(
                // Left of the line, half way up: the curve is still at 0 there.
                format!("gate opens, {} s", dem_core::error::Secs(t)),
                (t - 0.008 * t_max, 0.5),
                ("sans-serif", 14)
                    .into_font()
                    .color(&grey)
                    .pos(Pos::new(HPos::Right, VPos::Center)),
            )))
            .map_err(|e| e.to_string())?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(|e| e.to_string())
}

/// One series of a band chart: (x, low, middle, high) points.
pub struct Band {
    pub label: String,
    pub points: Vec<(f64, f64, f64, f64)>,
}

const PALETTE: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// Lines with a shaded band around each (the spread of several runs).
pub fn band_chart(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    y_max: f64,
    series: &[Band],
) -> Result<(), String> {
    let x_max = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, s) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let mut outline: Vec<(f64, f64)> = s.points.iter().map(|p| (p.0, p.3)).collect();
        outline.extend(s.points.iter().rev().map(|p| (p.0, p.1)));
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline,
                colour.mix(0.2).filled(),
            )))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(
                s.points.iter().map(|p| (p.0, p.2)),
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(s.label.clone())
            .legend(line_key(colour));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(|e| e.to_string())
}

/// Bars with error bars: (label, value, low, high); bars are coloured by
/// `group` (e.g. the particle kind).
pub fn bar_chart(
    path: &Path,
    title: &str,
    y_desc: &str,
    bars: &[(String, usize, f64, f64, f64)],
) -> Result<(), String> {
    let y_max = bars.iter().map(|b| b.4).fold(0.0f64, f64::max).max(1e-12) * 1.15;
    let n = bars.len().max(1);
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(70)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n as f64, 0.0..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let k = x.floor() as usize;
            if (x - k as f64 - 0.5).abs() < 0.26 && k < labels.len() {
                labels[k].clone()
            } else {
                String::new()
            }
        })
        .y_desc(y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, (_, group, v, lo, hi)) in bars.iter().enumerate() {
        let colour = PALETTE[group % PALETTE.len()];
        let x = k as f64;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x + 0.15, 0.0), (x + 0.85, *v)],
                colour.mix(0.6).filled(),
            )))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x + 0.5, *lo), (x + 0.5, *hi)],
                BLACK.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Markers (one series per (label, points)) and lines (one per (label,
/// points)) on linear axes that start at zero; for fits against data.
pub fn fit_chart(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    markers: &[(String, Vec<(f64, f64)>)],
    lines: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    let all = || {
        markers
            .iter()
            .chain(lines.iter())
            .flat_map(|(_, p)| p.iter().copied())
    };
    let x_max = all().map(|p| p.0).fold(0.0f64, f64::max).max(1e-9) * 1.05;
    let y_max = all().map(|p| p.1).fold(0.0f64, f64::max).max(1e-9) * 1.1;
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(axes.0)
        .y_desc(axes.1)
        .draw()
        .map_err(|e| e.to_string())?;
    for (k, (label, points)) in markers.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(points.iter().map(|p| Circle::new(*p, 5, colour.filled())))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(dot_key(colour));
    }
    for (k, (label, points)) in lines.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(line_key(colour));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(|e| e.to_string())
}

/// One curve of a log-log map: its points and where it broke down (x, class).
pub struct MapSeries {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub breaks: Vec<(f64, String)>,
}

/// A log-log chart of `series` with vertical marks (x, label); breakdowns
/// drawn as crosses along the top, each curve's own row, with the class's
/// first letter. Points that are not positive and finite are left out.
pub fn log_map_on<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    series: &[MapSeries],
    marks: &[(f64, &str)],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let xs = series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.0)
            .chain(s.breaks.iter().map(|b| b.0))
    });
    let (x0, x1) = xs.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    let ys = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|y| y.is_finite() && *y > 0.0);
    let (y0, y1) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    let (y0, y1) = if y0 <= y1 {
        (y0 / 3.0, y1 * 30.0)
    } else {
        (1e-6, 1.0)
    };
    let (x0, x1) = if x0 <= x1 {
        (x0 / 1.3, x1 * 1.3)
    } else {
        (1e-3, 1.0)
    };
    let mut builder = ChartBuilder::on(&root);
    builder
        .margin(15)
        .caption(title, ("sans-serif", 20))
        .x_label_area_size(40)
        .y_label_area_size(70);
    let mut chart = builder
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()
        .map_err(err)?;
    for &(x, label) in marks {
        chart
            .draw_series(LineSeries::new(
                [(x, y0), (x, y1)],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.to_string(),
                (x * 1.03, y0 * 1.5),
                ("sans-serif", 13),
            )))
            .map_err(err)?;
    }
    for (k, s) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let style = if k >= PALETTE.len() {
            colour.stroke_width(1)
        } else {
            colour.stroke_width(2)
        };
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.1.is_finite() && p.1 > 0.0)
            .collect();
        let line = chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))
            .map_err(err)?;
        line.label(s.label.clone()).legend(line_key(colour));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(err)?;
        // Each curve's breakdowns on a row of their own below the top.
        let y = y1 / 1.6f64.powi(k as i32 + 1);
        for (x, class) in &s.breaks {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (*x, y),
                    5,
                    colour.stroke_width(2),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    class.chars().next().unwrap_or('?').to_string(),
                    (*x * 1.06, y),
                    ("sans-serif", 12).into_font().color(&colour),
                )))
                .map_err(err)?;
        }
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(err)
}

/// [`log_map_on`] as an SVG file.
pub fn log_map(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    series: &[MapSeries],
    marks: &[(f64, &str)],
) -> Result<(), String> {
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    log_map_on(root, title, axes, series, marks)
}

/// [`log_map_on`] as a PNG file, lettered like the SVG.
pub fn log_map_png(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    series: &[MapSeries],
    marks: &[(f64, &str)],
) -> Result<(), String> {
    write_png(path, (900, 560), |root| {
        log_map_on(root, title, axes, series, marks)
    })
}

/// Decades `10^k` spanning `lo..hi`.
pub(crate) fn decades(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (a..=b).map(|k| 10f64.powi(k)).collect()
}

/// A legend's key for a line of `colour`.
pub(crate) fn line_key<C: Color + Copy>(
    colour: C,
) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour)
}

/// A legend's key for a dot of `colour`.
pub(crate) fn dot_key<C: Color + Copy>(
    colour: C,
) -> impl Fn((i32, i32)) -> Circle<(i32, i32), i32> {
    move |(x, y)| Circle::new((x + 10, y), 5, colour.filled())
}

/// The legend's box, framed on a light ground, at `at`.
fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    at: SeriesLabelPosition,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(at)
        .draw()
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decades_span_the_range() {
        assert_eq!(decades(0.003, 0.5), [1e-3, 1e-2, 1e-1, 1.0]);
        assert_eq!(decades(10.0, 10.0), [10.0]);
    }
}
