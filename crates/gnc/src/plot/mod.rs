//! Figures as SVG text, drawn with plotters' SVG backend: line plots ([`LinePlot`]) and
//! histograms ([`Histogram`]) that share one axis, grid and legend style ([`axis`]).
//!
//! Every crate's figures (the tether scenarios' panels, the report of `gnc run`) go through
//! this module, so they look alike. Text is measured with DejaVu Sans, embedded in the binary
//! and registered with plotters on first use: no system font or font library is needed, and
//! the output depends only on the data (same data → same bytes). Browsers draw the labels
//! with their own sans-serif face.
//!
//! ```
//! use gnc::plot::{Histogram, LinePlot, Series};
//! let t: Vec<f64> = (0..100).map(|i| 0.1 * i as f64).collect();
//! let svg = LinePlot::new("θ", "t (s)", "rad")
//!     .series(Series::new("truth", t.clone(), t.iter().map(|v| v.sin()).collect()))
//!     .series(Series::new("estimate", t.clone(), t.iter().map(|v| 0.9 * v.sin()).collect()).dashed())
//!     .to_svg(640, 360)
//!     .unwrap();
//! assert!(svg.starts_with("<svg") && svg.contains("truth"));
//! let hist = Histogram::new("solve time", "ms", 20)
//!     .data("N = 32", vec![1.0, 1.2, 1.1, 3.0])
//!     .to_svg(640, 360)
//!     .unwrap();
//! assert!(hist.contains("<rect"));
//! ```

pub mod axis;
mod hist;
mod line;

pub use hist::Histogram;
pub use line::{LinePlot, Series};

/// Why a figure could not be drawn (a plotters backend or layout error, as text).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("plot `{title}`: {message}")]
pub struct PlotError {
    /// The figure's title.
    pub title: String,
    /// What went wrong.
    pub message: String,
}

impl PlotError {
    pub(crate) fn new(title: &str, e: impl std::fmt::Display) -> Self {
        Self { title: title.to_string(), message: e.to_string() }
    }
}

/// The series colours, in order (RGB): blue, red, green, orange, purple, grey, brown, pink,
/// olive, cyan.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (127, 127, 127),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
];

/// Palette colour `i` (wrapping).
pub fn color(i: usize) -> plotters::style::RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    plotters::style::RGBColor(r, g, b)
}

/// Register DejaVu Sans (from the `dejavu` crate; Bitstream Vera licence, permissive) under the
/// family `sans-serif`, once per process. Without a registered font plotters refuses to lay
/// out any text (`FontUnavailable`).
pub(crate) fn ensure_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(
                "sans-serif",
                plotters::style::FontStyle::Normal,
                dejavu::sans::regular(),
            )
            .map_err(|_| "the embedded DejaVu Sans font does not parse".to_string())
        })
        .clone()
}
