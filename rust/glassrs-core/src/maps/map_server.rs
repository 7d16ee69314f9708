//! ROS map_server files: the PGM image and its conversion to and from `nav_msgs/OccupancyGrid`
//! values, nav2 costmap values and keepout masks.
//!
//! Reading follows nav2's `map_io` (ROS 1's `map_server` agrees except where noted): a pixel's
//! shade `v / 255` gives `p = 1 − shade` (or `shade` with `negate`); in `trinary` mode
//! `p > occupied_thresh` → 100, `p < free_thresh` → 0, else −1; in `scale` mode the values between
//! the thresholds become `round(100·(p − free)/(occupied − free))` (ROS 1: `1 + 98·ratio`); in `raw`
//! mode the pixel value itself is the cell value when it is 0…100, else −1. The image's first row
//! is the top of the map; the grid's row 0 is the bottom (the origin).
//!
//! Writing follows nav2's `map_saver`: `trinary` writes 254 for cells ≤ free·100, 0 for cells
//! ≥ occupied·100 and 205 otherwise (and for −1); `scale` writes `round(255·(1 − v/100))`, 205 for
//! −1; `raw` writes the value, 255 for −1.

use std::path::Path;

use crate::error::{Error, Result};

/// How pixel values map to cell values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapMode {
    Trinary,
    Scale,
    Raw,
}

impl MapMode {
    /// Parse `trinary` / `scale` / `raw`.
    pub fn parse(s: &str) -> Result<MapMode> {
        match s {
            "trinary" => Ok(MapMode::Trinary),
            "scale" => Ok(MapMode::Scale),
            "raw" => Ok(MapMode::Raw),
            _ => Err(Error::input("mode", "trinary, scale or raw", format!("{s:?}"))),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            MapMode::Trinary => "trinary",
            MapMode::Scale => "scale",
            MapMode::Raw => "raw",
        }
    }
}

/// The thresholds and flags of a map yaml that the pixel conversion needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    pub mode: MapMode,
    pub negate: bool,
    pub occupied_thresh: f64,
    pub free_thresh: f64,
}

impl Thresholds {
    /// Check 0 ≤ free ≤ occupied ≤ 1.
    pub fn check(&self) -> Result<()> {
        let (f, o) = (self.free_thresh, self.occupied_thresh);
        if !(f.is_finite() && o.is_finite() && (0.0..=1.0).contains(&f) && (0.0..=1.0).contains(&o) && f <= o)
        {
            return Err(Error::input(
                "free_thresh, occupied_thresh",
                "0 ≤ free_thresh ≤ occupied_thresh ≤ 1",
                format!("{f}, {o}"),
            ));
        }
        Ok(())
    }
}

/// A greyscale image, row 0 = the top, 8 or 16 bits per pixel (`maxval` ≤ 65535).
#[derive(Debug, Clone, PartialEq)]
pub struct Pgm {
    pub width: usize,
    pub height: usize,
    pub maxval: u16,
    pub pixels: Vec<u16>,
}

/// Parse a binary (P5) or ASCII (P2) PGM, with `#` comments in the header.
pub fn parse_pgm(bytes: &[u8], name: &str) -> Result<Pgm> {
    let bad = |m: &str| Error::format(format!("{name}: not a PGM image ({m})"));
    if bytes.len() < 2 || bytes[0] != b'P' || !(bytes[1] == b'5' || bytes[1] == b'2') {
        return Err(bad("expected the magic P5 or P2"));
    }
    let ascii = bytes[1] == b'2';
    let mut pos = 2usize;
    let mut fields = [0u64; 3];
    for f in fields.iter_mut() {
        // skip white space and comments
        loop {
            match bytes.get(pos) {
                Some(c) if c.is_ascii_whitespace() => pos += 1,
                Some(b'#') => {
                    while pos < bytes.len() && bytes[pos] != b'\n' {
                        pos += 1;
                    }
                }
                Some(_) => break,
                None => return Err(bad("header cut short")),
            }
        }
        let start = pos;
        while pos < bytes.len() && bytes[pos].is_ascii_digit() && pos - start < 12 {
            pos += 1;
        }
        if start == pos {
            return Err(bad("expected a number in the header"));
        }
        *f = std::str::from_utf8(&bytes[start..pos])
            .unwrap_or("0")
            .parse()
            .map_err(|_| bad("header number"))?;
    }
    let [w, h, maxval] = fields;
    if w == 0 || h == 0 || w.saturating_mul(h) > 1 << 30 {
        return Err(Error::format(format!("{name}: image size {w}×{h} out of 1 … 2^30 pixels")));
    }
    if maxval == 0 || maxval > 65535 {
        return Err(Error::format(format!("{name}: maxval {maxval} out of 1 … 65535")));
    }
    let (w, h) = (w as usize, h as usize);
    let n = w * h;
    // (memory after the data: a header alone may announce 2^30 pixels; ASCII pixels take at
    // least two bytes each, binary ones are checked against the data length first)
    let mut pixels = Vec::with_capacity(n.min(bytes.len() / 2 + 1));
    if ascii {
        let text = std::str::from_utf8(&bytes[pos..]).map_err(|_| bad("non-ASCII pixel data"))?;
        for tok in text.split_ascii_whitespace().take(n) {
            let v: u32 = tok.parse().map_err(|_| bad("pixel value"))?;
            if v > maxval as u32 {
                return Err(Error::format(format!("{name}: pixel value {v} above maxval {maxval}")));
            }
            pixels.push(v as u16);
        }
        if pixels.len() != n {
            return Err(Error::format(format!("{name}: {} pixel values, expected {n}", pixels.len())));
        }
    } else {
        // exactly one white-space byte after maxval
        pos += 1;
        let bpp = if maxval < 256 { 1 } else { 2 };
        let data = bytes.get(pos..).unwrap_or(&[]);
        if data.len() < n * bpp {
            return Err(Error::format(format!(
                "{name}: {} bytes of pixel data, expected {} for {w}×{h} at {bpp} byte(s) a pixel",
                data.len(),
                n * bpp
            )));
        }
        if bpp == 1 {
            pixels.extend(data[..n].iter().map(|&b| b as u16));
        } else {
            pixels.extend(data[..2 * n].chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])));
        }
        if let Some(v) = pixels.iter().find(|&&v| v > maxval as u16) {
            return Err(Error::format(format!("{name}: pixel value {v} above maxval {maxval}")));
        }
    }
    Ok(Pgm { width: w, height: h, maxval: maxval as u16, pixels })
}

/// Read a PGM file.
pub fn read_pgm(path: &Path) -> Result<Pgm> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
    parse_pgm(&bytes, &path.display().to_string())
}

/// Encode an 8-bit binary PGM (row 0 = top).
pub fn encode_pgm(pixels: &[u8], width: usize, height: usize) -> Result<Vec<u8>> {
    if width == 0 || height == 0 || pixels.len() != width * height {
        return Err(Error::input("pixels", format!("{width}×{height} values"), pixels.len()));
    }
    let mut out = format!("P5\n{width} {height}\n255\n").into_bytes();
    out.extend_from_slice(pixels);
    Ok(out)
}

/// Cell value (−1, 0 … 100) of one pixel with shade `v / maxval`.
#[inline]
pub fn pixel_to_value(v: u16, maxval: u16, t: &Thresholds) -> i8 {
    match t.mode {
        MapMode::Raw => {
            if v <= 100 {
                v as i8
            } else {
                -1
            }
        }
        MapMode::Trinary | MapMode::Scale => {
            let shade = v as f64 / maxval as f64;
            let p = if t.negate { shade } else { 1.0 - shade };
            if p > t.occupied_thresh {
                100
            } else if p < t.free_thresh {
                0
            } else if t.mode == MapMode::Trinary {
                -1
            } else {
                let r = (p - t.free_thresh) / (t.occupied_thresh - t.free_thresh);
                (100.0 * r).round().clamp(0.0, 100.0) as i8
            }
        }
    }
}

/// OccupancyGrid data (row 0 = bottom) of an image (row 0 = top).
pub fn image_to_occupancy(img: &Pgm, t: &Thresholds) -> Result<Vec<i8>> {
    t.check()?;
    let (w, h) = (img.width, img.height);
    let mut data = vec![-1i8; w * h];
    for r in 0..h {
        let src = &img.pixels[r * w..(r + 1) * w];
        let dst = &mut data[(h - 1 - r) * w..(h - r) * w];
        for (d, &v) in dst.iter_mut().zip(src) {
            *d = pixel_to_value(v, img.maxval, t);
        }
    }
    Ok(data)
}

/// 8-bit image (row 0 = top) of OccupancyGrid data (row 0 = bottom), as map_saver writes it.
pub fn occupancy_to_image(data: &[i8], width: usize, height: usize, t: &Thresholds) -> Result<Vec<u8>> {
    t.check()?;
    if width == 0 || height == 0 || data.len() != width * height {
        return Err(Error::input("data", format!("{width}×{height} cells"), data.len()));
    }
    let free = (t.free_thresh * 100.0).round() as i32;
    let occ = (t.occupied_thresh * 100.0).round() as i32;
    let mut img = vec![0u8; data.len()];
    for r in 0..height {
        let src = &data[r * width..(r + 1) * width];
        let dst = &mut img[(height - 1 - r) * width..(height - r) * width];
        for (d, &v) in dst.iter_mut().zip(src) {
            let v = v as i32;
            let known = (0..=100).contains(&v);
            let mut px = match t.mode {
                MapMode::Trinary => {
                    if !known {
                        205
                    } else if v <= free {
                        254
                    } else if v >= occ {
                        0
                    } else {
                        205
                    }
                }
                MapMode::Scale => {
                    if known {
                        (255.0 * (1.0 - v as f64 / 100.0)).round() as u8
                    } else {
                        205
                    }
                }
                MapMode::Raw => {
                    if known {
                        v as u8
                    } else {
                        255
                    }
                }
            };
            if t.negate && t.mode != MapMode::Raw {
                px = 255 - px;
            }
            *d = px;
        }
    }
    Ok(img)
}

/// nav2 costmap values of OccupancyGrid data (its static layer's defaults: unknown tracked →
/// 255, value ≥ `lethal_threshold` → 254, otherwise 0 with `trinary`, else `round(254·v/lethal)`).
pub fn costmap_values(data: &[i8], lethal_threshold: i8, trinary: bool) -> Result<Vec<u8>> {
    if lethal_threshold <= 0 {
        return Err(Error::input("lethal_threshold", "1 … 100", lethal_threshold));
    }
    Ok(data
        .iter()
        .map(|&v| {
            if v < 0 {
                255
            } else if v >= lethal_threshold {
                254
            } else if trinary {
                0
            } else {
                (254.0 * v as f64 / lethal_threshold as f64).round() as u8
            }
        })
        .collect())
}

/// The yaml text of a map (the image's path as given, relative to the yaml).
pub fn yaml_text(image: &str, resolution: f64, origin: [f64; 3], t: &Thresholds) -> String {
    format!(
        "image: {image}\nmode: {}\nresolution: {resolution}\norigin: [{}, {}, {}]\nnegate: {}\noccupied_thresh: {}\nfree_thresh: {}\n",
        t.mode.name(),
        origin[0],
        origin[1],
        origin[2],
        t.negate as u8,
        t.occupied_thresh,
        t.free_thresh
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Thresholds =
        Thresholds { mode: MapMode::Trinary, negate: false, occupied_thresh: 0.65, free_thresh: 0.196 };

    #[test]
    fn pgm_parse_with_comments_and_errors() {
        let mut b = b"P5\n# a comment\n3 2\n255\n".to_vec();
        b.extend([0u8, 205, 254, 255, 100, 1]);
        let p = parse_pgm(&b, "x").unwrap();
        assert_eq!((p.width, p.height, p.maxval), (3, 2, 255));
        assert_eq!(p.pixels, vec![0, 205, 254, 255, 100, 1]);
        assert!(parse_pgm(&b[..b.len() - 1], "x").is_err());
        assert!(parse_pgm(b"P6\n1 1\n255\n\0", "x").is_err());
        assert!(parse_pgm(b"P5\n0 1\n255\n", "x").is_err());
        let a = parse_pgm(b"P2\n2 1\n15\n0 15\n", "x").unwrap();
        assert_eq!(a.pixels, vec![0, 15]);
        // 16-bit big-endian
        let p16 = parse_pgm(b"P5 1 1 65535\n\x01\x02", "x").unwrap();
        assert_eq!(p16.pixels, vec![0x0102]);
    }

    #[test]
    fn a_header_announcing_a_huge_image_without_its_data_is_a_format_error() {
        // issue 21 (review of the fuzz target): 20 bytes announcing 2^30 pixels reserved 2 GiB
        // before the data length was checked
        for b in [&b"P5 32768 32768 65535\n\x00"[..], &b"P2 32768 32768 255\n0 1"[..]] {
            let e = parse_pgm(b, "x").unwrap_err();
            assert!(matches!(e, Error::Format(_)), "{e:?}");
        }
    }

    #[test]
    fn trinary_scale_raw_and_the_row_flip() {
        // p = 1 − v/255: 0 → 1.0 occupied, 254 → 0.004 free, 205 → 0.196 (not < 0.196) unknown
        let img = Pgm { width: 3, height: 2, maxval: 255, pixels: vec![0, 254, 205, 128, 50, 255] };
        let d = image_to_occupancy(&img, &T).unwrap();
        // the image's bottom row (128, 50, 255) is grid row 0
        assert_eq!(d, vec![-1, 100, 0, 100, 0, -1]);
        let s = Thresholds { mode: MapMode::Scale, ..T };
        let d = image_to_occupancy(&img, &s).unwrap();
        let mid = ((1.0 - 128.0 / 255.0 - 0.196) / (0.65 - 0.196) * 100.0f64).round() as i8;
        assert_eq!(d[0], mid);
        let r = Thresholds { mode: MapMode::Raw, ..T };
        let d = image_to_occupancy(&img, &r).unwrap();
        assert_eq!(d, vec![-1, 50, -1, 0, -1, -1]);
        let n = Thresholds { negate: true, ..T };
        assert_eq!(image_to_occupancy(&img, &n).unwrap()[3], 0);
        // saving: trinary round trip of the three saver values
        let data = vec![0i8, 100, -1, 50];
        let px = occupancy_to_image(&data, 2, 2, &Thresholds { free_thresh: 0.25, ..T }).unwrap();
        assert_eq!(px, vec![205, 205, 254, 0]);
        let back = image_to_occupancy(
            &Pgm { width: 2, height: 2, maxval: 255, pixels: px.iter().map(|&v| v as u16).collect() },
            &T,
        )
        .unwrap();
        assert_eq!(back, vec![0, 100, -1, -1]);
        assert_eq!(costmap_values(&[-1, 0, 100, 50], 100, false).unwrap(), vec![255, 0, 254, 127]);
        assert!(image_to_occupancy(&img, &Thresholds { free_thresh: 0.9, ..T }).is_err());
        assert!(MapMode::parse("ternary").is_err());
    }
}
