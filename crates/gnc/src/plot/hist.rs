//! Histograms: the distribution of one or more samples over shared bins.

use super::axis::{self, Chart};
use super::{PlotError, color};
use plotters::prelude::*;

/// A histogram of one or more named samples on common bins (overlaid, translucent).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Histogram {
    title: String,
    x_label: String,
    bins: usize,
    data: Vec<(String, Vec<f64>)>,
    clip: Option<f64>,
}

/// The shared bins: lower edge, width, and per sample its counts and how many values were
/// above the last edge (counted in the last bin).
struct Binned {
    lo: f64,
    width: f64,
    counts: Vec<Vec<u64>>,
    above: Vec<u64>,
}

impl Histogram {
    /// An empty histogram with `bins` bins (at least 1) of the quantity `x_label` (with its
    /// unit).
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, bins: usize) -> Self {
        Self { title: title.into(), x_label: x_label.into(), bins: bins.max(1), ..Self::default() }
    }
    /// Add a sample; its non-finite values are left out.
    #[must_use]
    pub fn data(mut self, name: impl Into<String>, values: Vec<f64>) -> Self {
        self.data.push((name.into(), values));
        self
    }
    /// End the bins at the `q`-quantile of all values (0 < q ≤ 1) instead of the maximum, so a
    /// few outliers do not squeeze the rest into one bin; the values above it are counted in
    /// the last bin and their number is given in the legend.
    #[must_use]
    pub fn clip_quantile(mut self, q: f64) -> Self {
        self.clip = Some(q);
        self
    }

    fn binned(&self) -> Binned {
        let mut all: Vec<f64> =
            self.data.iter().flat_map(|(_, v)| v.iter().copied()).filter(|v| v.is_finite()).collect();
        all.sort_by(f64::total_cmp);
        let lo = all.first().copied().unwrap_or(0.0);
        let mut hi = all.last().copied().unwrap_or(1.0);
        if let Some(q) = self.clip.filter(|q| *q > 0.0 && *q < 1.0)
            && !all.is_empty()
        {
            hi = all[((all.len() - 1) as f64 * q).round() as usize];
        }
        if hi <= lo {
            hi = lo + lo.abs().max(1.0) * 1e-3;
        }
        let width = (hi - lo) / self.bins as f64;
        let mut counts = Vec::new();
        let mut above = Vec::new();
        for (_, v) in &self.data {
            let mut c = vec![0u64; self.bins];
            let mut a = 0;
            for x in v.iter().filter(|x| x.is_finite()) {
                if *x > hi {
                    a += 1;
                }
                let k = (((x - lo) / width).floor().max(0.0) as usize).min(self.bins - 1);
                c[k] += 1;
            }
            counts.push(c);
            above.push(a);
        }
        Binned { lo, width, counts, above }
    }

    /// The histogram as a standalone SVG document of `width`×`height` px (y axis: count).
    ///
    /// # Errors
    /// [`PlotError`]: a size under 64 px or a backend error.
    pub fn to_svg(&self, width: u32, height: u32) -> Result<String, PlotError> {
        let b = self.binned();
        let top = b.counts.iter().flatten().copied().max().unwrap_or(0).max(1) as f64;
        let x = b.lo..b.lo + b.width * self.bins as f64;
        axis::figure(&self.title, (width, height), (x, 0.0..top * 1.08), (&self.x_label, "count"), |chart| {
            self.draw(chart, &b)
        })
    }

    fn draw(&self, chart: &mut Chart<'_>, b: &Binned) -> Result<(), String> {
        let translucent = self.data.len() > 1;
        for (i, ((name, _), counts)) in self.data.iter().zip(&b.counts).enumerate() {
            let c = color(i);
            let fill = if translucent { c.mix(0.45).filled() } else { c.mix(0.8).filled() };
            let bars = counts.iter().enumerate().filter(|(_, n)| **n > 0).map(|(k, n)| {
                let x0 = b.lo + b.width * k as f64;
                Rectangle::new([(x0, 0.0), (x0 + b.width, *n as f64)], fill)
            });
            let ann = chart.draw_series(bars).map_err(|e| e.to_string())?;
            let label = if b.above[i] > 0 {
                format!("{name} ({} in the last bin are above it)", b.above[i])
            } else {
                name.clone()
            };
            if !label.is_empty() {
                ann.label(label).legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], fill));
            }
        }
        if self.data.iter().any(|(n, _)| !n.is_empty()) { axis::draw_legend(chart) } else { Ok(()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_cover_every_value() {
        let h = Histogram::new("t", "ms", 4)
            .data("a", vec![0.0, 1.0, 2.0, 3.0, 4.0, f64::NAN])
            .data("b", vec![2.0]);
        let b = h.binned();
        assert_eq!(b.counts[0], vec![1, 1, 1, 2], "the maximum falls in the last bin");
        assert_eq!(b.counts[1], vec![0, 0, 1, 0]);
        assert!((b.width - 1.0).abs() < 1e-15);
        let svg = h.to_svg(400, 300).unwrap();
        assert!(svg.matches("<rect").count() >= 5);
    }

    #[test]
    fn clipping_keeps_outliers_in_the_last_bin() {
        let mut v: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        v.push(1000.0);
        let h = Histogram::new("t", "ms", 10).data("x", v).clip_quantile(0.99);
        let b = h.binned();
        assert_eq!(b.counts[0].iter().sum::<u64>(), 101);
        assert_eq!(b.above[0], 1);
        assert!(b.lo + b.width * 10.0 < 2.0);
        assert!(h.to_svg(400, 300).unwrap().contains("above"));
        // No data at all still gives a figure.
        assert!(Histogram::new("e", "x", 5).to_svg(200, 100).is_ok());
    }
}
