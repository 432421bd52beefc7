//! What every figure shares: the SVG document and its font, the axis ranges, the mesh (grid,
//! ticks, axis labels) and the legend. [`LinePlot`](super::LinePlot) and
//! [`Histogram`](super::Histogram) differ only in what they draw inside [`figure`].

use super::PlotError;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;

/// The chart every figure draws on: f64 × f64 Cartesian coordinates on the SVG backend.
pub type Chart<'a> = ChartContext<'a, SVGBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Font size of the title, px.
pub const TITLE_PX: u32 = 15;
/// Font size of tick and axis labels, px.
pub const LABEL_PX: u32 = 12;

/// A tick label: `0`, up to four decimals without trailing zeros, or scientific notation
/// outside [1e-3, 1e4).
pub fn fmt_tick(t: f64) -> String {
    if t == 0.0 || t.abs() < 1e-300 {
        "0".into()
    } else if t.abs() >= 1e4 || t.abs() < 1e-3 {
        format!("{t:.1e}")
    } else {
        let s = format!("{t:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The range covering the finite values of `v`, widened to a non-empty interval (±50 % of
/// the magnitude, at least ±0.5, for a constant) and padded by `pad` of its width on both
/// sides; `0..1` when no value is finite.
pub fn span(v: impl IntoIterator<Item = f64>, pad: f64) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.into_iter().filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    if hi <= lo {
        let d = (lo.abs() * 0.5).max(0.5);
        return lo - d..hi + d;
    }
    let p = pad * (hi - lo);
    lo - p..hi + p
}

/// Draw the grid, the ticks (formatted by [`fmt_tick`]) and the axis labels.
///
/// # Errors
/// A backend error, as text.
pub fn draw_mesh(chart: &mut Chart<'_>, x_label: &str, y_label: &str) -> Result<(), String> {
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(8)
        .y_labels(7)
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| fmt_tick(*v))
        .label_style(("sans-serif", LABEL_PX))
        .axis_desc_style(("sans-serif", LABEL_PX + 1))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(|e| e.to_string())
}

/// Draw the legend of the labelled series, in the upper right corner on a translucent box.
///
/// # Errors
/// A backend error, as text.
pub fn draw_legend(chart: &mut Chart<'_>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .label_font(("sans-serif", LABEL_PX))
        .draw()
        .map_err(|e| e.to_string())
}

/// One SVG document of `width`×`height` px: white background, `title` on top, axes over
/// `x`×`y` with their mesh, then `body` draws the data (and the legend if it wants one).
///
/// # Errors
/// [`PlotError`] naming the title: no usable font, a zero size, or a backend error.
pub fn figure(
    title: &str,
    (width, height): (u32, u32),
    (x, y): (Range<f64>, Range<f64>),
    (x_label, y_label): (&str, &str),
    body: impl FnOnce(&mut Chart<'_>) -> Result<(), String>,
) -> Result<String, PlotError> {
    let err = |e: String| PlotError::new(title, e);
    super::ensure_font().map_err(err)?;
    if width < 64 || height < 64 {
        return Err(err(format!("size {width}×{height} px: at least 64×64 px")));
    }
    let mut svg = String::new();
    {
        let root: DrawingArea<SVGBackend<'_>, Shift> =
            SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut chart: Chart<'_> = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", TITLE_PX))
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x, y)
            .map_err(|e| err(e.to_string()))?;
        draw_mesh(&mut chart, x_label, y_label).map_err(err)?;
        body(&mut chart).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_and_spans() {
        assert_eq!(fmt_tick(0.0), "0");
        assert_eq!(fmt_tick(0.25), "0.25");
        assert_eq!(fmt_tick(3.0), "3");
        assert_eq!(fmt_tick(2.0e-5), "2.0e-5");
        assert_eq!(fmt_tick(12345.0), "1.2e4");
        assert_eq!(span([1.0, 3.0, f64::NAN], 0.0), 1.0..3.0);
        assert_eq!(span([2.0, 2.0], 0.0), 1.0..3.0);
        assert_eq!(span([f64::NAN], 0.0), 0.0..1.0);
        let r = span([0.0, 10.0], 0.05);
        assert!((r.start + 0.5).abs() < 1e-12 && (r.end - 10.5).abs() < 1e-12);
    }
}
