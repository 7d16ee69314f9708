//! Surface normals of occupied cells from the grid's local structure, and incidence angles.
//!
//! The normal of an occupied cell is the direction of least spread of the occupied cell centres
//! within `radius` cells (the eigenvector of the smaller eigenvalue of their 2×2 covariance),
//! turned towards the side with more free cells in the same window (so that it faces the space the
//! sensor sees it from). A cell with fewer than 3 occupied neighbours in the window has no normal
//! (NaN). The incidence angle of a beam on a cell is the angle between the beam's reversed
//! direction and the normal line, in [0°, 90°].

use crate::error::{Error, Result};

/// Unit normals (nx, ny) per cell, row-major (row 0 = lowest y); NaN for free cells and for
/// occupied cells whose neighbourhood does not fix a direction. `free` marks the cells known to be
/// free (used only for the orientation).
pub fn cell_normals(
    occupied: &[bool],
    free: &[bool],
    width: usize,
    height: usize,
    radius: usize,
) -> Result<Vec<[f32; 2]>> {
    let n = width * height;
    if occupied.len() != n || free.len() != n {
        return Err(Error::input(
            "occupied, free",
            format!("{n} cells each"),
            format!("{}, {}", occupied.len(), free.len()),
        ));
    }
    if radius == 0 || radius > 32 {
        return Err(Error::input("radius", "1 … 32 cells", radius));
    }
    let r = radius as i64;
    let (w, h) = (width as i64, height as i64);
    let mut out = vec![[f32::NAN; 2]; n];
    for i in 0..h {
        for j in 0..w {
            if !occupied[(i * w + j) as usize] {
                continue;
            }
            let (mut c, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
            let (mut fx, mut fy) = (0.0f64, 0.0f64);
            for di in -r..=r {
                let ii = i + di;
                if ii < 0 || ii >= h {
                    continue;
                }
                for dj in -r..=r {
                    let jj = j + dj;
                    if jj < 0 || jj >= w || di * di + dj * dj > r * r {
                        continue;
                    }
                    let k = (ii * w + jj) as usize;
                    let (x, y) = (dj as f64, di as f64);
                    if occupied[k] {
                        c += 1.0;
                        sx += x;
                        sy += y;
                        sxx += x * x;
                        sxy += x * y;
                        syy += y * y;
                    } else if free[k] {
                        fx += x;
                        fy += y;
                    }
                }
            }
            if c < 3.0 {
                continue;
            }
            let (mx, my) = (sx / c, sy / c);
            let (a, b, d) = (sxx / c - mx * mx, sxy / c - mx * my, syy / c - my * my);
            // smaller eigenvalue of [[a, b], [b, d]] and its eigenvector
            let tr = a + d;
            let disc = ((a - d) * (a - d) / 4.0 + b * b).sqrt();
            let lmin = tr / 2.0 - disc;
            if disc < 1e-9 {
                continue; // isotropic: no direction
            }
            let (mut nx, mut ny) = if b.abs() > 1e-12 {
                (lmin - d, b)
            } else if a < d {
                (1.0, 0.0)
            } else {
                (0.0, 1.0)
            };
            let norm = nx.hypot(ny);
            nx /= norm;
            ny /= norm;
            if nx * fx + ny * fy < 0.0 {
                nx = -nx;
                ny = -ny;
            }
            out[(i * w + j) as usize] = [nx as f32, ny as f32];
        }
    }
    Ok(out)
}

/// Incidence angle (degrees, 0 … 90) of a beam with direction (dx, dy) on a surface with normal
/// (nx, ny); NaN when the normal is NaN.
#[inline]
pub fn incidence_deg(dx: f64, dy: f64, nx: f64, ny: f64) -> f64 {
    let dn = dx.hypot(dy) * nx.hypot(ny);
    if dn.is_nan() || dn <= 0.0 {
        return f64::NAN;
    }
    ((dx * nx + dy * ny).abs() / dn).min(1.0).acos().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slanted_wall() {
        let (w, h) = (120, 120);
        let mut occ = vec![false; w * h];
        // a wall through the grid at 30° (cells whose centre is within half a cell of the line)
        let (a, c0) = (30f64.to_radians(), 20.0);
        let (nx, ny) = (-a.sin(), a.cos());
        for i in 0..h {
            for j in 0..w {
                let (x, y) = (j as f64 + 0.5, i as f64 + 0.5);
                if (nx * x + ny * (y - c0)).abs() < 0.5 {
                    occ[i * w + j] = true;
                }
            }
        }
        // free above the wall
        let free: Vec<bool> = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
                nx * x + ny * (y - c0) > 0.5
            })
            .collect();
        let n = cell_normals(&occ, &free, w, h, 3).unwrap();
        let (mut worst, mut sum, mut cnt) = (0f64, 0f64, 0usize);
        for i in 10..h - 10 {
            for j in 10..w - 10 {
                let v = n[i * w + j];
                if occ[i * w + j] && v[0].is_finite() {
                    let ang = ((v[0] as f64 * nx + v[1] as f64 * ny).clamp(-1.0, 1.0)).acos().to_degrees();
                    worst = worst.max(ang);
                    sum += ang;
                    cnt += 1;
                }
            }
        }
        let mean = sum / cnt as f64;
        eprintln!("30° wall: normals off by {mean:.2}° on average, {worst:.2}° at most over {cnt} cells");
        assert!(cnt > 100 && mean < 3.0 && worst < 6.5, "normal off by {mean}° mean, {worst}° max");
        assert!((incidence_deg(1.0, 0.0, 0.0, 1.0) - 90.0).abs() < 1e-9);
        assert!((incidence_deg(-1.0, -1.0, 1.0, 1.0)).abs() < 1e-5);
        assert!(incidence_deg(1.0, 0.0, f64::NAN, 0.0).is_nan());
    }
}
