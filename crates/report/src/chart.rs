//! Line charts as SVG text, drawn with plotters' SVG backend. Text is written as SVG
//! `<text>` elements (the browser sets it in its own sans-serif face); plotters only
//! estimates label widths for layout, so no font file is needed.
//!
//! A line whose x values never decrease (a time series) with more points than the chart
//! has pixel columns is thinned by [`envelope`] — per column its first, lowest, highest
//! and last point (M4) — so an oscillation of any frequency is drawn as the band it spans,
//! never as one of its sides.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::colormap::hex;
use wmr_store::table::format_number;

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Line {
    /// The points, in order.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: (u8, u8, u8),
    /// Stroke width in px (0: no line, only its markers).
    pub width: u32,
    /// Dashed (a reference, an estimate).
    pub dashed: bool,
    /// Dots at the points.
    pub markers: bool,
}

impl Line {
    /// A solid line of width 2.
    pub fn new(points: Vec<(f64, f64)>, colour: (u8, u8, u8)) -> Self {
        Line { points, colour, width: 2, dashed: false, markers: false }
    }
}

/// A shaded band between a lower and an upper curve at the same x values.
#[derive(Debug, Clone)]
pub struct Band {
    /// (x, low, high).
    pub points: Vec<(f64, f64, f64)>,
    /// Colour (drawn translucent).
    pub colour: (u8, u8, u8),
}

/// A chart's content and labels.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Caption above the chart.
    pub title: String,
    /// x-axis label (with unit).
    pub x_label: String,
    /// y-axis label (with unit).
    pub y_label: String,
    /// Lines.
    pub lines: Vec<Line>,
    /// Bands, drawn under the lines.
    pub bands: Vec<Band>,
    /// Vertical marker lines at these x values, with a label.
    pub markers: Vec<(f64, String)>,
    /// Logarithmic y axis (when every value is positive).
    pub log_y: bool,
    /// Logarithmic x axis (when every value is positive).
    pub log_x: bool,
    /// The same scale on both axes (an x–y path).
    pub equal_axes: bool,
    /// Size in px.
    pub size: (u32, u32),
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

fn bounds(chart: &Chart) -> Option<((f64, f64), (f64, f64))> {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for l in &chart.lines {
        for &(x, y) in &l.points {
            if x.is_finite() && y.is_finite() && (!chart.log_y || y > 0.0) && (!chart.log_x || x > 0.0) {
                xs.push(x);
                ys.push(y);
            }
        }
    }
    for b in &chart.bands {
        for &(x, lo, hi) in &b.points {
            for y in [lo, hi] {
                if x.is_finite() && y.is_finite() && (!chart.log_y || y > 0.0) {
                    xs.push(x);
                    ys.push(y);
                }
            }
        }
    }
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    if xs.is_empty() {
        return None;
    }
    Some((range(&xs), range(&ys)))
}

fn pad((lo, hi): (f64, f64), log: bool) -> (f64, f64) {
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let m = ((b - a) * 0.05).max(0.05);
        (10f64.powf(a - m), 10f64.powf(b + m))
    } else if hi > lo {
        let m = (hi - lo) * 0.05;
        (lo - m, hi + m)
    } else {
        let m = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - m, hi + m)
    }
}

/// Draws `chart` and returns the SVG document (or an SVG with the error text).
pub fn render(chart: &Chart) -> String {
    let mut svg = String::new();
    let result = {
        let root = SVGBackend::with_string(&mut svg, chart.size).into_drawing_area();
        draw(&root, chart).and_then(|()| root.present().map_err(|e| e.to_string()))
    };
    match result {
        Ok(()) => svg,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"40\"><text x=\"4\" y=\"20\">{}</text></svg>",
            chart.size.0,
            super::escape(&format!("cannot draw {}: {e}", chart.title))
        ),
    }
}

fn draw(root: &DrawingArea<SVGBackend<'_>, Shift>, chart: &Chart) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let Some((mut xr, mut yr)) = bounds(chart) else {
        root.draw(&Text::new(format!("{}: no values", chart.title), (10, 20), ("sans-serif", 13)))
            .map_err(|e| e.to_string())?;
        return Ok(());
    };
    let log_y = chart.log_y && yr.0 > 0.0;
    let log_x = chart.log_x && xr.0 > 0.0;
    xr = pad(xr, log_x);
    yr = pad(yr, log_y);
    if chart.equal_axes {
        // Plot area is about (w − 70) × (h − 70) px; widen the narrower range.
        let (w, h) = (f64::from(chart.size.0) - 70.0, f64::from(chart.size.1) - 70.0);
        let (dx, dy) = (xr.1 - xr.0, yr.1 - yr.0);
        if dx / w < dy / h {
            let grow = (dy / h * w - dx) / 2.0;
            xr = (xr.0 - grow, xr.1 + grow);
        } else {
            let grow = (dx / w * h - dy) / 2.0;
            yr = (yr.0 - grow, yr.1 + grow);
        }
    }
    macro_rules! body {
        ($x:expr, $y:expr) => {{
            let mut c = ChartBuilder::on(root)
                .caption(&chart.title, ("sans-serif", 14))
                .margin(6)
                .margin_right(14)
                .x_label_area_size(34)
                .y_label_area_size(62)
                .build_cartesian_2d($x, $y)
                .map_err(|e| e.to_string())?;
            c.configure_mesh()
                .x_desc(chart.x_label.as_str())
                .y_desc(chart.y_label.as_str())
                .x_labels(6)
                .y_labels(6)
                .label_style(("sans-serif", 11))
                .axis_desc_style(("sans-serif", 12))
                .light_line_style(RGBColor(238, 238, 238))
                .bold_line_style(RGBColor(220, 220, 220))
                .x_label_formatter(&|v| format_number(*v))
                .y_label_formatter(&|v| format_number(*v))
                .draw()
                .map_err(|e| e.to_string())?;
            for b in &chart.bands {
                let mut poly: Vec<(f64, f64)> = b.points.iter().map(|&(x, lo, _)| (x, lo)).collect();
                poly.extend(b.points.iter().rev().map(|&(x, _, hi)| (x, hi)));
                let poly: Vec<(f64, f64)> =
                    poly.into_iter().filter(|(x, y)| x.is_finite() && y.is_finite() && (!log_y || *y > 0.0)).collect();
                if poly.len() >= 3 {
                    c.draw_series(std::iter::once(Polygon::new(poly, rgb(b.colour).mix(0.18).filled())))
                        .map_err(|e| e.to_string())?;
                }
            }
            for (x, label) in &chart.markers {
                let (lo, hi) = (yr.0, yr.1);
                c.draw_series(DashedLineSeries::new(
                    vec![(*x, lo), (*x, hi)],
                    5,
                    4,
                    RGBColor(150, 30, 30).stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
                c.draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (*x, hi),
                    ("sans-serif", 11).into_font().color(&RGBColor(150, 30, 30)),
                )))
                .map_err(|e| e.to_string())?;
            }
            for l in &chart.lines {
                let pts: Vec<(f64, f64)> = l
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite() && (!log_y || *y > 0.0) && (!log_x || *x > 0.0))
                    .collect();
                let pts = path_in_pixels(envelope(pts, xr, chart.size.0 as usize), xr, yr, chart.size, log_y);
                let style = rgb(l.colour).stroke_width(l.width);
                if l.width == 0 {
                    // Markers only.
                } else if l.dashed {
                    c.draw_series(DashedLineSeries::new(pts.clone(), 6, 4, style)).map_err(|e| e.to_string())?;
                } else {
                    c.draw_series(LineSeries::new(pts.clone(), style)).map_err(|e| e.to_string())?;
                }
                if l.markers {
                    c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, rgb(l.colour).filled())))
                        .map_err(|e| e.to_string())?;
                }
            }
        }};
    }
    match (log_x, log_y) {
        (false, false) => body!(xr.0..xr.1, yr.0..yr.1),
        (false, true) => body!(xr.0..xr.1, (yr.0..yr.1).log_scale()),
        (true, false) => body!((xr.0..xr.1).log_scale(), yr.0..yr.1),
        (true, true) => body!((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale()),
    }
    Ok(())
}

/// Thins a time series to at most four points per column of `columns` equal columns
/// over `range`: the first, lowest, highest and last point of each, in their order (the
/// M4 aggregation of Jugel et al., 2014). A polyline through them covers, in every
/// column, exactly the vertical extent the full series covers there, so chattering at
/// the step rate is drawn as its band. Series whose x values decrease somewhere (an x–y
/// path) and series already short enough are returned unchanged.
pub fn envelope(points: Vec<(f64, f64)>, range: (f64, f64), columns: usize) -> Vec<(f64, f64)> {
    let columns = columns.max(1);
    let monotone = points.windows(2).all(|w| w[0].0 <= w[1].0);
    if !monotone || points.len() <= 4 * columns || range.1 <= range.0 {
        return points;
    }
    let column = |x: f64| (((x - range.0) / (range.1 - range.0) * columns as f64) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(4 * columns);
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let mut end = start + 1;
        while end < points.len() && column(points[end].0) == c {
            end += 1;
        }
        let bucket = &points[start..end];
        let (mut lo, mut hi) = (0, 0);
        for (k, p) in bucket.iter().enumerate() {
            if p.1 < bucket[lo].1 {
                lo = k;
            }
            if p.1 > bucket[hi].1 {
                hi = k;
            }
        }
        let mut keep = [0, lo, hi, bucket.len() - 1];
        keep.sort_unstable();
        let mut previous = None;
        for k in keep {
            if previous != Some(k) {
                out.push(bucket[k]);
                previous = Some(k);
            }
        }
        start = end;
    }
    out
}

/// Drops the points of a long x–y path that lie within half a pixel of the last point
/// kept (both axes), keeping the first and last: what a path loses is below what the
/// chart can show. Short lines, and lines that [`envelope`] has already thinned to four
/// points per column, pass unchanged.
fn path_in_pixels(
    points: Vec<(f64, f64)>,
    xr: (f64, f64),
    yr: (f64, f64),
    (w, h): (u32, u32),
    log_y: bool,
) -> Vec<(f64, f64)> {
    if points.len() <= 4 * w as usize {
        return points;
    }
    let y_of = |y: f64| if log_y { y.log10() } else { y };
    let (px, py) = ((xr.1 - xr.0) / f64::from(w), (y_of(yr.1) - y_of(yr.0)) / f64::from(h));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(4 * w as usize);
    let last = points.len() - 1;
    for (k, p) in points.iter().copied().enumerate() {
        let far = match out.last() {
            None => true,
            Some(&(x, y)) => (p.0 - x).abs() >= 0.5 * px || (y_of(p.1) - y_of(y)).abs() >= 0.5 * py,
        };
        if far || k == last {
            out.push(p);
        }
    }
    out
}

/// A colour swatch and label for an HTML legend.
pub fn legend_item(colour: (u8, u8, u8), label: &str, dashed: bool) -> String {
    let style = if dashed { "border-top: 2px dashed" } else { "border-top: 3px solid" };
    format!(
        "<span class=\"key\"><span class=\"swatch\" style=\"{style} {}\"></span>{}</span>",
        hex(colour),
        super::escape(label)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ±1 square wave that flips at every sample: 30,000 samples over 30 s.
    fn square_wave() -> Vec<(f64, f64)> {
        (0..30_000).map(|n| (n as f64 * 1e-3, if n % 2 == 0 { 1.0 } else { -1.0 })).collect()
    }

    #[test]
    fn the_envelope_keeps_both_sides_of_a_step_rate_oscillation_in_every_column() {
        let thinned = envelope(square_wave(), (0.0, 30.0), 400);
        assert!(thinned.len() <= 1600, "{} points", thinned.len());
        let mut seen = vec![(false, false); 400];
        for &(x, y) in &thinned {
            let c = ((x / 30.0 * 400.0) as usize).min(399);
            if y == 1.0 {
                seen[c].0 = true;
            } else if y == -1.0 {
                seen[c].1 = true;
            } else {
                panic!("invented value {y}");
            }
        }
        assert!(seen.iter().all(|&(hi, lo)| hi && lo), "a column lost a side of the band");
        // Points stay in time order, so the polyline is the series' own path.
        assert!(thinned.windows(2).all(|w| w[0].0 < w[1].0));
        // Plain decimation, one sample in 10, would have drawn a flat +1 line.
        assert!(square_wave().iter().step_by(10).all(|p| p.1 == 1.0));
    }

    #[test]
    fn short_series_and_paths_are_left_as_they_are() {
        let short: Vec<(f64, f64)> = (0..100).map(|n| (n as f64, (n % 3) as f64)).collect();
        assert_eq!(envelope(short.clone(), (0.0, 99.0), 400), short);
        let circle: Vec<(f64, f64)> = (0..5000).map(|n| (f64::from(n).cos(), f64::from(n).sin())).collect();
        assert_eq!(envelope(circle.clone(), (-1.0, 1.0), 100), circle);
    }

    /// The y coordinates of every vertex of the chart's red polylines, in px.
    fn polyline_ys(svg: &str) -> Vec<f64> {
        let mut ys = Vec::new();
        for part in svg.split("<polyline").skip(1).filter(|p| p.split("/>").next().unwrap_or("").contains("#C80A0A")) {
            let points = part.split("points=\"").nth(1).and_then(|p| p.split('"').next()).unwrap_or("");
            for pair in points.split_whitespace() {
                let (_, y) = pair.split_once(',').expect("x,y");
                ys.push(y.parse::<f64>().expect("a number"));
            }
        }
        ys
    }

    #[test]
    fn a_drawn_square_wave_spans_its_band_from_start_to_end() {
        let chart = |points| Chart {
            title: "square".into(),
            lines: vec![Line::new(points, (200, 10, 10))],
            size: (420, 280),
            ..Chart::default()
        };
        let ys = polyline_ys(&render(&chart(square_wave())));
        let (top, bottom) = (ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(0.0, f64::max));
        // The two levels only, and the drawing alternates between them throughout.
        assert!(ys.iter().all(|&y| y == top || y == bottom), "{ys:?}");
        let flips = ys.windows(2).filter(|w| w[0] != w[1]).count();
        assert!(flips >= 300, "{flips} flips in {} vertices", ys.len());
        assert!(bottom - top > 150.0, "band {top}..{bottom} px");
        // The flat line that decimation drew has a single level.
        let decimated: Vec<(f64, f64)> = square_wave().into_iter().step_by(10).collect();
        let flat = polyline_ys(&render(&chart(decimated)));
        assert!(flat.windows(2).all(|w| w[0] == w[1]));
    }
}
