//! User maps: elevation from a CSV grid, a 16-bit greyscale PNG or an 8-bit greyscale BMP (a
//! Verti-Bench world's heightmap).
//!
//! Orientation (both formats): the first row is the northern edge and the first column the
//! western edge, as an image is displayed; the map frame's node `(ix, iy)` is column `ix` of row
//! `ny - 1 - iy`. CSV values are multiplied by `height_scale_m`; a PNG pixel value `v` becomes
//! `v / 65535 * height_scale_m`, a BMP grey level `g` becomes `g / 255 * height_scale_m`. User
//! maps are all dirt.

use std::io::BufReader;
use std::path::Path;

use super::generate::spawn_poses;
use super::grid::Map;
use crate::config::{Scenario, Split, UserMapConfig};
use crate::error::{Error, Result};

/// A grid as read from a file: rows north to south, values in file units.
pub struct RawGrid {
    /// Number of columns.
    pub ncols: usize,
    /// Values row by row, first row first.
    pub rows: Vec<Vec<f64>>,
}

/// Reads a CSV grid of numbers (no header; every row the same length; all values finite).
pub fn read_csv_grid(path: &Path) -> Result<RawGrid> {
    let file = std::fs::File::open(path)
        .map_err(|e| Error::bad_input(path, format!("cannot open map: {e}")))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(file);
    let mut rows = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::bad_input(path, format!("row {}: {e}", i + 1)))?;
        let mut row = Vec::with_capacity(rec.len());
        for (j, field) in rec.iter().enumerate() {
            let v: f64 = field.parse().map_err(|_| {
                Error::bad_input(
                    path,
                    format!("row {}, column {}: '{field}' is not a number", i + 1, j + 1),
                )
            })?;
            if !v.is_finite() {
                return Err(Error::bad_input(
                    path,
                    format!(
                        "row {}, column {}: value is not finite ({field})",
                        i + 1,
                        j + 1
                    ),
                ));
            }
            row.push(v);
        }
        rows.push(row);
    }
    let ncols = rows.first().map_or(0, |r| r.len());
    if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != ncols) {
        return Err(Error::bad_input(
            path,
            format!(
                "row {} has {} values, the first row has {ncols}",
                i + 1,
                r.len()
            ),
        ));
    }
    Ok(RawGrid { ncols, rows })
}

/// Reads a 16-bit greyscale PNG (8-bit greyscale is accepted too) as pixel values.
pub fn read_png_grid(path: &Path) -> Result<RawGrid> {
    let file = std::fs::File::open(path)
        .map_err(|e| Error::bad_input(path, format!("cannot open map: {e}")))?;
    let decoder = png::Decoder::new(BufReader::new(file));
    let mut reader = decoder
        .read_info()
        .map_err(|e| Error::bad_input(path, format!("not a readable PNG: {e}")))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    let (color, depth) = (info.color_type, info.bit_depth);
    if color != png::ColorType::Grayscale {
        return Err(Error::bad_input(
            path,
            format!("PNG must be greyscale, found {color:?}"),
        ));
    }
    let bytes_per = match depth {
        png::BitDepth::Sixteen => 2,
        png::BitDepth::Eight => 1,
        d => {
            return Err(Error::bad_input(
                path,
                format!("PNG must be 8 or 16 bit, found {d:?}"),
            ));
        }
    };
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| Error::bad_input(path, "PNG is too large"))?;
    let mut buf = vec![0u8; size];
    let out = reader
        .next_frame(&mut buf)
        .map_err(|e| Error::bad_input(path, format!("corrupt PNG: {e}")))?;
    let stride = out.line_size;
    let rows = (0..h)
        .map(|r| {
            (0..w)
                .map(|c| {
                    let o = r * stride + c * bytes_per;
                    if bytes_per == 2 {
                        u16::from_be_bytes([buf[o], buf[o + 1]]) as f64 / 65535.0
                    } else {
                        buf[o] as f64 / 255.0
                    }
                })
                .collect()
        })
        .collect();
    Ok(RawGrid { ncols: w, rows })
}

/// Reads an 8-bit greyscale BMP (a Verti-Bench world's heightmap) as grey levels over 255. Every
/// pixel must be grey (red, green and blue equal: Chrono reads a heightmap's grey level).
pub fn read_bmp_grid(path: &Path) -> Result<RawGrid> {
    let img = image::ImageReader::open(path)
        .map_err(|e| Error::bad_input(path, format!("cannot open map: {e}")))?
        .with_guessed_format()
        .map_err(|e| Error::bad_input(path, format!("cannot read map: {e}")))?;
    if img.format() != Some(image::ImageFormat::Bmp) {
        return Err(Error::bad_input(path, "not a BMP file"));
    }
    let img = img
        .decode()
        .map_err(|e| Error::bad_input(path, format!("corrupt BMP: {e}")))?;
    if img.color().bits_per_pixel() / u16::from(img.color().channel_count()) != 8 {
        return Err(Error::bad_input(
            path,
            format!("BMP must have 8 bits per channel, found {:?}", img.color()),
        ));
    }
    let rgb = img.to_rgb8();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let mut rows = Vec::with_capacity(h);
    for r in 0..h {
        let mut row = Vec::with_capacity(w);
        for c in 0..w {
            let [red, green, blue] = rgb.get_pixel(c as u32, r as u32).0;
            if red != green || green != blue {
                return Err(Error::bad_input(
                    path,
                    format!(
                        "pixel at row {}, column {} is ({red}, {green}, {blue}), not grey: a heightmap is greyscale",
                        r + 1,
                        c + 1
                    ),
                ));
            }
            row.push(f64::from(red) / 255.0);
        }
        rows.push(row);
    }
    Ok(RawGrid { ncols: w, rows })
}

/// The largest |elevation| a user map may have after scaling: the simulator's single-precision
/// physics loses the centimetre detail of terrain far beyond it.
pub const MAX_ABS_HEIGHT_M: f64 = 1000.0;
/// The most samples along a user map's side (the same bound as generated maps).
pub const MAX_USER_MAP_NODES: usize = 4097;
/// The longest side a user map may have.
pub const MAX_USER_MAP_SIDE_M: f64 = 1000.0;

/// Loads user map number `index` of the scenario as map `id`.
pub fn load_user_map(sc: &Scenario, index: usize, id: usize) -> Result<Map> {
    let u: &UserMapConfig = &sc.user_maps[index];
    let path = sc.resolve(&u.path);
    let lower = u.path.to_ascii_lowercase();
    let grid = if lower.ends_with(".png") {
        read_png_grid(&path)?
    } else if lower.ends_with(".bmp") {
        read_bmp_grid(&path)?
    } else {
        read_csv_grid(&path)?
    };
    let (ny, nx) = (grid.rows.len(), grid.ncols);
    let min_side = 2.0 * sc.terrain.spawn_margin_m;
    if nx < 2
        || ny < 2
        || (nx - 1) as f64 * u.cell_m <= min_side
        || (ny - 1) as f64 * u.cell_m <= min_side
    {
        return Err(Error::bad_input(
            &path,
            format!(
                "map is {nx} x {ny} samples at {} m: it must be larger than 2 x terrain.spawn_margin_m = {min_side} m",
                u.cell_m
            ),
        ));
    }
    if nx != ny {
        return Err(Error::bad_input(
            &path,
            format!("map must be square (spawn points are drawn on a square), got {nx} x {ny}"),
        ));
    }
    let side = (nx - 1) as f64 * u.cell_m;
    if nx > MAX_USER_MAP_NODES || side > MAX_USER_MAP_SIDE_M {
        return Err(Error::bad_input(
            &path,
            format!(
                "map is {nx} x {ny} samples, {side} m a side: at most {MAX_USER_MAP_NODES} samples and {MAX_USER_MAP_SIDE_M} m a side"
            ),
        ));
    }
    let split = Split::parse(&u.split).unwrap_or(Split::Test);
    let mut map = Map::flat(id, split, nx, ny, u.cell_m);
    for (r, row) in grid.rows.iter().enumerate() {
        let iy = ny - 1 - r;
        for (ix, v) in row.iter().enumerate() {
            map.elevation_m[iy * nx + ix] = (v * u.height_scale_m) as f32;
        }
    }
    if let Some((ix, iy)) = map.first_non_finite() {
        return Err(Error::bad_input(
            &path,
            format!(
                "elevation at column {ix}, row {} is not finite after scaling",
                ny - 1 - iy
            ),
        ));
    }
    if let Some(i) = map
        .elevation_m
        .iter()
        .position(|h| h.abs() as f64 > MAX_ABS_HEIGHT_M)
    {
        return Err(Error::bad_input(
            &path,
            format!(
                "elevation {} m at column {}, row {} is beyond the physical bound of +-{MAX_ABS_HEIGHT_M} m (check height_scale_m)",
                map.elevation_m[i],
                i % nx,
                ny - 1 - i / nx
            ),
        ));
    }
    map.spawns = spawn_poses(
        sc.scenario.seed,
        id,
        sc.trials.per_map,
        map.size_x_m(),
        sc.terrain.spawn_margin_m,
    );
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn csv_errors_name_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::File::create(&p)
            .unwrap()
            .write_all(b"1,2,3\n4,nan,6\n")
            .unwrap();
        let e = read_csv_grid(&p).err().unwrap().to_string();
        assert!(
            e.contains("row 2, column 2") && e.contains("not finite"),
            "{e}"
        );
        std::fs::File::create(&p)
            .unwrap()
            .write_all(b"1,2,3\n4,5\n")
            .unwrap();
        let e = read_csv_grid(&p).err().unwrap().to_string();
        assert!(e.contains("row 2 has 2 values"), "{e}");
        let e = read_csv_grid(&dir.path().join("none.csv")).err().unwrap();
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn png_round_trip_and_corrupt_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.png");
        {
            let f = std::fs::File::create(&p).unwrap();
            let mut enc = png::Encoder::new(f, 3, 2);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Sixteen);
            let mut w = enc.write_header().unwrap();
            let vals: [u16; 6] = [0, 65535, 32768, 1, 2, 3];
            let bytes: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
            w.write_image_data(&bytes).unwrap();
        }
        let g = read_png_grid(&p).unwrap();
        assert_eq!((g.ncols, g.rows.len()), (3, 2));
        assert!((g.rows[0][1] - 1.0).abs() < 1e-12);
        std::fs::write(&p, b"\x89PNG\r\n\x1a\nrubbish").unwrap();
        let e = read_png_grid(&p).err().unwrap();
        assert_eq!(e.exit_code(), 2);
    }
}
