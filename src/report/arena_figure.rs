//! The arena's paths figure (`arena/paths.png`): arenas from above with the paths driven on them.

use plotters::prelude::*;
use std::path::Path;

use super::figures::{plot_err, render_png};
use crate::error::Result;

/// One panel of the arena figure: its title, the arena map, and (method, path) pairs.
pub type ArenaPanel<'a> = (
    String,
    &'a crate::terrain::Map,
    Vec<(String, Vec<(f64, f64)>)>,
);

/// Top-down view of arenas with the paths driven on them: floor grey, the ramp shaded by
/// height (brown), vegetation green (darker the taller), one coloured path per method, start and
/// goal marked.
pub fn draw_arena_paths(path: &Path, panels: &[ArenaPanel<'_>], goal: [f64; 2]) -> Result<()> {
    use crate::terrain::Semantic;
    let n = panels.len().max(1) as u32;
    let (w0, h0) = panels
        .first()
        .map_or((9.6, 8.0), |p| (p.1.size_x_m(), p.1.size_y_m()));
    let pw = 620u32;
    let ph = (pw as f64 * h0 / w0) as u32 + 90;
    let colours = [RED, BLUE, MAGENTA, CYAN, BLACK, RGBColor(255, 140, 0)];
    render_png(path, pw * n, ph, |root| {
        let areas = root.split_evenly((1, n as usize));
        for ((title, map, paths), area) in panels.iter().zip(areas.iter()) {
            let mut chart = ChartBuilder::on(area)
                .caption(title.as_str(), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(36)
                .build_cartesian_2d(0.0..map.size_x_m(), 0.0..map.size_y_m())
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(plot_err)?;
            let c = map.cell_m;
            let h_max = map.max_height().max(1e-6);
            let cells = (0..map.ny).flat_map(|iy| (0..map.nx).map(move |ix| (ix, iy)));
            chart
                .draw_series(cells.map(|(ix, iy)| {
                    let i = iy * map.nx + ix;
                    let colour = if map.semantic[i] == Semantic::Vegetation {
                        let t = (map.veg_height_m[i] as f64 / 0.4).clamp(0.0, 1.0);
                        RGBColor(
                            (150.0 - 120.0 * t) as u8,
                            (210.0 - 110.0 * t) as u8,
                            (140.0 - 110.0 * t) as u8,
                        )
                    } else if map.elevation_m[i] > 1e-4 {
                        let t = (map.elevation_m[i] as f64 / h_max).clamp(0.0, 1.0);
                        RGBColor(
                            (200.0 - 60.0 * t) as u8,
                            (170.0 - 80.0 * t) as u8,
                            (130.0 - 80.0 * t) as u8,
                        )
                    } else {
                        RGBColor(215, 215, 215)
                    };
                    let (x, y) = (ix as f64 * c, iy as f64 * c);
                    Rectangle::new(
                        [(x - c / 2.0, y - c / 2.0), (x + c / 2.0, y + c / 2.0)],
                        colour.filled(),
                    )
                }))
                .map_err(plot_err)?;
            for (k, (name, pts)) in paths.iter().enumerate() {
                let col = colours[k % colours.len()];
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(3)))
                    .map_err(plot_err)?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3))
                    });
            }
            if let Some(p) = paths.first().and_then(|p| p.1.first()) {
                chart
                    .draw_series(std::iter::once(Circle::new(*p, 6, BLACK.filled())))
                    .map_err(plot_err)?;
            }
            chart
                .draw_series(std::iter::once(Cross::new(
                    (goal[0], goal[1]),
                    8,
                    BLACK.stroke_width(3),
                )))
                .map_err(plot_err)?;
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(plot_err)?;
        }
        Ok(())
    })
}
