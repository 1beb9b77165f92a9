//! Figure descriptions: what plugins want drawn, independent of how.
//!
//! Plugins return [`Figure`]s (a costmap with paths, a novelty map, a
//! trajectory chart); [`crate::report::render`] draws them as PNG (and SVG
//! for charts). Keeping them as data lets tests check what is drawn and lets
//! `alfd report` redraw charts from saved numbers.

use crate::grid::{Cell, Grid};

/// An RGB colour.
pub type Rgb = [u8; 3];

/// A colour map for scalar rasters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorMap {
    /// Perceptually uniform dark-blue → yellow (costs, novelty).
    Viridis,
    /// Black → red → yellow → white (uncertainty).
    Inferno,
    /// Grey levels.
    Gray,
}

/// The raster of a map figure.
#[derive(Debug, Clone, PartialEq)]
pub enum MapLayer {
    /// Scalar values drawn through a colour map, with a colour bar.
    Scalar {
        /// The values (non-finite cells are drawn black).
        values: Grid<f64>,
        /// The colour map.
        colormap: ColorMap,
        /// Colour by `ln(value)` (costs span orders of magnitude).
        log: bool,
        /// Label of the colour bar.
        label: String,
    },
    /// A colour image (imagery composite, terrain classes).
    Rgb(Grid<Rgb>),
}

/// A polyline drawn over a map.
#[derive(Debug, Clone, PartialEq)]
pub struct PathOverlay {
    /// The cells, in order.
    pub cells: Vec<Cell>,
    /// Line colour.
    pub color: Rgb,
    /// Mark the two ends (start: circle, goal: square).
    pub endpoints: bool,
}

/// A raster with paths drawn on it.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFigure {
    /// File stem, e.g. `learned_cost`.
    pub name: String,
    /// Title drawn above the map.
    pub title: String,
    /// The raster.
    pub layer: MapLayer,
    /// Paths over it.
    pub paths: Vec<PathOverlay>,
    /// Legend entries `(colour, text)`.
    pub legend: Vec<(Rgb, String)>,
}

/// How a chart series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A line through the points.
    Line,
    /// A dashed line.
    Dashed,
    /// Unconnected dots (small and translucent when there are many: scatter clouds).
    Points,
    /// Large outlined dots drawn over everything else (cluster centres, highlights).
    Markers,
}

/// One series of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Optional symmetric error bar half-widths, one per point.
    pub err: Option<Vec<f64>>,
    /// Colour; `None` picks from the palette by series index.
    pub color: Option<Rgb>,
    /// Line or points.
    pub style: SeriesStyle,
}

impl Series {
    /// A line series.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self { label: label.into(), x, y, err: None, color: None, style: SeriesStyle::Line }
    }
    /// A point series.
    pub fn points(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self { style: SeriesStyle::Points, ..Self::line(label, x, y) }
    }
    /// A series of large outlined markers.
    pub fn markers(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self { style: SeriesStyle::Markers, ..Self::line(label, x, y) }
    }
    /// With error bars.
    pub fn with_err(mut self, err: Vec<f64>) -> Self {
        self.err = Some(err);
        self
    }
    /// With a fixed colour.
    pub fn with_color(mut self, color: Rgb) -> Self {
        self.color = Some(color);
        self
    }
    /// With a style.
    pub fn with_style(mut self, style: SeriesStyle) -> Self {
        self.style = style;
        self
    }
}

/// One panel (axes) of a chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// Vertical marker lines (change points, ...).
    pub vlines: Vec<f64>,
    /// Shaded x ranges (segments, ...).
    pub spans: Vec<(f64, f64)>,
    /// Equal scale on both axes (end-effector paths, handwriting).
    pub equal_aspect: bool,
    /// Optional fixed y range.
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    /// An equal-aspect panel of the plane spanned by coordinates `a` and `b`
    /// (0 = x, 1 = y, 2 = z) of 3-D points in metres, e.g. a top view (0, 1)
    /// of an end-effector path; fill it with [`project`]ed series.
    pub fn projection(title: impl Into<String>, a: usize, b: usize) -> Self {
        const AXIS: [&str; 3] = ["x (m)", "y (m)", "z (m)"];
        Self {
            title: title.into(),
            x_label: AXIS[a % 3].into(),
            y_label: AXIS[b % 3].into(),
            equal_aspect: true,
            ..Self::default()
        }
    }
}

/// Coordinates `a` and `b` of 3-D points as the x and y of a series.
pub fn project(points: &[[f64; 3]], a: usize, b: usize) -> (Vec<f64>, Vec<f64>) {
    (points.iter().map(|p| p[a % 3]).collect(), points.iter().map(|p| p[b % 3]).collect())
}

/// A chart of one or more panels in a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartFigure {
    /// File stem.
    pub name: String,
    /// Overall title.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

/// Something to draw.
#[derive(Debug, Clone, PartialEq)]
pub enum Figure {
    /// A raster with overlays (PNG).
    Map(MapFigure),
    /// Line/point charts (PNG and SVG).
    Chart(ChartFigure),
}

impl Figure {
    /// The values of a scalar map (what `output.rasters` saves as `.npy`);
    /// `None` for colour images and charts.
    pub fn raster(&self) -> Option<&Grid<f64>> {
        match self {
            Figure::Map(MapFigure { layer: MapLayer::Scalar { values, .. }, .. }) => Some(values),
            _ => None,
        }
    }
    /// The figure's file stem.
    pub fn name(&self) -> &str {
        match self {
            Figure::Map(m) => &m.name,
            Figure::Chart(c) => &c.name,
        }
    }
    /// The same figure under another file stem.
    pub fn renamed(mut self, name: String) -> Self {
        match &mut self {
            Figure::Map(m) => m.name = name,
            Figure::Chart(c) => c.name = name,
        }
        self
    }
}

/// A categorical palette (Tableau 10), for arms and paths.
pub const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];
