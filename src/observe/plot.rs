//! PNG line charts of the observables (plotters' bitmap backend). Text is drawn with the
//! DejaVu Sans font compiled in from `assets/` (plotters' `ab_glyph` reads no system fonts).

use super::experiment::PlotData;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const COLOURS: [RGBColor; 4] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];

fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).map_err(|_| "the bundled font is not a valid TrueType font".to_string()))
        .clone()
}

/// The range of `values` widened by 5 % (and to a unit span around a single value).
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !(lo <= hi) {
        return None;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
    Some((lo - pad, hi + pad))
}

/// Draws `data` as lines with markers into a `width × height` PNG at `path`.
pub fn line_chart(path: &Path, data: &PlotData, size: (u32, u32)) -> Result<(), String> {
    register_font()?;
    let bar = |e: f64| if e.is_finite() { e.abs() } else { 0.0 };
    let marked = || data.markers.iter().flat_map(|m| m.points.iter().flat_map(|&(x, y, e)| [(x, y - bar(e)), (x, y + bar(e))]));
    let points = || data.series.iter().flat_map(|(_, p)| p.iter().copied()).chain(marked()).filter(|(x, y)| x.is_finite() && y.is_finite());
    let (x_range, y_range) = match (range(points().map(|p| p.0)), range(points().map(|p| p.1))) {
        (Some(x), Some(y)) => (x, y),
        _ => return Err(format!("{}: nothing finite to plot", data.title)),
    };
    let fail = |e: &dyn std::fmt::Display| format!("plotting {}: {e}", path.display());
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&data.title, (FONT, 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc(data.x_label.as_str())
        .y_desc(data.y_label.as_str())
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(|e| fail(&e))?;
    for (k, (label, series)) in data.series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let finite: Vec<(f64, f64)> = series.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        chart
            .draw_series(LineSeries::new(finite.iter().copied(), colour.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        if finite.len() <= 60 {
            chart.draw_series(finite.iter().map(|&p| Circle::new(p, 4, colour.filled()))).map_err(|e| fail(&e))?;
        }
    }
    let cap = 0.008 * (x_range.1 - x_range.0);
    for (k, m) in data.markers.iter().enumerate() {
        let colour = if m.warning { RGBColor(0, 0, 0) } else { COLOURS[(data.series.len() + k) % COLOURS.len()] };
        let shown: Vec<(f64, f64, f64)> = m.points.iter().copied().filter(|&(x, y, _)| x.is_finite() && y.is_finite()).collect();
        for &(x, y, e) in shown.iter().filter(|p| bar(p.2) > 0.0) {
            let (lo, hi) = (y - bar(e), y + bar(e));
            let lines = [vec![(x, lo), (x, hi)], vec![(x - cap, lo), (x + cap, lo)], vec![(x - cap, hi), (x + cap, hi)]];
            chart.draw_series(lines.into_iter().map(|l| PathElement::new(l, colour.stroke_width(1)))).map_err(|e| fail(&e))?;
        }
        let style = if m.warning { colour.stroke_width(2) } else { colour.filled() };
        let drawn = if m.warning {
            chart.draw_series(shown.iter().map(|&(x, y, _)| EmptyElement::at((x, y)) + Rectangle::new([(-7, -7), (7, 7)], style)))
        } else {
            chart.draw_series(shown.iter().map(|&(x, y, _)| EmptyElement::at((x, y)) + TriangleMarker::new((0, 0), 6, style)))
        };
        drawn.map_err(|e| fail(&e))?.label(m.label.as_str()).legend(move |(x, y)| Rectangle::new([(x + 5, y - 5), (x + 15, y + 5)], style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

/// A point with a vertical error bar (`y_error`, NaN for none) and a label drawn beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledPoint {
    pub label: String,
    pub x: f64,
    pub y: f64,
    pub y_error: f64,
}

/// Draws labelled points with their error bars (`rbc sweep`: one point per setup) into a
/// `width × height` PNG at `path`.
pub fn labelled_points(path: &Path, title: &str, x_label: &str, y_label: &str, points: &[LabelledPoint], size: (u32, u32)) -> Result<(), String> {
    register_font()?;
    let shown: Vec<&LabelledPoint> = points.iter().filter(|p| p.x.is_finite() && p.y.is_finite()).collect();
    let bar = |p: &LabelledPoint| if p.y_error.is_finite() { p.y_error.abs() } else { 0.0 };
    let (x_range, y_range) = match (range(shown.iter().map(|p| p.x)), range(shown.iter().flat_map(|p| [p.y - bar(p), p.y + bar(p)]))) {
        (Some(x), Some(y)) => (x, y),
        _ => return Err(format!("{title}: nothing finite to plot")),
    };
    // Room on the right for the rightmost point's label.
    let x_range = (x_range.0, x_range.1 + 0.3 * (x_range.1 - x_range.0));
    let fail = |e: &dyn std::fmt::Display| format!("plotting {}: {e}", path.display());
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 22))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(|e| fail(&e))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).label_style((FONT, 15)).axis_desc_style((FONT, 17)).draw().map_err(|e| fail(&e))?;
    let colour = COLOURS[0];
    let cap = 0.01 * (x_range.1 - x_range.0);
    for p in &shown {
        let (lo, hi) = (p.y - bar(p), p.y + bar(p));
        let lines = [vec![(p.x, lo), (p.x, hi)], vec![(p.x - cap, lo), (p.x + cap, lo)], vec![(p.x - cap, hi), (p.x + cap, hi)]];
        chart.draw_series(lines.into_iter().map(|l| PathElement::new(l, colour.stroke_width(1)))).map_err(|e| fail(&e))?;
        chart.draw_series([Circle::new((p.x, p.y), 5, colour.filled())]).map_err(|e| fail(&e))?;
        chart
            .draw_series([EmptyElement::at((p.x, p.y)) + Text::new(p.label.clone(), (8, -18), (FONT, 14).into_font().color(&BLACK))])
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
