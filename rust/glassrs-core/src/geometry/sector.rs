//! Sector histograms of points projected on a plane (the first local-structure feature of Ye et al.
//! 2023): counts of points per angular sector about the origin, sector 0 starting at +x′ and the
//! sectors running counter-clockwise (towards +y′).

/// Counts per sector of `sectors` equal sectors; points at the origin are skipped.
pub fn histogram(points: impl IntoIterator<Item = (f64, f64)>, sectors: usize, out: &mut Vec<u32>) {
    out.clear();
    out.resize(sectors, 0);
    if sectors == 0 {
        return;
    }
    let w = std::f64::consts::TAU / sectors as f64;
    for (x, y) in points {
        if x == 0.0 && y == 0.0 {
            continue;
        }
        let a = y.atan2(x).rem_euclid(std::f64::consts::TAU);
        let k = ((a / w) as usize).min(sectors - 1);
        out[k] += 1;
    }
}

/// The fullest sector of each side: (right: the half-plane x′ > 0, sectors around 0; left: x′ < 0),
/// each as a sector index, or `None` when that side is empty. The sides are split by the y′ axis
/// (sector boundaries at ±90°: with 36 sectors, sectors 27…35 and 0…8 are right, 9…26 left).
pub fn side_peaks(h: &[u32]) -> (Option<usize>, Option<usize>) {
    let s = h.len();
    let mut right: Option<usize> = None;
    let mut left: Option<usize> = None;
    for (k, &c) in h.iter().enumerate() {
        if c == 0 {
            continue;
        }
        // centre angle of the sector
        let a = (k as f64 + 0.5) / s as f64 * 360.0;
        let is_right = !(90.0..270.0).contains(&a);
        let slot = if is_right { &mut right } else { &mut left };
        if slot.is_none_or(|b| c > h[b]) {
            *slot = Some(k);
        }
    }
    (right, left)
}

/// Angular distance in sectors between sector `k` and the axis direction `axis_deg` (0 = +x′,
/// 180 = −x′): the distance from the axis to the sector's centre, in sector widths, minus ½.
pub fn sectors_from_axis(k: usize, sectors: usize, axis_deg: f64) -> f64 {
    let w = 360.0 / sectors as f64;
    let centre = (k as f64 + 0.5) * w;
    let d = (centre - axis_deg).rem_euclid(360.0);
    let d = d.min(360.0 - d);
    d / w - 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sectors_of_synthetic_patches() {
        // a horizontal ellipse (dense along x′): peaks on the x′ axis on both sides
        let mut pts = Vec::new();
        for r in -2i32..=2 {
            for c in -40i32..=40 {
                pts.push((c as f64 * 0.005, r as f64 * 0.05));
            }
        }
        let mut h = Vec::new();
        histogram(pts.iter().copied(), 36, &mut h);
        assert_eq!(h.iter().sum::<u32>() as usize, pts.len() - 1);
        let (r, l) = side_peaks(&h);
        let (r, l) = (r.unwrap(), l.unwrap());
        assert!(r == 0 || r == 35, "right peak {r}");
        assert!(l == 17 || l == 18, "left peak {l}");
        assert!(sectors_from_axis(r, 36, 0.0) <= 0.0);
        assert!(sectors_from_axis(l, 36, 180.0) <= 0.0);
        // a vertical stripe (a pillar seen head-on): peaks near ±90°
        let mut pts = Vec::new();
        for r in -10i32..=10 {
            for c in -2i32..=2 {
                pts.push((c as f64 * 0.005, r as f64 * 0.03));
            }
        }
        histogram(pts.iter().copied(), 36, &mut h);
        let (r, l) = side_peaks(&h);
        assert!(sectors_from_axis(r.unwrap(), 36, 0.0) >= 6.0, "{r:?} {h:?}");
        assert!(sectors_from_axis(l.unwrap(), 36, 180.0) >= 6.0, "{l:?}");
        // exact sector of known angles
        histogram([(1.0, 0.01), (-1.0, 0.01), (0.0, 1.0), (1.0, -0.01)], 36, &mut h);
        assert_eq!((h[0], h[17], h[9], h[35]), (1, 1, 1, 1));
        assert_eq!(sectors_from_axis(16, 36, 180.0), 1.0);
        assert_eq!(sectors_from_axis(1, 36, 0.0), 1.0);
        assert_eq!(sectors_from_axis(34, 36, 0.0), 1.0);
    }
}
