//! Neighbourhoods on the ring × column layout of a spinning LiDAR: the columns whose azimuth lies
//! within an angle of a given column and the rings whose elevation lies within an angle of a given
//! elevation. A frame is organised by firing, so these windows replace a k-d tree: a query costs
//! nothing but the points it returns.

/// Column geometry of one frame: the mean signed azimuth step between consecutive columns and
/// whether the columns close a full rotation (then windows wrap around).
#[derive(Debug, Clone, Copy)]
pub struct Columns {
    /// Number of columns.
    pub n: usize,
    /// Mean |azimuth step| between consecutive columns, degrees (> 0).
    pub step_deg: f64,
    /// Windows wrap around the ring's end.
    pub wrap: bool,
}

impl Columns {
    /// From the frame's column azimuths (degrees, consecutive columns one firing apart).
    pub fn new(azimuth_deg: &[f32]) -> Columns {
        let n = azimuth_deg.len();
        if n < 2 {
            return Columns { n, step_deg: 360.0, wrap: false };
        }
        let mut sum = 0.0f64;
        let mut cnt = 0usize;
        for w in azimuth_deg.windows(2) {
            let d = (w[1] as f64 - w[0] as f64 + 540.0).rem_euclid(360.0) - 180.0;
            if d.is_finite() && d.abs() < 10.0 {
                sum += d.abs();
                cnt += 1;
            }
        }
        let step = if cnt > 0 { (sum / cnt as f64).max(1e-6) } else { 360.0 / n as f64 };
        let wrap = step * n as f64 >= 359.0;
        Columns { n, step_deg: step, wrap }
    }

    /// Columns within `half_deg` of column `c` (its own column included), as at most two index
    /// ranges (two when the window wraps round the end of a full rotation).
    pub fn window(&self, c: usize, half_deg: f64) -> [std::ops::Range<usize>; 2] {
        let n = self.n;
        let k = ((half_deg / self.step_deg).ceil() as usize).saturating_add(1);
        if n == 0 {
            return [0..0, 0..0];
        }
        if 2 * k + 1 >= n {
            return [0..n, 0..0];
        }
        let lo = c as isize - k as isize;
        let hi = c + k + 1;
        if self.wrap {
            if lo < 0 {
                return [(n as isize + lo) as usize..n, 0..hi];
            }
            if hi > n {
                return [lo as usize..n, 0..hi - n];
            }
            [lo as usize..hi, 0..0]
        } else {
            [lo.max(0) as usize..hi.min(n), 0..0]
        }
    }

    /// The column `k` steps from `c` (negative: backwards), wrapped or clipped; `None` past the
    /// end of a partial rotation.
    #[inline]
    pub fn offset(&self, c: usize, k: isize) -> Option<usize> {
        let j = c as isize + k;
        if self.wrap {
            Some(j.rem_euclid(self.n as isize) as usize)
        } else {
            (j >= 0 && (j as usize) < self.n).then_some(j as usize)
        }
    }
}

/// Rings whose elevation lies within `half_deg` of `elevation_deg` (ascending elevations; a
/// contiguous range).
pub fn ring_window(elevations_deg: &[f32], elevation_deg: f64, half_deg: f64) -> std::ops::Range<usize> {
    let lo = elevations_deg.partition_point(|&e| (e as f64) < elevation_deg - half_deg);
    let hi = elevations_deg.partition_point(|&e| (e as f64) <= elevation_deg + half_deg);
    lo..hi.max(lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cover_the_angle_and_wrap() {
        // clockwise spin like a VLP-16: azimuth falls by 0.2° a column
        let az: Vec<f32> = (0..1800).map(|c| (90.0 - 0.2 * c as f32).rem_euclid(360.0)).collect();
        let cols = Columns::new(&az);
        assert!((cols.step_deg - 0.2).abs() < 1e-4 && cols.wrap);
        let [a, b] = cols.window(900, 1.0);
        assert_eq!((a.clone(), b.len()), (894..907, 0));
        // every column within 1° of column 900 is inside the window
        for c in 0..1800 {
            let d = ((az[c] - az[900] + 540.0).rem_euclid(360.0) - 180.0).abs();
            if d <= 1.0 {
                assert!(a.contains(&c), "{c}");
            }
        }
        let [a, b] = cols.window(2, 1.0);
        assert_eq!((a, b), (1796..1800, 0..9));
        let [a, b] = cols.window(1798, 1.0);
        assert_eq!((a, b), (1792..1800, 0..5));
        assert_eq!(cols.offset(1799, 2), Some(1));
        // a partial rotation clips
        let part = Columns::new(&az[..300]);
        assert!(!part.wrap);
        let [a, b] = part.window(2, 1.0);
        assert!(a.start == 0 && (9..=10).contains(&a.end) && b.is_empty(), "{a:?}");
        assert_eq!(part.offset(299, 1), None);
        let el: Vec<f32> = (0..16).map(|r| -15.0 + 2.0 * r as f32).collect();
        assert_eq!(ring_window(&el, 0.0, 3.0), 6..10);
        assert_eq!(ring_window(&el, -15.0, 0.5), 0..1);
        assert_eq!(ring_window(&el, 40.0, 1.0), 16..16);
    }
}
