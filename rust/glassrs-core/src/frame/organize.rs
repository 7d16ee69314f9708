//! Unordered point clouds (PointCloud2, numpy) organised into frames by ring and azimuth bin.
//!
//! Rules (also in `docs/io.md`):
//! - **Rows.** A point's ring id comes from the cloud's `ring` field, or — for clouds without one —
//!   from the nearest entry of the sensor's elevation table (`elevation_table_deg[id]`), within half
//!   the smallest spacing of the table; points farther from every entry are dropped and counted
//!   (`unmatched`). Rows are ordered by each ring's median elevation, so ring 0 is the lowest even when
//!   the ids are not (VLP-16 laser ids are interleaved); [`OrganizeReport::ring_of_row`] says which id
//!   went to which row and [`OrganizeReport::reordered`] whether the order differs from the ids.
//!   A ring without points takes its table elevation when a table is given (and sorts by it), else it
//!   goes above the others and its elevation is extrapolated from the others' mean spacing (≤ 90°).
//! - **Columns.** Bins of `360° / columns` by azimuth `atan2(y, x)` in `[0°, 360°)`, column 0 starting
//!   at 0°; or a per-point column index given by the caller (organised clouds keep their layout). A
//!   column's azimuth is the circular mean of the azimuths of its points (the bin centre, or an
//!   interpolation between neighbouring columns, where nothing fell).
//! - **Per point.** range = |(x, y, z)|; x, y, z, intensity and time are copied unchanged. A point with
//!   a non-finite coordinate or range 0 is "no return" and is not placed (`no_return`).
//! - **Two points in one cell.** With `returns = 1` the nearer point is kept (ties: the first in input
//!   order); with `returns = 2` the nearest goes to layer 0 and the farthest of the others to layer 1
//!   (a dual-return cloud keeps both echoes; a cell with one point has NaN in layer 1). Every point that
//!   is not kept is counted in `duplicates`.

use crate::error::{Error, Result};
use crate::frame::Frame;

/// Per-point arrays of an unordered cloud (all the same length). Borrowed, never copied.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cloud<'a> {
    /// x in metres (sensor frame, forward).
    pub x: &'a [f32],
    /// y in metres (left).
    pub y: &'a [f32],
    /// z in metres (up).
    pub z: &'a [f32],
    /// Intensity on the sensor's scale (0 where absent).
    pub intensity: Option<&'a [f32]>,
    /// Ring (laser) id per point, `< rings`; absent: assigned from the elevation table.
    pub ring: Option<&'a [u16]>,
    /// Seconds from the frame timestamp, copied into `time_offset` (0 where absent).
    pub time: Option<&'a [f32]>,
    /// Column index per point, `< columns` (organised clouds); absent: binned by azimuth.
    pub column: Option<&'a [u32]>,
}

/// How many columns the frame has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Columns {
    /// Exactly this many columns of `360° / n`.
    Count(usize),
    /// Columns of about this many degrees: `n = round(360 / deg)`, the bins are `360° / n` wide.
    ResolutionDeg(f64),
}

impl Default for Columns {
    fn default() -> Self {
        Columns::ResolutionDeg(0.2)
    }
}

/// Options of [`organize`].
#[derive(Debug, Clone, PartialEq)]
pub struct OrganizeOptions {
    /// Number of rings (rows). With an elevation table it must equal the table's length.
    pub rings: usize,
    /// Column count or azimuth resolution (default 0.2°). Ignored when the cloud gives column
    /// indices together with [`OrganizeOptions::columns_given`].
    pub columns: Columns,
    /// Column count when the cloud carries per-point column indices (organised clouds).
    pub columns_given: Option<usize>,
    /// Elevation in degrees of each ring id (the sensor's table), needed when the cloud has no ring.
    pub elevation_table_deg: Option<Vec<f32>>,
    /// 1: keep the nearer point of a cell; 2: nearest in layer 0, farthest in layer 1.
    pub returns: usize,
    /// Timestamp of the frame (seconds).
    pub timestamp: f64,
}

impl Default for OrganizeOptions {
    fn default() -> Self {
        OrganizeOptions {
            rings: 16,
            columns: Columns::default(),
            columns_given: None,
            elevation_table_deg: None,
            returns: 1,
            timestamp: 0.0,
        }
    }
}

/// What [`organize`] did with the points.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct OrganizeReport {
    /// Ring id of the cloud stored in each row (row 0 = lowest elevation).
    pub ring_of_row: Vec<u16>,
    /// True when rows are not in ring-id order (the ids were not sorted by elevation).
    pub reordered: bool,
    /// Points stored in the frame.
    pub placed: usize,
    /// Points with a non-finite coordinate or range 0 (not placed).
    pub no_return: usize,
    /// Points not kept because a nearer (or, with 2 layers, a farther) point took their cell.
    pub duplicates: usize,
    /// Points of a ring-less cloud whose elevation matched no entry of the table (not placed).
    pub unmatched: usize,
}

const MAX_COLUMNS: usize = 1 << 20;
const MAX_CELLS: usize = 1 << 26;

fn check_len(name: &str, len: usize, n: usize) -> Result<()> {
    if len != n {
        return Err(Error::input(
            name,
            format!("{n} values (one per point, like x)"),
            format!("{len} values"),
        ));
    }
    Ok(())
}

fn azimuth_deg(x: f32, y: f32) -> f64 {
    let a = (y as f64).atan2(x as f64).to_degrees();
    if a < 0.0 {
        // -0.0 and tiny negatives wrap to just below 360; keep the result in [0, 360)
        let w = a + 360.0;
        if w >= 360.0 {
            0.0
        } else {
            w
        }
    } else {
        a
    }
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let mid = n / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let hi = *m;
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    }
}

/// Organise an unordered cloud into a [`Frame`] (see the module docs for every rule).
pub fn organize(cloud: &Cloud<'_>, opts: &OrganizeOptions) -> Result<(Frame, OrganizeReport)> {
    let n = cloud.x.len();
    check_len("y", cloud.y.len(), n)?;
    check_len("z", cloud.z.len(), n)?;
    if let Some(v) = cloud.intensity {
        check_len("intensity", v.len(), n)?;
    }
    if let Some(v) = cloud.ring {
        check_len("ring", v.len(), n)?;
    }
    if let Some(v) = cloud.time {
        check_len("time", v.len(), n)?;
    }
    if let Some(v) = cloud.column {
        check_len("column", v.len(), n)?;
    }
    let rings = opts.rings;
    if rings == 0 || rings > u16::MAX as usize {
        return Err(Error::input("rings", "1 to 65535", rings));
    }
    if !(1..=2).contains(&opts.returns) {
        return Err(Error::input("returns", "1 or 2", opts.returns));
    }
    let table = match &opts.elevation_table_deg {
        Some(t) => {
            if t.len() != rings {
                return Err(Error::input(
                    "elevation_table_deg",
                    format!("{rings} values (one per ring id)"),
                    format!("{} values", t.len()),
                ));
            }
            if let Some(i) = t.iter().position(|v| !v.is_finite() || v.abs() > 90.0) {
                return Err(Error::input(
                    &format!("elevation_table_deg[{i}]"),
                    "a finite angle in [-90°, 90°]",
                    t[i],
                ));
            }
            Some(t.as_slice())
        }
        None => None,
    };
    if cloud.ring.is_none() && table.is_none() {
        return Err(Error::input(
            "ring",
            "a ring field, or the sensor's elevation table to assign rings by elevation",
            "neither",
        ));
    }
    let columns = match (cloud.column, opts.columns_given) {
        (Some(_), Some(c)) => c,
        (Some(_), None) => {
            return Err(Error::input("columns_given", "the column count of an organised cloud", "none"));
        }
        (None, _) => match opts.columns {
            Columns::Count(c) => c,
            Columns::ResolutionDeg(d) => {
                if !(d.is_finite() && d > 0.0) {
                    return Err(Error::input("azimuth resolution", "a positive number of degrees", d));
                }
                (360.0 / d).round().max(1.0) as usize
            }
        },
    };
    if columns == 0 || columns > MAX_COLUMNS {
        return Err(Error::input("columns", format!("1 to {MAX_COLUMNS}"), columns));
    }
    if rings * columns > MAX_CELLS {
        return Err(Error::input(
            "rings × columns",
            format!("at most {MAX_CELLS} cells"),
            format!("{rings} × {columns}"),
        ));
    }
    let col_width = 360.0 / columns as f64;

    // Table lookup: nearest entry within half the smallest spacing.
    let sorted_table: Option<(Vec<(f64, u16)>, f64)> = table.map(|t| {
        let mut s: Vec<(f64, u16)> = t.iter().enumerate().map(|(i, &e)| (e as f64, i as u16)).collect();
        s.sort_by(|a, b| a.0.total_cmp(&b.0));
        let min_gap = s.windows(2).map(|w| w[1].0 - w[0].0).fold(f64::INFINITY, f64::min);
        let tol = if min_gap.is_finite() { 0.5 * min_gap } else { 90.0 };
        (s, tol)
    });

    let mut report = OrganizeReport::default();
    // Per valid point: (ring id, column, range, input index, azimuth in degrees).
    let mut pts: Vec<(u16, u32, f64, u32, f64)> = Vec::with_capacity(n);
    // Per ring: sines of the points' elevations (the median of the sines is the sine of the median).
    let mut sin_by_ring: Vec<Vec<f64>> = vec![Vec::new(); rings];
    for i in 0..n {
        let (x, y, z) = (cloud.x[i], cloud.y[i], cloud.z[i]);
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            report.no_return += 1;
            continue;
        }
        let r = ((x as f64).powi(2) + (y as f64).powi(2) + (z as f64).powi(2)).sqrt();
        if r == 0.0 {
            report.no_return += 1;
            continue;
        }
        let sin_el = (z as f64 / r).clamp(-1.0, 1.0);
        let ring = match cloud.ring {
            Some(rg) => {
                let id = rg[i];
                if id as usize >= rings {
                    return Err(Error::input(
                        &format!("ring[{i}]"),
                        format!("a ring id below rings = {rings}"),
                        id,
                    ));
                }
                id
            }
            None => {
                let (s, tol) = sorted_table.as_ref().expect("table checked above");
                let el = sin_el.asin().to_degrees();
                let k = s.partition_point(|e| e.0 < el);
                let mut best: Option<(f64, u16)> = None;
                for j in [k.wrapping_sub(1), k] {
                    if let Some(&(e, id)) = s.get(j) {
                        let d = (e - el).abs();
                        if best.is_none_or(|b| d < b.0) {
                            best = Some((d, id));
                        }
                    }
                }
                match best {
                    Some((d, id)) if d <= *tol => id,
                    _ => {
                        report.unmatched += 1;
                        continue;
                    }
                }
            }
        };
        let az = azimuth_deg(x, y);
        let col = match cloud.column {
            Some(c) => {
                let c = c[i];
                if c as usize >= columns {
                    return Err(Error::input(
                        &format!("column[{i}]"),
                        format!("below columns = {columns}"),
                        c,
                    ));
                }
                c
            }
            None => ((az / col_width) as usize).min(columns - 1) as u32,
        };
        sin_by_ring[ring as usize].push(sin_el);
        pts.push((ring, col, r, i as u32, az));
    }

    // Row order: rings with points by median elevation, empty rings by table or on top.
    let mut keyed: Vec<(f64, u16)> = Vec::new();
    let mut unkeyed: Vec<u16> = Vec::new();
    let mut med = vec![f64::NAN; rings];
    for (id, e) in sin_by_ring.iter_mut().enumerate() {
        if !e.is_empty() {
            med[id] = median(e).asin().to_degrees();
            keyed.push((med[id], id as u16));
        } else if let Some(t) = table {
            keyed.push((t[id] as f64, id as u16));
        } else {
            unkeyed.push(id as u16);
        }
    }
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut ring_of_row: Vec<u16> = keyed.iter().map(|k| k.1).collect();
    ring_of_row.extend(&unkeyed);
    let mut elev: Vec<f64> = keyed.iter().map(|k| k.0).collect();
    // Extrapolate empty rings above the known ones.
    let step = if elev.len() >= 2 { (elev[elev.len() - 1] - elev[0]) / (elev.len() - 1) as f64 } else { 1.0 };
    let step = if step > 0.0 { step } else { 1.0 };
    let base = elev.last().copied();
    for k in 0..unkeyed.len() {
        let e = match base {
            Some(b) => b + step * (k + 1) as f64,
            None => (k as f64) - (rings as f64 - 1.0) / 2.0,
        };
        elev.push(e.clamp(-90.0, 90.0));
    }
    report.reordered = ring_of_row.iter().enumerate().any(|(r, &id)| r != id as usize);
    let mut row_of_ring = vec![0usize; rings];
    for (row, &id) in ring_of_row.iter().enumerate() {
        row_of_ring[id as usize] = row;
    }

    // Cell selection: nearest in layer 0, farthest of the rest in layer 1.
    let cells = rings * columns;
    let mut first = vec![u32::MAX; cells];
    for (k, &(ring, col, r, _, _)) in pts.iter().enumerate() {
        let cell = row_of_ring[ring as usize] * columns + col as usize;
        let cur = first[cell];
        if cur == u32::MAX || r < pts[cur as usize].2 {
            first[cell] = k as u32;
        }
    }
    let mut second = vec![u32::MAX; if opts.returns == 2 { cells } else { 0 }];
    if opts.returns == 2 {
        for (k, &(ring, col, r, _, _)) in pts.iter().enumerate() {
            let cell = row_of_ring[ring as usize] * columns + col as usize;
            if first[cell] == k as u32 {
                continue;
            }
            let cur = second[cell];
            if cur == u32::MAX || r > pts[cur as usize].2 {
                second[cell] = k as u32;
            }
        }
    }

    let mut f = Frame::new(rings, columns, opts.returns)?;
    f.timestamp = opts.timestamp;
    // Column azimuth: mean of the points' azimuths as offsets from the column's first point, each
    // offset wrapped into (-180°, 180°] (a circular mean without trigonometry).
    let mut az_ref = vec![f64::NAN; columns];
    let mut az_off = vec![0.0f64; columns];
    let mut hits = vec![0u32; columns];
    for (layer, sel) in [(0usize, &first), (1usize, &second)] {
        for (cell, &k) in sel.iter().enumerate() {
            if k == u32::MAX {
                continue;
            }
            let (_, col, r, i, az) = pts[k as usize];
            let i = i as usize;
            let o = layer * cells + cell;
            f.range[o] = r as f32;
            f.x[o] = cloud.x[i];
            f.y[o] = cloud.y[i];
            f.z[o] = cloud.z[i];
            if let Some(v) = cloud.intensity {
                f.intensity[o] = v[i];
            }
            if let Some(v) = cloud.time {
                f.time_offset[o] = v[i];
            }
            report.placed += 1;
            let c = col as usize;
            if hits[c] == 0 {
                az_ref[c] = az;
            } else {
                let mut d = az - az_ref[c];
                if d > 180.0 {
                    d -= 360.0;
                } else if d <= -180.0 {
                    d += 360.0;
                }
                az_off[c] += d;
            }
            hits[c] += 1;
        }
    }
    report.duplicates = pts.len() - report.placed;

    // Column azimuths.
    let mean: Vec<Option<f64>> = (0..columns)
        .map(|c| (hits[c] > 0).then(|| (az_ref[c] + az_off[c] / hits[c] as f64).rem_euclid(360.0)))
        .collect();
    if cloud.column.is_none() {
        for (c, (a, m)) in f.azimuth_deg.iter_mut().zip(&mean).enumerate() {
            *a = m.unwrap_or((c as f64 + 0.5) * col_width) as f32;
        }
    } else {
        fill_column_azimuths(&mean, &mut f.azimuth_deg);
    }
    for a in f.azimuth_deg.iter_mut() {
        if *a >= 360.0 {
            *a -= 360.0;
        }
    }
    f.elevation_deg = elev.iter().map(|&e| e as f32).collect();
    // f32 rounding can only merge neighbours, never invert them; keep the order strict where equal.
    f.validate()?;
    report.ring_of_row = ring_of_row;
    Ok((f, report))
}

/// Azimuths of an organised cloud's columns: the known ones unwrapped along the column index, the
/// others interpolated linearly between (and extended past) their known neighbours.
fn fill_column_azimuths(mean: &[Option<f64>], out: &mut [f32]) {
    let columns = mean.len();
    let known: Vec<(usize, f64)> = mean.iter().enumerate().filter_map(|(c, m)| m.map(|a| (c, a))).collect();
    if known.is_empty() {
        for (c, o) in out.iter_mut().enumerate() {
            *o = (c as f64 * 360.0 / columns as f64) as f32;
        }
        return;
    }
    // unwrap so that successive known azimuths differ by less than 180°
    let mut unwrapped = Vec::with_capacity(known.len());
    let mut prev = known[0].1;
    for &(c, a) in &known {
        let mut u = a;
        while u - prev > 180.0 {
            u -= 360.0;
        }
        while u - prev < -180.0 {
            u += 360.0;
        }
        unwrapped.push((c, u));
        prev = u;
    }
    let slope = if unwrapped.len() >= 2 {
        let (c0, a0) = unwrapped[0];
        let (c1, a1) = unwrapped[unwrapped.len() - 1];
        (a1 - a0) / (c1 - c0) as f64
    } else {
        360.0 / columns as f64
    };
    let mut j = 0;
    for (c, o) in out.iter_mut().enumerate() {
        while j + 1 < unwrapped.len() && unwrapped[j + 1].0 <= c {
            j += 1;
        }
        let (cj, aj) = unwrapped[j];
        let a = if cj == c {
            aj
        } else if c < cj || j + 1 == unwrapped.len() {
            aj + slope * (c as f64 - cj as f64)
        } else {
            let (ck, ak) = unwrapped[j + 1];
            aj + (ak - aj) * (c - cj) as f64 / (ck - cj) as f64
        };
        *o = a.rem_euclid(360.0) as f32;
    }
}

/// The elevation table (degrees, by laser id) of a sensor: VLP-16 (ids interleaved: even ids
/// −15…−1°, odd ids +1…+15°) or RS-16 (channels 0–7 = −15…−1°, 8–15 = +15…+1°).
pub fn elevation_table(sensor: &str) -> Result<Vec<f32>> {
    let s = sensor.to_ascii_uppercase().replace(['_', ' '], "-");
    match s.as_str() {
        "VLP-16" | "VLP16" | "PUCK" => {
            Ok((0..16).map(|id| if id % 2 == 0 { -15.0 + id as f32 } else { id as f32 }).collect())
        }
        "RS-16" | "RS16" | "RS-LIDAR-16" => Ok((0..16)
            .map(|c| if c < 8 { -15.0 + 2.0 * c as f32 } else { 15.0 - 2.0 * (c - 8) as f32 })
            .collect()),
        _ => Err(Error::input("sensor", "VLP-16 or RS-16", sensor)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vlp() -> Vec<f32> {
        elevation_table("VLP-16").unwrap()
    }

    /// Points of a known frame: ring id = laser id (interleaved), azimuth at bin centres.
    #[allow(clippy::type_complexity)]
    fn known(columns: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u16>, Vec<f32>) {
        let t = vlp();
        let (mut x, mut y, mut z, mut ring, mut r) = (vec![], vec![], vec![], vec![], vec![]);
        for c in (0..columns).rev() {
            for (id, &e) in t.iter().enumerate() {
                let az = ((c as f64 + 0.5) * 360.0 / columns as f64).to_radians();
                let el = (e as f64).to_radians();
                let d = 1.0 + ((id * 7 + c * 3) % 50) as f64;
                x.push((d * el.cos() * az.cos()) as f32);
                y.push((d * el.cos() * az.sin()) as f32);
                z.push((d * el.sin()) as f32);
                ring.push(id as u16);
                r.push(d as f32);
            }
        }
        (x, y, z, ring, r)
    }

    #[test]
    fn vlp16_tables() {
        assert_eq!(vlp()[..4], [-15.0, 1.0, -13.0, 3.0]);
        assert_eq!(vlp()[15], 15.0);
        let rs = elevation_table("RS-16").unwrap();
        assert_eq!((rs[0], rs[7], rs[8], rs[15]), (-15.0, -1.0, 15.0, 1.0));
        assert!(elevation_table("HDL-64").is_err());
    }

    #[test]
    fn interleaved_ids_are_reordered_by_elevation() {
        let (x, y, z, ring, r) = known(36);
        let cloud = Cloud { x: &x, y: &y, z: &z, ring: Some(&ring), ..Default::default() };
        let opts = OrganizeOptions { columns: Columns::Count(36), ..Default::default() };
        let (f, rep) = organize(&cloud, &opts).unwrap();
        assert!(rep.reordered);
        assert_eq!(rep.ring_of_row[..4], [0, 2, 4, 6]);
        assert_eq!(rep.ring_of_row[8..10], [1, 3]);
        assert_eq!((rep.placed, rep.duplicates, rep.no_return), (16 * 36, 0, 0));
        for (row, e) in f.elevation_deg.iter().enumerate() {
            assert!((e - (-15.0 + 2.0 * row as f32)).abs() < 1e-4, "row {row}: {e}");
        }
        for (c, a) in f.azimuth_deg.iter().enumerate() {
            assert!((a - (c as f32 + 0.5) * 10.0).abs() < 1e-3);
        }
        // the point of laser id 1 (el +1°) at column 35 was the 2nd point of the cloud
        let row = 8;
        assert!((f.range[f.index(0, row, 35)] - r[1]).abs() < 1e-5);
        assert_eq!(f.x[f.index(0, row, 35)], x[1]);
    }

    #[test]
    fn ringless_cloud_uses_the_table() {
        let (x, y, z, ring, _) = known(36);
        let with = Cloud { x: &x, y: &y, z: &z, ring: Some(&ring), ..Default::default() };
        let without = Cloud { x: &x, y: &y, z: &z, ..Default::default() };
        let opts = OrganizeOptions { columns: Columns::Count(36), ..Default::default() };
        let a = organize(&with, &opts).unwrap().0;
        let err = organize(&without, &opts).unwrap_err();
        assert!(err.to_string().contains("elevation table"));
        let opts2 = OrganizeOptions { elevation_table_deg: Some(vlp()), ..opts };
        let (b, rep) = organize(&without, &opts2).unwrap();
        assert_eq!(a, b);
        assert_eq!(rep.unmatched, 0);
        // 40° up matches no VLP-16 laser
        let (xs, ys, zs) = ([1.0f32], [0.0f32], [0.84f32]);
        let c = Cloud { x: &xs, y: &ys, z: &zs, ..Default::default() };
        let rep = organize(&c, &opts2).unwrap().1;
        assert_eq!((rep.unmatched, rep.placed), (1, 0));
    }

    #[test]
    fn duplicate_cells_keep_the_nearer_or_both() {
        let x = [2.0f32, 1.0, 3.0, 1.0];
        let y = [0.0f32; 4];
        let z = [0.0f32; 4];
        let ring = [0u16; 4];
        let c = Cloud { x: &x, y: &y, z: &z, ring: Some(&ring), ..Default::default() };
        let opts = OrganizeOptions { rings: 1, columns: Columns::Count(4), ..Default::default() };
        let (f, rep) = organize(&c, &opts).unwrap();
        assert_eq!(f.range[0], 1.0);
        assert_eq!((rep.placed, rep.duplicates), (1, 3));
        let (f, rep) = organize(&c, &OrganizeOptions { returns: 2, ..opts }).unwrap();
        assert_eq!((f.range[0], f.range[4]), (1.0, 3.0));
        assert_eq!((rep.placed, rep.duplicates), (2, 2));
        assert!(f.range[1].is_nan() && f.range[5].is_nan());
    }

    #[test]
    fn bad_input_is_an_error() {
        let v = [1.0f32, 2.0];
        let short = [1.0f32];
        let c = Cloud { x: &v, y: &short, z: &v, ring: Some(&[0, 0]), ..Default::default() };
        assert!(organize(&c, &OrganizeOptions::default()).unwrap_err().to_string().contains("y:"));
        let c = Cloud { x: &v, y: &v, z: &v, ring: Some(&[0, 16]), ..Default::default() };
        let e = organize(&c, &OrganizeOptions::default()).unwrap_err().to_string();
        assert!(e.contains("ring[1]") && e.contains("16"), "{e}");
        let c = Cloud { x: &v, y: &v, z: &v, ring: Some(&[0, 0]), ..Default::default() };
        for opts in [
            OrganizeOptions { columns: Columns::ResolutionDeg(0.0), ..Default::default() },
            OrganizeOptions { columns: Columns::Count(0), ..Default::default() },
            OrganizeOptions { rings: 0, ..Default::default() },
            OrganizeOptions { rings: 60_000, columns: Columns::Count(1 << 20), ..Default::default() },
            OrganizeOptions { returns: 3, ..Default::default() },
            OrganizeOptions { elevation_table_deg: Some(vec![0.0; 3]), ..Default::default() },
        ] {
            assert!(matches!(organize(&c, &opts), Err(Error::Input(_))), "{opts:?}");
        }
    }

    #[test]
    fn nan_and_zero_points_are_no_return_and_empty_rings_are_filled() {
        let x = [f32::NAN, 0.0, 5.0, 4.0];
        let y = [0.0f32, 0.0, 0.0, 0.0];
        let z = [0.0f32, 0.0, 0.0, 4.0];
        let ring = [0u16, 0, 0, 2];
        let c = Cloud { x: &x, y: &y, z: &z, ring: Some(&ring), ..Default::default() };
        let (f, rep) = organize(&c, &OrganizeOptions { rings: 4, ..Default::default() }).unwrap();
        assert_eq!((rep.no_return, rep.placed), (2, 2));
        assert_eq!(f.columns, 1800);
        // rings 0 (0°) and 2 (45°) have points; 1 and 3 go on top, 45° apart, at most straight up
        assert_eq!(rep.ring_of_row, vec![0, 2, 1, 3]);
        assert_eq!(f.elevation_deg, vec![0.0, 45.0, 90.0, 90.0]);
        assert!(f.validate().is_ok());
    }

    #[test]
    fn organised_columns_keep_the_layout() {
        // 1 ring, 4 columns given, azimuths 350°, (empty), 10°, 20°: unwrapped interpolation
        let az = [350f64, 0.0, 10.0, 20.0];
        let x: Vec<f32> = az.iter().map(|a| a.to_radians().cos() as f32).collect();
        let mut y: Vec<f32> = az.iter().map(|a| a.to_radians().sin() as f32).collect();
        y[1] = f32::NAN;
        let z = [0.0f32; 4];
        let col = [0u32, 1, 2, 3];
        let c = Cloud {
            x: &x,
            y: &y,
            z: &z,
            ring: Some(&[0, 0, 0, 0]),
            column: Some(&col),
            ..Default::default()
        };
        let (f, _) =
            organize(&c, &OrganizeOptions { rings: 1, columns_given: Some(4), ..Default::default() })
                .unwrap();
        let want = [350.0, 0.0, 10.0, 20.0];
        for (a, w) in f.azimuth_deg.iter().zip(want) {
            let d = (a - w).rem_euclid(360.0);
            assert!(d.min(360.0 - d) < 1e-3, "{:?}", f.azimuth_deg);
        }
    }
}
