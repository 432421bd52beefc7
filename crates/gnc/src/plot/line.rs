//! Line plots: one or more (x, y) series over shared axes.

use super::axis::{self, Chart};
use super::{PlotError, color};
use plotters::prelude::*;
use std::ops::Range;

/// One line of a [`LinePlot`].
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub name: String,
    /// Abscissae, in the plot's x unit.
    pub x: Vec<f64>,
    /// Ordinates, in the plot's y unit; a non-finite point breaks the line.
    pub y: Vec<f64>,
    /// Drawn dashed (e.g. ±3σ bounds).
    pub dashed: bool,
    /// Palette colour index ([`super::PALETTE`]); `None`: the series' position.
    pub color: Option<usize>,
    /// Line width, px (default 2).
    pub width: u32,
}

impl Series {
    /// A solid series of width 2 px.
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self { name: name.into(), x, y, dashed: false, color: None, width: 2 }
    }
    /// Draw dashed.
    #[must_use]
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
    /// Use palette colour `i`.
    #[must_use]
    pub fn color(mut self, i: usize) -> Self {
        self.color = Some(i);
        self
    }
    /// Line width, px.
    #[must_use]
    pub fn width(mut self, px: u32) -> Self {
        self.width = px;
        self
    }

    /// The runs of consecutive finite points.
    fn segments(&self) -> Vec<Vec<(f64, f64)>> {
        let mut out = vec![Vec::new()];
        for (x, y) in self.x.iter().zip(&self.y) {
            if x.is_finite() && y.is_finite() {
                out.last_mut().expect("one").push((*x, *y));
            } else if !out.last().expect("one").is_empty() {
                out.push(Vec::new());
            }
        }
        out.retain(|s| !s.is_empty());
        out
    }
}

/// A line plot: title, axis labels (with units) and series.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinePlot {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    x_range: Option<Range<f64>>,
    y_range: Option<Range<f64>>,
}

impl LinePlot {
    /// An empty plot.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Self::default() }
    }
    /// Add a series.
    #[must_use]
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    /// Fix the x range (default: the data's, exactly).
    #[must_use]
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some(lo..hi);
        self
    }
    /// Fix the y range (default: the data's, padded by 5 %).
    #[must_use]
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some(lo..hi);
        self
    }

    /// The plot as a standalone SVG document of `width`×`height` px.
    ///
    /// # Errors
    /// [`PlotError`]: a size under 64 px, a fixed range that is empty or not finite, or a
    /// backend error.
    pub fn to_svg(&self, width: u32, height: u32) -> Result<String, PlotError> {
        let valid = |r: &Range<f64>| r.start.is_finite() && r.end.is_finite() && r.start < r.end;
        for r in [&self.x_range, &self.y_range].into_iter().flatten() {
            if !valid(r) {
                return Err(PlotError::new(&self.title, format!("axis range {r:?} is empty or not finite")));
            }
        }
        let finite = |s: &Series| {
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (*x, *y))
                .collect::<Vec<_>>()
        };
        let pts: Vec<(f64, f64)> = self.series.iter().flat_map(finite).collect::<Vec<_>>();
        let x = self.x_range.clone().unwrap_or_else(|| axis::span(pts.iter().map(|p| p.0), 0.0));
        let y = self.y_range.clone().unwrap_or_else(|| axis::span(pts.iter().map(|p| p.1), 0.05));
        axis::figure(&self.title, (width, height), (x, y), (&self.x_label, &self.y_label), |chart| {
            self.draw(chart)
        })
    }

    fn draw(&self, chart: &mut Chart<'_>) -> Result<(), String> {
        let mut labelled = false;
        for (i, s) in self.series.iter().enumerate() {
            let style = color(s.color.unwrap_or(i)).stroke_width(s.width);
            for (k, seg) in s.segments().into_iter().enumerate() {
                let ann = if s.dashed {
                    chart.draw_series(DashedLineSeries::new(seg, 6, 4, style))
                } else {
                    chart.draw_series(LineSeries::new(seg, style))
                }
                .map_err(|e| e.to_string())?;
                if k == 0 && !s.name.is_empty() {
                    labelled = true;
                    ann.label(s.name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
                }
            }
        }
        if labelled { axis::draw_legend(chart) } else { Ok(()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn polylines(svg: &str) -> usize {
        svg.matches("<polyline").count() + svg.matches("<path").count()
    }

    #[test]
    fn series_are_drawn_and_text_escaped() {
        let x: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let svg = LinePlot::new("a < b & c", "t (s)", "err")
            .series(Series::new("sin", x.clone(), x.iter().map(|v| v.sin()).collect()))
            .series(Series::new("+3σ", x.clone(), vec![0.5; 50]).dashed().color(5))
            .to_svg(640, 360)
            .unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("a &lt; b &amp; c"), "title escaped");
        assert!(svg.contains("sin") && svg.contains("+3σ"), "legend entries");
        assert!(polylines(&svg) >= 2);
        // Same data, same bytes.
        let again = LinePlot::new("a < b & c", "t (s)", "err")
            .series(Series::new("sin", x.clone(), x.iter().map(|v| v.sin()).collect()))
            .series(Series::new("+3σ", x.clone(), vec![0.5; 50]).dashed().color(5))
            .to_svg(640, 360)
            .unwrap();
        assert_eq!(svg, again);
    }

    #[test]
    fn non_finite_points_break_the_line() {
        let s = Series::new("k", vec![0.0, 1.0, 2.0, 3.0, 4.0], vec![0.0, 1.0, f64::NAN, 3.0, 4.0]);
        assert_eq!(s.segments(), vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0), (4.0, 4.0)]]);
        let svg = LinePlot::new("gap", "x", "y").series(s).to_svg(300, 200).unwrap();
        assert!(!svg.contains("NaN"));
    }

    #[test]
    fn empty_constant_and_bad_input() {
        assert!(LinePlot::new("e", "x", "y").to_svg(200, 100).is_ok());
        let one = LinePlot::new("c", "x", "y").series(Series::new("k", vec![1.0], vec![2.0]));
        assert!(one.to_svg(200, 100).is_ok());
        let e = LinePlot::new("r", "x", "y").x_range(1.0, 1.0).to_svg(200, 100).unwrap_err();
        assert!(e.to_string().contains("plot `r`") && e.message.contains("empty"), "{e}");
        assert!(LinePlot::new("s", "x", "y").to_svg(10, 10).is_err());
    }
}
