//! Drawing [`Figure`]s: maps as PNG, charts as PNG and SVG.
//!
//! Text uses the embedded DejaVu Sans font, so figures look the same on every
//! machine and need no system fonts. Rendering is deterministic: the same
//! figure gives the same bytes.

use crate::error::Error;
use crate::figure::{ChartFigure, ColorMap, Figure, MapFigure, MapLayer, PALETTE, Panel, Rgb, SeriesStyle};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::sync::Once;

static FONTS: Once = Once::new();

fn fonts() {
    FONTS.call_once(|| {
        // Registration only fails for bytes that are not a font; these are
        // the crate's own embedded DejaVu files.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

fn render_err(name: &str, e: impl std::fmt::Display) -> Error {
    Error::Render { name: name.to_string(), message: e.to_string() }
}

/// Renders a figure: `(extension, bytes)` pairs (`png`, and `svg` for charts).
pub fn render(fig: &Figure) -> Result<Vec<(&'static str, Vec<u8>)>, Error> {
    fonts();
    match fig {
        Figure::Map(m) => Ok(vec![("png", render_map(m)?)]),
        Figure::Chart(c) => Ok(vec![("png", chart_png(c)?), ("svg", chart_svg(c)?.into_bytes())]),
    }
}

/// A colour map evaluated at `t ∈ [0, 1]`.
pub fn colormap(map: ColorMap, t: f64) -> Rgb {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let stops: &[(f64, Rgb)] = match map {
        ColorMap::Viridis => &[
            (0.0, [68, 1, 84]),
            (0.125, [71, 44, 122]),
            (0.25, [59, 81, 139]),
            (0.375, [44, 113, 142]),
            (0.5, [33, 144, 141]),
            (0.625, [39, 173, 129]),
            (0.75, [92, 200, 99]),
            (0.875, [170, 220, 50]),
            (1.0, [253, 231, 37]),
        ],
        ColorMap::Inferno => &[
            (0.0, [0, 0, 4]),
            (0.125, [31, 12, 72]),
            (0.25, [85, 15, 109]),
            (0.375, [136, 34, 106]),
            (0.5, [186, 54, 85]),
            (0.625, [227, 89, 51]),
            (0.75, [249, 140, 10]),
            (0.875, [249, 201, 50]),
            (1.0, [252, 255, 164]),
        ],
        ColorMap::Gray => &[(0.0, [0, 0, 0]), (1.0, [255, 255, 255])],
    };
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
            let mut out = [0u8; 3];
            for k in 0..3 {
                out[k] = (f64::from(c0[k]) + u * (f64::from(c1[k]) - f64::from(c0[k]))).round() as u8;
            }
            return out;
        }
    }
    stops[stops.len() - 1].1
}

/// Value range for colouring: 1st to 99th percentile of the finite values.
fn robust_range(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_by(f64::total_cmp);
    let lo = v[v.len() / 100];
    let hi = v[v.len() - 1 - v.len() / 100];
    if hi > lo { (lo, hi) } else { (lo, lo + 1.0) }
}

fn encode_png(buf: Vec<u8>, w: u32, h: u32, name: &str) -> Result<Vec<u8>, Error> {
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| render_err(name, "buffer size"))?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png).map_err(|e| render_err(name, e))?;
    Ok(out.into_inner())
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn render_map(m: &MapFigure) -> Result<Vec<u8>, Error> {
    let (rows, cols) = match &m.layer {
        MapLayer::Scalar { values, .. } => (values.shape().rows, values.shape().cols),
        MapLayer::Rgb(g) => (g.shape().rows, g.shape().cols),
    };
    // Upscale small grids so paths and labels stay readable.
    let scale = (512 / rows.max(cols).max(1)).max(1);
    let (mw, mh) = (cols * scale, rows * scale);
    let top = 36usize;
    let bar_w = if matches!(m.layer, MapLayer::Scalar { .. }) { 110 } else { 10 };
    let (x0, y0) = (10usize, top);
    let w = x0 + mw + bar_w;
    // Legend entries flow left to right and wrap onto further rows.
    let entry_w = |text: &str| 30 + 8 * text.chars().count();
    let mut legend_pos = Vec::with_capacity(m.legend.len());
    let (mut lx, mut lrow) = (x0, 0usize);
    for (_, text) in &m.legend {
        if lx > x0 && lx + entry_w(text) > w {
            lx = x0;
            lrow += 1;
        }
        legend_pos.push((lx, lrow));
        lx += entry_w(text);
    }
    let legend_h = if m.legend.is_empty() { 8 } else { 28 + 20 * lrow };
    let h = y0 + mh + legend_h;
    let mut buf = vec![255u8; w * h * 3];

    // Blit the raster directly: one colour per cell, `scale`² pixels.
    let mut bar: Option<(f64, f64, ColorMap, bool, String)> = None;
    let color_of: Box<dyn Fn(usize) -> Rgb> = match &m.layer {
        MapLayer::Scalar { values, colormap: cm, log, label } => {
            let tr = |v: f64| if *log { v.ln() } else { v };
            let tv: Vec<f64> = values.as_slice().iter().map(|&v| tr(v)).collect();
            let (lo, hi) = robust_range(&tv);
            bar = Some((lo, hi, *cm, *log, label.clone()));
            let cm = *cm;
            Box::new(move |i| if tv[i].is_finite() { colormap(cm, (tv[i] - lo) / (hi - lo)) } else { [0, 0, 0] })
        }
        MapLayer::Rgb(g) => {
            let g = g.as_slice().to_vec();
            Box::new(move |i| g[i])
        }
    };
    for r in 0..rows {
        for c in 0..cols {
            let px = color_of(r * cols + c);
            for dy in 0..scale {
                let row = y0 + r * scale + dy;
                let start = (row * w + x0 + c * scale) * 3;
                for dx in 0..scale {
                    buf[start + dx * 3..start + dx * 3 + 3].copy_from_slice(&px);
                }
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
        let e = |x| render_err(&m.name, x);
        root.draw(&Text::new(m.title.clone(), (x0 as i32, 8), ("sans-serif", 18).into_font().color(&BLACK)))
            .map_err(e)?;
        let to_px = |cell: &crate::grid::Cell| {
            (
                (x0 as f64 + (f64::from(cell.col) + 0.5) * scale as f64) as i32,
                (y0 as f64 + (f64::from(cell.row) + 0.5) * scale as f64) as i32,
            )
        };
        let stroke = if mw >= 900 { 3 } else { 2 };
        for p in &m.paths {
            if p.cells.is_empty() {
                continue;
            }
            let color = rgb(p.color);
            let pts: Vec<(i32, i32)> = p.cells.iter().map(to_px).collect();
            root.draw(&PathElement::new(pts.clone(), color.stroke_width(stroke)))
                .map_err(|x| render_err(&m.name, x))?;
            if p.endpoints {
                let (s, g) = (pts[0], pts[pts.len() - 1]);
                root.draw(&Circle::new(s, 5, color.filled())).map_err(|x| render_err(&m.name, x))?;
                root.draw(&Circle::new(s, 5, BLACK.stroke_width(1))).map_err(|x| render_err(&m.name, x))?;
                root.draw(&Rectangle::new([(g.0 - 4, g.1 - 4), (g.0 + 4, g.1 + 4)], color.filled()))
                    .map_err(|x| render_err(&m.name, x))?;
                root.draw(&Rectangle::new([(g.0 - 4, g.1 - 4), (g.0 + 4, g.1 + 4)], BLACK.stroke_width(1)))
                    .map_err(|x| render_err(&m.name, x))?;
            }
        }
        if let Some((lo, hi, cm, log, label)) = bar {
            let bx = (x0 + mw + 12) as i32;
            let (by0, by1) = (y0 as i32 + 20, (y0 + mh) as i32 - 10);
            let steps = (by1 - by0).max(1);
            for k in 0..steps {
                let t = 1.0 - f64::from(k) / f64::from(steps);
                let c = colormap(cm, t);
                root.draw(&Rectangle::new([(bx, by0 + k), (bx + 18, by0 + k + 1)], rgb(c).filled()))
                    .map_err(|x| render_err(&m.name, x))?;
            }
            let fmt = |v: f64| {
                let v = if log { v.exp() } else { v };
                format_tick(v)
            };
            let font = ("sans-serif", 13).into_font().color(&BLACK);
            for (t, v) in [(0.0, hi), (0.5, 0.5 * (lo + hi)), (1.0, lo)] {
                let y = by0 + (t * f64::from(steps)) as i32 - 6;
                root.draw(&Text::new(fmt(v), (bx + 22, y), font.clone())).map_err(|x| render_err(&m.name, x))?;
            }
            root.draw(&Text::new(label, (bx - 2, y0 as i32 + 2), font)).map_err(|x| render_err(&m.name, x))?;
        }
        for ((c, text), &(lx, lrow)) in m.legend.iter().zip(&legend_pos) {
            let (lx, ly) = (lx as i32, (y0 + mh + 8 + 20 * lrow) as i32);
            root.draw(&Rectangle::new([(lx, ly + 2), (lx + 14, ly + 14)], rgb(*c).filled()))
                .map_err(|x| render_err(&m.name, x))?;
            root.draw(&Text::new(text.clone(), (lx + 18, ly), ("sans-serif", 14).into_font().color(&BLACK)))
                .map_err(|x| render_err(&m.name, x))?;
        }
        root.present().map_err(|x| render_err(&m.name, x))?;
    }
    encode_png(buf, w as u32, h as u32, &m.name)
}

/// Short tick labels: 3 significant digits, scientific outside [1e-3, 1e5).
/// Magnitudes below 1e-12 are shown as 0: a tick at `lo + k·step` that
/// should be 0 comes out as ±1e-17 or so.
pub fn format_tick(v: f64) -> String {
    format_tick_in(v, 0.0)
}

/// Like [`format_tick`], on an axis spanning `span`: enough decimals that
/// ticks about a tenth of the span apart get distinct labels (1.205 and
/// 1.21 on an axis from 1.17 to 1.21, not 1.21 twice).
pub fn format_tick_in(v: f64, span: f64) -> String {
    if v.abs() < 1e-12 || (span > 0.0 && v.abs() < span * 1e-9) {
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    let needed = if span > 0.0 && span.is_finite() { (-(span / 10.0).log10()).ceil().max(0.0) as usize } else { 0 };
    let digits = digits.max(needed).min(9);
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

const PANEL_W: u32 = 640;
const PANEL_H: u32 = 420;

fn chart_size(c: &ChartFigure) -> (u32, u32) {
    let cols = c.columns.clamp(1, c.panels.len().max(1)) as u32;
    let rows = (c.panels.len() as u32).div_ceil(cols).max(1);
    (PANEL_W * cols, PANEL_H * rows + 40)
}

fn chart_png(c: &ChartFigure) -> Result<Vec<u8>, Error> {
    let (w, h) = chart_size(c);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_chart(&root, c)?;
        root.present().map_err(|e| render_err(&c.name, e))?;
    }
    encode_png(buf, w, h, &c.name)
}

fn chart_svg(c: &ChartFigure) -> Result<String, Error> {
    let (w, h) = chart_size(c);
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        draw_chart(&root, c)?;
        root.present().map_err(|e| render_err(&c.name, e))?;
    }
    Ok(s)
}

fn draw_chart<DB: DrawingBackend>(root: &DrawingArea<DB, plotters::coord::Shift>, c: &ChartFigure) -> Result<(), Error>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| render_err(&c.name, x);
    root.fill(&WHITE).map_err(e)?;
    let (title_area, body) = root.split_vertically(40);
    // the largest size up to 20 px at which the title fits the figure's width
    let room = title_area.dim_in_pixel().0.saturating_sub(24);
    let size = (11..=20)
        .rev()
        .find(|&s| {
            let font = ("sans-serif", s).into_font().style(FontStyle::Bold).color(&BLACK);
            title_area.estimate_text_size(&c.title, &font).is_ok_and(|(w, _)| w <= room)
        })
        .unwrap_or(11);
    title_area
        .draw(&Text::new(
            c.title.clone(),
            (12, 10),
            ("sans-serif", size).into_font().style(FontStyle::Bold).color(&BLACK),
        ))
        .map_err(e)?;
    let cols = c.columns.clamp(1, c.panels.len().max(1));
    let rows = c.panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    for (panel, area) in c.panels.iter().zip(areas.iter()) {
        draw_panel(area, panel, &c.name)?;
    }
    Ok(())
}

fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi <= lo {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        return (lo - d, hi + d);
    }
    let d = (hi - lo) * frac;
    (lo - d, hi + d)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
    name: &str,
) -> Result<(), Error>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| render_err(name, x);
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &p.series {
        for (i, (&x, &y)) in s.x.iter().zip(&s.y).enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let err = s.err.as_ref().and_then(|e| e.get(i)).copied().filter(|v| v.is_finite()).unwrap_or(0.0);
            xs = (xs.0.min(x), xs.1.max(x));
            ys = (ys.0.min(y - err), ys.1.max(y + err));
        }
    }
    for &v in &p.vlines {
        xs = (xs.0.min(v), xs.1.max(v));
    }
    let (mut x0, mut x1) = padded(xs.0, xs.1, 0.03);
    let (mut y0, mut y1) = p.y_range.unwrap_or_else(|| padded(ys.0, ys.1, 0.08));
    if p.equal_aspect {
        // Same data units per pixel on both axes (roughly: plot area aspect).
        let (pw, ph) = area.dim_in_pixel();
        let aspect = f64::from(pw.saturating_sub(80).max(1)) / f64::from(ph.saturating_sub(70).max(1));
        let (dx, dy) = (x1 - x0, y1 - y0);
        if dx / dy < aspect {
            let nd = dy * aspect;
            let m = 0.5 * (x0 + x1);
            (x0, x1) = (m - 0.5 * nd, m + 0.5 * nd);
        } else {
            let nd = dx / aspect;
            let m = 0.5 * (y0 + y1);
            (y0, y1) = (m - 0.5 * nd, m + 0.5 * nd);
        }
    }
    let mut chart = ChartBuilder::on(area)
        .caption(p.title.clone(), ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.clone())
        .y_desc(p.y_label.clone())
        .x_label_formatter(&|v| format_tick_in(*v, x1 - x0))
        .y_label_formatter(&|v| format_tick_in(*v, y1 - y0))
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for &(a, b) in &p.spans {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                RGBColor(200, 200, 200).mix(0.35).filled(),
            )))
            .map_err(e)?;
    }
    for &v in &p.vlines {
        chart
            .draw_series(DashedLineSeries::new(vec![(v, y0), (v, y1)], 6, 4, RGBColor(90, 90, 90).stroke_width(1)))
            .map_err(e)?;
    }
    let mut labelled = false;
    for (k, s) in p.series.iter().enumerate() {
        let color = rgb(s.color.unwrap_or(PALETTE[k % PALETTE.len()]));
        let pts: Vec<(f64, f64)> =
            s.x.iter().zip(&s.y).map(|(&x, &y)| (x, y)).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        let anno = match s.style {
            SeriesStyle::Line => chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2))).map_err(e)?,
            SeriesStyle::Dashed => {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, color.stroke_width(2))).map_err(e)?
            }
            SeriesStyle::Points if pts.len() > 500 => {
                // a scatter cloud: small translucent dots keep its density visible
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 2, color.mix(0.45).filled()))).map_err(e)?
            }
            SeriesStyle::Points => {
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled()))).map_err(e)?
            }
            SeriesStyle::Markers => {
                let outline = if color.0 as u32 + color.1 as u32 + color.2 as u32 > 384 { BLACK } else { WHITE };
                chart
                    .draw_series(pts.iter().map(|&p| {
                        EmptyElement::at(p)
                            + Circle::new((0, 0), 6, color.filled())
                            + Circle::new((0, 0), 6, outline.stroke_width(2))
                    }))
                    .map_err(e)?
            }
        };
        if !s.label.is_empty() {
            labelled = true;
            anno.label(s.label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
        }
        if let Some(err) = &s.err {
            let bars: Vec<_> =
                s.x.iter()
                    .zip(&s.y)
                    .zip(err)
                    .filter(|((x, y), e)| x.is_finite() && y.is_finite() && e.is_finite())
                    .map(|((&x, &y), &d)| ErrorBar::new_vertical(x, y - d, y, y + d, color.stroke_width(1), 8))
                    .collect();
            chart.draw_series(bars).map_err(e)?;
        }
        if s.style == SeriesStyle::Line && pts.len() <= 40 {
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled()))).map_err(e)?;
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figure::{PathOverlay, Series};
    use crate::grid::{Cell, Grid, Shape};

    #[test]
    fn colormap_ends() {
        assert_eq!(colormap(ColorMap::Gray, 0.0), [0, 0, 0]);
        assert_eq!(colormap(ColorMap::Gray, 1.0), [255, 255, 255]);
        assert_eq!(colormap(ColorMap::Viridis, f64::NAN), colormap(ColorMap::Viridis, 0.0));
    }

    #[test]
    fn tick_format() {
        assert_eq!(format_tick(1.2345), "1.23");
        assert_eq!(format_tick(250.0), "250");
        assert_eq!(format_tick(0.5), "0.5");
        assert_eq!(format_tick(123456.0), "1.23e5");
        assert_eq!(format_tick(-1.3877787807814457e-17), "0");
        assert_eq!(format_tick(0.0), "0");
        // on a narrow axis, neighbouring ticks stay distinct
        assert_eq!(format_tick_in(1.205, 0.04), "1.205");
        assert_eq!(format_tick_in(1.21, 0.04), "1.21");
        assert_ne!(format_tick_in(1.195, 0.04), format_tick_in(1.19, 0.04));
        assert_eq!(format_tick_in(250.0, 400.0), "250");
    }

    #[test]
    fn long_legends_wrap_onto_more_rows() {
        let map = |n: usize| {
            Figure::Map(MapFigure {
                name: "m".into(),
                title: "t".into(),
                layer: MapLayer::Rgb(Grid::filled(Shape::new(64, 64), [0, 0, 0])),
                paths: Vec::new(),
                legend: (0..n).map(|i| ([255, 0, 0], format!("terrain class {i}"))).collect(),
            })
        };
        let height = |n: usize| {
            let png = render(&map(n)).unwrap().remove(0).1;
            image::load_from_memory(&png).unwrap().height()
        };
        assert_eq!(height(1), height(2));
        assert!(height(12) >= height(1) + 3 * 20, "{} vs {}", height(12), height(1));
    }

    #[test]
    fn scatter_clouds_and_markers_render() {
        let n = 800;
        let x: Vec<f64> = (0..n).map(|i| f64::from(i) * 0.01).collect();
        let y: Vec<f64> = x.iter().map(|v| (v * 3.0).sin()).collect();
        let c = Figure::Chart(ChartFigure {
            name: "s".into(),
            title: "scatter".into(),
            panels: vec![Panel {
                series: vec![
                    Series::points("cloud", x, y),
                    Series::markers("centres", vec![1.0, 4.0], vec![0.0, 0.5]).with_color([20, 20, 20]),
                ],
                ..Panel::default()
            }],
            columns: 1,
        });
        let out = render(&c).unwrap();
        assert_eq!(out, render(&c).unwrap());
        let svg = String::from_utf8(out[1].1.clone()).unwrap();
        // 800 cloud dots + 2 markers of two circles each (+ the legend's swatches are rectangles)
        assert!(svg.matches("<circle").count() >= n as usize + 4, "{}", svg.matches("<circle").count());
    }

    #[test]
    fn map_and_chart_render_deterministically() {
        let values = Grid::from_fn(Shape::new(16, 20), |c| f64::from(c.row + c.col) + 1.0);
        let m = Figure::Map(MapFigure {
            name: "m".into(),
            title: "test map".into(),
            layer: MapLayer::Scalar { values, colormap: ColorMap::Viridis, log: true, label: "cost".into() },
            paths: vec![PathOverlay {
                cells: vec![Cell::new(0, 0), Cell::new(5, 5), Cell::new(15, 19)],
                color: [255, 0, 0],
                endpoints: true,
            }],
            legend: vec![([255, 0, 0], "demo".into())],
        });
        let a = render(&m).unwrap();
        let b = render(&m).unwrap();
        assert_eq!(a, b);
        assert!(a[0].1.starts_with(b"\x89PNG"));
        let c = Figure::Chart(ChartFigure {
            name: "c".into(),
            title: "curve".into(),
            panels: vec![Panel {
                title: "p".into(),
                series: vec![Series::line("a", vec![0.0, 1.0, 2.0], vec![3.0, 2.0, 1.5]).with_err(vec![0.1, 0.2, 0.1])],
                vlines: vec![1.0],
                ..Panel::default()
            }],
            columns: 1,
        });
        let out = render(&c).unwrap();
        assert_eq!(out.len(), 2);
        assert!(String::from_utf8(out[1].1.clone()).unwrap().contains("<svg"));
    }
}
