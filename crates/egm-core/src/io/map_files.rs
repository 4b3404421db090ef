//! map_server maps: a PGM image (254 free, 0 occupied, 205 unknown) plus a YAML file with
//! `image`, `resolution`, `origin: [x, y, yaw]`, `occupied_thresh`, `free_thresh`, `negate`,
//! `mode: trinary`; and a PNG picture of a map.

use crate::error::{EgmError, Result};
use crate::geometry::Pose2;
use crate::grid::OccupancyMap;
use std::path::Path;

pub const OCCUPIED_THRESH: f32 = 0.65;
pub const FREE_THRESH: f32 = 0.25;
/// The `free_thresh` written to YAML: map_saver's 0.196, so that the unknown shade 205
/// (p = 0.196) reads back as unknown, not free, under map_server's strict `p < free_thresh`.
pub const YAML_FREE_THRESH: f64 = 0.196;

fn pixel(p: f32) -> u8 {
    if p < 0.0 {
        205
    } else if p >= OCCUPIED_THRESH {
        0
    } else if p <= FREE_THRESH {
        254
    } else {
        205
    }
}

/// Rows top-down (image order): the map's last row first.
fn image_rows(map: &OccupancyMap) -> Vec<u8> {
    let mut px = Vec::with_capacity(map.width * map.height);
    for row in (0..map.height).rev() {
        px.extend(
            map.data[row * map.width..(row + 1) * map.width]
                .iter()
                .map(|&p| pixel(p)),
        );
    }
    px
}

/// Writes `<stem>.pgm` and `<stem>.yaml` (trinary, as map_saver does).
pub fn write_map(map: &OccupancyMap, yaml_path: &Path) -> Result<()> {
    let pgm_path = yaml_path.with_extension("pgm");
    let mut pgm = format!(
        "P5\n# egm map, {} m/cell\n{} {}\n255\n",
        map.resolution, map.width, map.height
    )
    .into_bytes();
    pgm.extend(image_rows(map));
    std::fs::write(&pgm_path, pgm).map_err(|e| EgmError::io(&pgm_path, e))?;
    let image = pgm_path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let yaml = format!(
        "image: {image}\nmode: trinary\nresolution: {}\norigin: [{}, {}, {}]\nnegate: 0\noccupied_thresh: {OCCUPIED_THRESH}\nfree_thresh: {YAML_FREE_THRESH}\n",
        map.resolution, map.origin.x, map.origin.y, map.origin.theta
    );
    std::fs::write(yaml_path, yaml).map_err(|e| EgmError::io(yaml_path, e))
}

/// Writes a greyscale PNG of the map (same shades as the PGM).
pub fn write_png(map: &OccupancyMap, path: &Path) -> Result<()> {
    let file = std::fs::File::create(path).map_err(|e| EgmError::io(path, e))?;
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(file),
        map.width as u32,
        map.height as u32,
    );
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    let bad = |e: png::EncodingError| EgmError::BadFile {
        path: path.to_path_buf(),
        reason: format!("PNG encoding failed: {e}"),
    };
    let mut w = enc.write_header().map_err(bad)?;
    w.write_image_data(&image_rows(map)).map_err(bad)?;
    w.finish().map_err(bad)
}

/// The smallest cell size (m) a map file may declare.
pub const MIN_RESOLUTION: f64 = 1e-3;

fn yaml_value<'a>(text: &'a str, key: &str) -> Option<(usize, &'a str)> {
    text.lines().enumerate().find_map(|(i, l)| {
        let l = l.split('#').next().unwrap_or("").trim();
        let (k, v) = l.split_once(':')?;
        (k.trim() == key).then(|| (i + 1, v.trim().trim_matches(|c| c == '"' || c == '\'')))
    })
}

/// Reads a map_server YAML + PGM (P5 binary or P2 ASCII) map.
pub fn read_map(yaml_path: &Path) -> Result<OccupancyMap> {
    let text = super::read_text(yaml_path)?;
    parse_map(&text, yaml_path, |img| {
        let limit = OccupancyMap::MAX_CELLS as u64 * 4 + (1 << 20);
        let len = std::fs::metadata(img)
            .map_err(|e| EgmError::io(img, e))?
            .len();
        if len > limit {
            return Err(EgmError::BadFile {
                path: img.to_path_buf(),
                reason: format!("{} MiB: larger than any map this reader accepts", len >> 20),
            });
        }
        std::fs::read(img).map_err(|e| EgmError::io(img, e))
    })
}

/// A map from its YAML text (`yaml_path` names it and locates the image) and a loader of
/// the image's bytes.
pub fn parse_map(
    text: &str,
    yaml_path: &Path,
    load_image: impl FnOnce(&Path) -> Result<Vec<u8>>,
) -> Result<OccupancyMap> {
    let field = |key: &str| {
        yaml_value(text, key).ok_or_else(|| EgmError::BadFile {
            path: yaml_path.to_path_buf(),
            reason: format!("missing field `{key}`"),
        })
    };
    let num = |key: &str| -> Result<f64> {
        let (line, v) = field(key)?;
        v.parse::<f64>().map_err(|_| EgmError::Parse {
            path: yaml_path.to_path_buf(),
            line,
            token: v.to_string(),
            reason: format!("`{key}` is not a number"),
        })
    };
    let (_, image) = field("image")?;
    let resolution = num("resolution")?;
    if !(resolution.is_finite() && resolution >= MIN_RESOLUTION) {
        let (line, v) = field("resolution")?;
        return Err(EgmError::Parse {
            path: yaml_path.to_path_buf(),
            line,
            token: v.to_string(),
            reason: format!("`resolution` must be a finite cell size >= {MIN_RESOLUTION} m"),
        });
    }
    let (oline, origin_txt) = field("origin")?;
    let origin: Vec<f64> = origin_txt
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| EgmError::Parse {
            path: yaml_path.to_path_buf(),
            line: oline,
            token: origin_txt.to_string(),
            reason: "`origin` must be [x, y, yaw]".into(),
        })?;
    if origin.len() != 3 {
        return Err(EgmError::Parse {
            path: yaml_path.to_path_buf(),
            line: oline,
            token: origin_txt.to_string(),
            reason: "`origin` must be [x, y, yaw]".into(),
        });
    }
    let occ = yaml_value(text, "occupied_thresh")
        .map_or(Ok(OCCUPIED_THRESH as f64), |_| num("occupied_thresh"))?;
    let free =
        yaml_value(text, "free_thresh").map_or(Ok(YAML_FREE_THRESH), |_| num("free_thresh"))?;
    let negate = yaml_value(text, "negate").is_some_and(|(_, v)| v == "1" || v == "true");
    let img_path = yaml_path.parent().unwrap_or(Path::new(".")).join(image);
    let bytes = load_image(&img_path)?;
    let (w, h, px) = parse_pgm(&bytes, &img_path)?;
    let mut map = OccupancyMap::new(
        w,
        h,
        resolution,
        Pose2::new(origin[0], origin[1], origin[2]),
    )?;
    for r in 0..h {
        for c in 0..w {
            let v = px[r * w + c] as f64 / 255.0;
            let p = if negate { v } else { 1.0 - v };
            let row = h - 1 - r;
            map.data[row * w + c] = if p > occ {
                1.0
            } else if p < free {
                0.0
            } else {
                OccupancyMap::UNKNOWN
            };
        }
    }
    Ok(map)
}

/// A PGM image (P5 or P2, 8 bit): (width, height, pixels scaled to 0..255, row 0 on top).
pub fn parse_pgm(bytes: &[u8], path: &Path) -> Result<(usize, usize, Vec<u8>)> {
    let bad = |reason: &str| EgmError::BadFile {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    // Header: magic, width, height, maxval, with # comments; then one whitespace byte.
    let mut fields = Vec::new();
    let mut i = 0;
    while fields.len() < 4 && i < bytes.len() {
        if bytes[i] == b'#' {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
        } else if bytes[i].is_ascii_whitespace() {
            i += 1;
        } else {
            let s = i;
            while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
                i += 1;
            }
            fields.push(String::from_utf8_lossy(&bytes[s..i]).into_owned());
        }
    }
    if fields.len() < 4 || (fields[0] != "P5" && fields[0] != "P2") {
        return Err(bad("not a PGM image (P5 or P2 header expected)"));
    }
    let dim = |s: &str| {
        s.parse::<usize>()
            .map_err(|_| bad(&format!("bad PGM header value {s:?}")))
    };
    let (w, h, maxval) = (dim(&fields[1])?, dim(&fields[2])?, dim(&fields[3])?);
    if w == 0 || h == 0 || maxval == 0 || maxval > 255 {
        return Err(bad("PGM must be 8-bit with non-zero size"));
    }
    let cells = w
        .checked_mul(h)
        .filter(|&n| n <= OccupancyMap::MAX_CELLS)
        .ok_or_else(|| {
            bad(&format!(
                "PGM of {w} x {h} pixels: beyond the bound of {} cells",
                OccupancyMap::MAX_CELLS
            ))
        })?;
    let px: Vec<u8> = if fields[0] == "P5" {
        let data = bytes
            .get(i + 1..i + 1 + cells)
            .ok_or_else(|| bad("PGM pixel data is truncated"))?;
        data.iter()
            .map(|&v| (v as usize * 255 / maxval) as u8)
            .collect()
    } else {
        let vals: Vec<u8> = String::from_utf8_lossy(&bytes[i..])
            .split_ascii_whitespace()
            .map(|t| {
                t.parse::<usize>()
                    .map(|v| (v.min(maxval) * 255 / maxval) as u8)
            })
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad("PGM pixel value is not a number"))?;
        if vals.len() < cells {
            return Err(bad("PGM pixel data is truncated"));
        }
        vals
    };
    Ok((w, h, px))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_round_trip() {
        let dir = std::env::temp_dir().join(format!("egm-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp dir");
        let mut m = OccupancyMap::new(4, 3, 0.05, Pose2::new(-1.0, 2.0, 0.0)).expect("map");
        m.data[0] = 1.0;
        m.data[1] = 0.0;
        m.data[11] = 0.0;
        let y = dir.join("m.yaml");
        write_map(&m, &y).expect("write");
        let back = read_map(&y).expect("read");
        assert_eq!(back.width, 4);
        assert_eq!(back.origin, m.origin);
        assert_eq!(back.data[0], 1.0);
        assert_eq!(back.data[1], 0.0);
        assert_eq!(back.data[11], 0.0);
        assert_eq!(back.data[5], OccupancyMap::UNKNOWN);
        write_png(&m, &dir.join("m.png")).expect("png");
    }
}
