//! Figures with plotters (bitmap backend, DejaVu Sans embedded: no system fonts needed).

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

use crate::config::Split;
use crate::error::{Error, Result};
use crate::storage::write_atomic;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The embedded font always parses; if it ever did not, plotters falls back to no text.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

pub(super) fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::Internal(format!("drawing a figure failed: {e}"))
}

/// Renders into an RGB buffer and writes the PNG atomically.
pub(super) fn render_png(
    path: &Path,
    w: u32,
    h: u32,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        draw(&root)?;
        root.present().map_err(plot_err)?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(plot_err)?;
        wr.write_image_data(&buf).map_err(plot_err)?;
    }
    write_atomic(path, &png_bytes)
}

/// One split's histogram: name, number of samples, bins `(lo, hi, density)`.
pub type SplitHist = (String, usize, Vec<(f64, f64, f64)>);

/// Histogram of footprint unevenness per split: `(split name, samples, [(lo, hi, density)])`,
/// 60 bins from 0 to just above the largest value (or tau).
pub fn unevenness_hist(per_split: &[(Split, Vec<f64>)], tau: f64) -> Vec<SplitHist> {
    let max_u = per_split
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .fold(tau, f64::max)
        .max(1e-3)
        * 1.02;
    let n_bins = 60;
    let w = max_u / n_bins as f64;
    per_split
        .iter()
        .map(|(sp, v)| {
            let mut c = vec![0.0; n_bins];
            for &u in v {
                c[((u / w) as usize).min(n_bins - 1)] += 1.0;
            }
            let n = v.len().max(1) as f64;
            (
                sp.name().to_string(),
                v.len(),
                c.into_iter()
                    .enumerate()
                    .map(|(k, x)| (k as f64 * w, (k + 1) as f64 * w, x / (n * w)))
                    .collect(),
            )
        })
        .collect()
}

/// The paper's data-distribution figure: histograms of footprint unevenness for the train,
/// validation and test splits, with the ID threshold tau.
pub fn draw_unevenness(path: &Path, hist: &[SplitHist], tau: f64) -> Result<()> {
    let max_u = hist
        .iter()
        .flat_map(|(_, _, b)| b.iter().map(|x| x.1))
        .fold(tau, f64::max)
        .max(1e-3);
    let y_max = hist
        .iter()
        .flat_map(|(_, _, b)| b.iter().map(|x| x.2))
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.1;
    render_png(path, 900, 540, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                "Terrain unevenness by split (std of elevation in the footprint)",
                ("sans-serif", 22),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..max_u, 0.0..y_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("unevenness [m]")
            .y_desc("density")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        let colours = [
            RGBColor(31, 119, 180),
            RGBColor(44, 160, 44),
            RGBColor(214, 39, 40),
        ];
        for ((name, n, bins), col) in hist.iter().zip(colours) {
            let pts: Vec<(f64, f64)> = bins
                .iter()
                .flat_map(|&(lo, hi, y)| [(lo, y), (hi, y)])
                .collect();
            chart
                .draw_series(LineSeries::new(pts, col.stroke_width(2)))
                .map_err(plot_err)?
                .label(format!("{name} (n = {n})"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2))
                });
        }
        chart
            .draw_series(LineSeries::new(
                vec![(tau, 0.0), (tau, y_max)],
                BLACK.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(format!("ID threshold tau = {tau:.3} m"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        Ok(())
    })
}

/// The paper's error-vs-unevenness figure: test error per method in bins of footprint
/// unevenness, with the ID threshold.
pub fn error_vs_unevenness(
    path: &Path,
    curves: &[(String, Vec<(f64, f64)>)],
    tau: f64,
) -> Result<()> {
    let x_max = curves
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .fold(tau, f64::max)
        * 1.05;
    let y_max = curves
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.1;
    render_png(path, 900, 540, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption("Test error vs terrain unevenness", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("unevenness (std of elevation in footprint) [m]")
            .y_desc("EMD2")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        for (i, (name, pts)) in curves.iter().enumerate() {
            draw_curve(&mut chart, i, name, pts)?;
        }
        chart
            .draw_series(LineSeries::new(
                vec![(tau, 0.0), (tau, y_max)],
                BLACK.stroke_width(1),
            ))
            .map_err(plot_err)?
            .label(format!("ID threshold {tau:.3} m"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(1)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        Ok(())
    })
}

/// The figures' chart on f64 axes.
type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Curve `i` of the error-vs-unevenness figure. Curves that coincide (a model that fell back
/// to its prior, two plain networks) must stay visible: each curve has its own colour and
/// hollow marker (circle, triangle, square, cross in turn, larger for later curves, so
/// coinciding points nest), and every other curve is dashed.
fn draw_curve<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    i: usize,
    name: &str,
    pts: &[(f64, f64)],
) -> Result<()> {
    let col = Palette99::pick(i).to_rgba();
    let style = col.stroke_width(2);
    let size = 4 + 2 * (i as i32 / 4);
    let dashed = i % 2 == 1;
    if dashed {
        chart
            .draw_series(DashedLineSeries::new(pts.to_vec(), 8, 5, style))
            .map_err(plot_err)?;
    } else {
        chart
            .draw_series(LineSeries::new(pts.to_vec(), style))
            .map_err(plot_err)?;
    }
    // Legend parts are relative to the legend's anchor.
    let line = move |_: (i32, i32)| {
        let len = if dashed { 7 } else { 18 };
        PathElement::new(vec![(0, 0), (len, 0)], style)
    };
    let series = match i % 4 {
        0 => chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, size, style)))
            .map_err(plot_err)?
            .legend(move |(x, y)| {
                EmptyElement::at((x, y)) + Circle::new((9, 0), size, style) + line((x, y))
            }),
        1 => chart
            .draw_series(pts.iter().map(|&p| TriangleMarker::new(p, size + 1, style)))
            .map_err(plot_err)?
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + TriangleMarker::new((9, 0), size + 1, style)
                    + line((x, y))
            }),
        2 => chart
            .draw_series(pts.iter().map(|&p| {
                EmptyElement::at(p) + Rectangle::new([(-size, -size), (size, size)], style)
            }))
            .map_err(plot_err)?
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + Rectangle::new([(9 - size, -size), (9 + size, size)], style)
                    + line((x, y))
            }),
        _ => chart
            .draw_series(pts.iter().map(|&p| Cross::new(p, size, style)))
            .map_err(plot_err)?
            .legend(move |(x, y)| {
                EmptyElement::at((x, y)) + Cross::new((9, 0), size, style) + line((x, y))
            }),
    };
    series.label(name.to_string());
    Ok(())
}

/// One bar group of the navigation figure: method, and per alpha `(alpha, success rate, time to
/// goal mean, time to goal std)` (NaN times where no trial succeeded).
pub type NavSeries = (String, Vec<(f64, f64, f64, f64)>);

/// The paper's navigation figure: success rate (left) and time to goal of the successful trials
/// with its standard deviation (right), per method, grouped by risk tolerance alpha.
pub fn draw_navigation(path: &Path, series: &[NavSeries]) -> Result<()> {
    let mut alphas: Vec<f64> = series
        .iter()
        .flat_map(|(_, v)| v.iter().map(|x| x.0))
        .collect();
    alphas.sort_by(f64::total_cmp);
    alphas.dedup();
    let t_max = series
        .iter()
        .flat_map(|(_, v)| {
            v.iter()
                .filter(|x| x.2.is_finite())
                .map(|x| x.2 + x.3.max(0.0))
        })
        .fold(1.0, f64::max)
        * 1.15;
    let bars = Bars {
        width: 0.8 / series.len().max(1) as f64,
        alphas,
        t_max,
    };
    render_png(path, 1300, 560, |root| {
        let panels = root.split_evenly((1, 2));
        for (p, area) in panels.iter().enumerate() {
            draw_nav_panel(area, p == 1, series, &bars)?;
        }
        Ok(())
    })
}

/// The navigation figure's layout: the alpha groups and each method's bar in them.
struct Bars {
    alphas: Vec<f64>,
    width: f64,
    t_max: f64,
}

impl Bars {
    fn n_groups(&self) -> usize {
        self.alphas.len().max(1)
    }

    /// The centre of method `i`'s bar at risk level `a`.
    fn x(&self, a: f64, i: usize) -> f64 {
        let group = self.alphas.iter().position(|&x| x == a).unwrap_or(0);
        group as f64 - 0.4 + (i as f64 + 0.5) * self.width
    }
}

/// One panel of the navigation figure: success rates, or (`times`) times to goal with their
/// standard deviation.
fn draw_nav_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    times: bool,
    series: &[NavSeries],
    bars: &Bars,
) -> Result<()> {
    let (title, y_max, y_desc) = if times {
        (
            "Time to goal (successful trials)",
            bars.t_max,
            "time to goal [s]",
        )
    } else {
        ("Success rate", 1.35, "success rate")
    };
    let n_groups = bars.n_groups();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..n_groups as f64 - 0.5, 0.0..y_max)
        .map_err(plot_err)?;
    let labels = bars.alphas.clone();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n_groups.max(2) * 2 + 1)
        .x_label_formatter(&|x: &f64| {
            let g = x.round();
            if (x - g).abs() < 1e-6 && g >= 0.0 && (g as usize) < labels.len() {
                format!("alpha = {}", labels[g as usize])
            } else {
                String::new()
            }
        })
        .x_desc("risk tolerance")
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(plot_err)?;
    let width = bars.width;
    for (i, (name, pts)) in series.iter().enumerate() {
        let col = Palette99::pick(i).to_rgba();
        let rects: Vec<Rectangle<(f64, f64)>> = pts
            .iter()
            .filter_map(|&(a, s, m, _)| {
                let y = if times { m } else { s };
                y.is_finite().then(|| {
                    let x = bars.x(a, i);
                    Rectangle::new([(x - width / 2.0, 0.0), (x + width / 2.0, y)], col.filled())
                })
            })
            .collect();
        chart
            .draw_series(rects)
            .map_err(plot_err)?
            .label(name.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.filled()));
        if times {
            let whiskers: Vec<PathElement<(f64, f64)>> = pts
                .iter()
                .filter(|x| x.2.is_finite() && x.3.is_finite())
                .map(|&(a, _, m, sd)| {
                    let x = bars.x(a, i);
                    PathElement::new(
                        vec![(x, (m - sd).max(0.0)), (x, m + sd)],
                        BLACK.stroke_width(2),
                    )
                })
                .collect();
            chart.draw_series(whiskers).map_err(plot_err)?;
        }
    }
    if !times {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
    }
    Ok(())
}

/// One panel of [`draw_panels`]: title, axis labels, the curves `(name, points)` and marked
/// points `(x, y, label)` (an empty label: the point alone).
pub struct Panel {
    /// Caption of the panel.
    pub title: String,
    /// X axis label.
    pub x_desc: String,
    /// Y axis label.
    pub y_desc: String,
    /// The curves.
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
    /// Points marked with a filled circle and a label (a fit's selected value).
    pub marks: Vec<(f64, f64, String)>,
}

/// Panels of line charts side by side (the prior fit's EMD2 curves, the calibration curves).
pub fn draw_panels(path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    let w = 460 * panels.len().max(1) as u32;
    render_png(path, w, 440, |root| {
        let root = root.titled(title, ("sans-serif", 22)).map_err(plot_err)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (area, p) in areas.iter().zip(panels) {
            let pts = p.curves.iter().flat_map(|(_, v)| v.iter());
            let (x0, x1, y1) = pts.fold((f64::MAX, f64::MIN, 0.0f64), |(a, b, c), &(x, y)| {
                (a.min(x), b.max(x), c.max(y))
            });
            let (x0, x1) = if x1 > x0 {
                (x0, x1)
            } else {
                (x0 - 1.0, x0 + 1.0)
            };
            let y1 = y1.max(1e-6) * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, ("sans-serif", 17))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(x0..x1, 0.0..y1)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(p.x_desc.as_str())
                .y_desc(p.y_desc.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
            for (i, (name, v)) in p.curves.iter().enumerate() {
                let style = Palette99::pick(i).to_rgba().stroke_width(2);
                chart
                    .draw_series(LineSeries::new(v.clone(), style))
                    .map_err(plot_err)?
                    .label(name.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            }
            for (x, y, label) in &p.marks {
                chart
                    .draw_series([Circle::new((*x, *y), 5, BLACK.filled())])
                    .map_err(plot_err)?;
                if !label.is_empty() {
                    // Left of the point in the right half, so the label stays inside.
                    let dx = if *x > 0.5 * (x0 + x1) { -0.3 } else { 0.02 } * (x1 - x0);
                    chart
                        .draw_series([Text::new(
                            label.clone(),
                            (*x + dx, *y + 0.06 * y1),
                            ("sans-serif", 13),
                        )])
                        .map_err(plot_err)?;
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
        }
        Ok(())
    })
}
