//! Planes, the beam-aligned plane frame of Ye et al. 2023 (their Eq. 1–4), the range along a beam
//! to a plane (their Eq. 5) and least-squares plane fits.

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3};

/// A plane `A x + B y + C z + D = 0` with unit normal `(A, B, C)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal (A, B, C).
    pub normal: Vector3<f64>,
    /// Offset D: `normal · x + d = 0` on the plane.
    pub d: f64,
}

impl Plane {
    /// The plane through `point` with the (not necessarily unit) `normal`; `None` for a zero
    /// or non-finite normal.
    pub fn from_point_normal(point: Vector3<f64>, normal: Vector3<f64>) -> Option<Plane> {
        let n = normal.try_normalize(1e-12)?;
        if !n.iter().all(|v| v.is_finite()) || !point.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some(Plane { normal: n, d: -n.dot(&point) })
    }

    /// Signed distance of `p` (positive on the side the normal points to).
    #[inline]
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) + self.d
    }

    /// Range along the beam of azimuth `theta` and elevation `phi` (radians; x = ρ cos φ cos θ,
    /// y = ρ cos φ sin θ, z = ρ sin φ) from the origin to the plane — Eq. 5 of Ye et al.:
    /// ρ = −D / (A cos φ cos θ + B cos φ sin θ + C sin φ). `None` when the beam is parallel to
    /// the plane or meets it behind the origin.
    #[inline]
    pub fn range_along(&self, theta: f64, phi: f64) -> Option<f64> {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let den = self.normal.x * cp * ct + self.normal.y * cp * st + self.normal.z * sp;
        if den.abs() < 1e-12 {
            return None;
        }
        let rho = -self.d / den;
        (rho.is_finite() && rho > 0.0).then_some(rho)
    }

    /// Range along the unit direction `dir` from the origin, as [`Plane::range_along`].
    #[inline]
    pub fn range_along_dir(&self, dir: &Vector3<f64>) -> Option<f64> {
        let den = self.normal.dot(dir);
        if den.abs() < 1e-12 {
            return None;
        }
        let rho = -self.d / den;
        (rho.is_finite() && rho > 0.0).then_some(rho)
    }
}

/// The frame of the plane G of Ye et al. 2023: origin at the peak point p, normal n along the beam
/// from the sensor to p, X′ = n × Z (Eq. 1), Y′ = X′ × n (Eq. 2), Z′ = −n (Eq. 3). With ROS
/// axes X′ points to the right of the beam (seen from the sensor) and Y′ up; Z′ points back at the
/// sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFrame {
    /// Origin (the peak point) in the parent frame.
    pub origin: Vector3<f64>,
    /// Unit X′ in the parent frame.
    pub x: Vector3<f64>,
    /// Unit Y′ in the parent frame.
    pub y: Vector3<f64>,
    /// Unit Z′ (= −n) in the parent frame.
    pub z: Vector3<f64>,
}

impl PlaneFrame {
    /// The frame at `origin` with normal `n` (pointing away from the sensor). `None` when `n` is
    /// zero, non-finite or within 1e-9 of the vertical (X′ = n × Z is undefined there).
    pub fn new(origin: Vector3<f64>, n: Vector3<f64>) -> Option<PlaneFrame> {
        let n = n.try_normalize(1e-12)?;
        let x = n.cross(&Vector3::z()).try_normalize(1e-9)?;
        let y = x.cross(&n);
        if !origin.iter().all(|v| v.is_finite()) {
            return None;
        }
        Some(PlaneFrame { origin, x, y, z: -n })
    }

    /// The frame of the plane met head-on at `p`: normal along the beam origin → p.
    pub fn along_beam(p: Vector3<f64>) -> Option<PlaneFrame> {
        PlaneFrame::new(p, p)
    }

    /// Unit normal n (from the sensor side through the plane).
    #[inline]
    pub fn normal(&self) -> Vector3<f64> {
        -self.z
    }

    /// The plane G.
    pub fn plane(&self) -> Plane {
        let n = self.normal();
        Plane { normal: n, d: -n.dot(&self.origin) }
    }

    /// T of Eq. 4: the 4 × 4 transform plane frame → parent (columns X′, Y′, Z′, p).
    pub fn matrix(&self) -> Matrix4<f64> {
        let mut t = Matrix4::identity();
        for k in 0..3 {
            t[(k, 0)] = self.x[k];
            t[(k, 1)] = self.y[k];
            t[(k, 2)] = self.z[k];
            t[(k, 3)] = self.origin[k];
        }
        t
    }

    /// Coordinates (x′, y′, z′) of a parent-frame point: T⁻¹ p.
    #[inline]
    pub fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let v = p - self.origin;
        Vector3::new(self.x.dot(&v), self.y.dot(&v), self.z.dot(&v))
    }

    /// A parent-frame vector in the axes (X′, Y′, Z′), without the shift: R v. For many points,
    /// `rotate(p) − rotate(origin)` costs one rotation a point and shares it with the point's
    /// direction.
    #[inline]
    pub fn rotate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.x.dot(v), self.y.dot(v), self.z.dot(v))
    }

    /// The parent-frame point of local coordinates: T (x′, y′, z′, 1).
    #[inline]
    pub fn to_parent(&self, l: &Vector3<f64>) -> Vector3<f64> {
        self.origin + self.x * l.x + self.y * l.y + self.z * l.z
    }

    /// The frame moved by a rigid transform (e.g. sensor → world).
    pub fn transformed(&self, iso: &nalgebra::Isometry3<f64>) -> PlaneFrame {
        let r = iso.rotation;
        PlaneFrame {
            origin: iso.transform_point(&self.origin.into()).coords,
            x: r * self.x,
            y: r * self.y,
            z: r * self.z,
        }
    }
}

/// Least-squares plane through points (total least squares: the eigenvector of the smallest
/// eigenvalue of the covariance). Returns the plane and the RMS distance of the points to it;
/// `None` for fewer than 3 points or a degenerate (collinear) set.
pub fn fit_plane(points: &[Vector3<f64>]) -> Option<(Plane, f64)> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n as f64;
    let mut m = Matrix3::zeros();
    for p in points {
        let d = p - c;
        m += d * d.transpose();
    }
    m /= n as f64;
    let e = SymmetricEigen::new(m);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    // collinear: the two largest spreads must not both vanish against the middle one
    if e.eigenvalues[idx[1]] <= 1e-12 * e.eigenvalues[idx[2]].max(1e-300) {
        return None;
    }
    let normal: Vector3<f64> = e.eigenvectors.column(idx[0]).into_owned();
    let plane = Plane::from_point_normal(c, normal)?;
    Some((plane, e.eigenvalues[idx[0]].max(0.0).sqrt()))
}

/// Least-squares line through 2-D points (total least squares): (centroid, unit direction).
pub fn fit_line2(points: &[[f64; 2]]) -> Option<([f64; 2], [f64; 2])> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let (mut cx, mut cy) = (0.0, 0.0);
    for p in points {
        cx += p[0];
        cy += p[1];
    }
    cx /= n as f64;
    cy /= n as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx + syy <= 0.0 {
        return None;
    }
    let a = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some(([cx, cy], [a.cos(), a.sin()]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    fn lcg(s: &mut u64) -> f64 {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*s >> 11) as f64) / ((1u64 << 53) as f64)
    }

    #[test]
    fn frame_axes_follow_eq_1_to_3() {
        // straight ahead: X' to the right (−y), Y' up, Z' back to the sensor
        let f = PlaneFrame::along_beam(Vector3::new(2.0, 0.0, 0.0)).unwrap();
        assert!((f.x - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
        assert!((f.y - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        assert!((f.z - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        let mut s = 7u64;
        for _ in 0..200 {
            let p = Vector3::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, 0.6 * (lcg(&mut s) - 0.5)) * 4.0;
            let f = PlaneFrame::along_beam(p).unwrap();
            let n = p.normalize();
            // orthonormal, right-handed, X' horizontal, Z' = −n
            assert!((f.x.norm() - 1.0).abs() < 1e-12 && (f.y.norm() - 1.0).abs() < 1e-12);
            assert!(f.x.dot(&f.y).abs() < 1e-12 && f.x.dot(&f.z).abs() < 1e-12);
            assert!((f.x.cross(&f.y) - f.z).norm() < 1e-12);
            assert!(f.x.z.abs() < 1e-12);
            assert!((f.z + n).norm() < 1e-12);
            assert!(f.y.z > 0.0);
            // T maps local (0,0,0) to p, and round trips
            let t = f.matrix();
            let o = t * nalgebra::Vector4::new(0.0, 0.0, 0.0, 1.0);
            assert!((o.xyz() - p).norm() < 1e-12);
            let q = Vector3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            assert!((f.to_parent(&f.to_local(&q)) - q).norm() < 1e-12);
            let l = f.to_local(&q);
            let tq = t * nalgebra::Vector4::new(l.x, l.y, l.z, 1.0);
            assert!((tq.xyz() - q).norm() < 1e-12);
            // the plane G passes through p with normal n
            assert!(f.plane().signed_distance(&p).abs() < 1e-12);
        }
        assert!(PlaneFrame::along_beam(Vector3::new(0.0, 0.0, 1.0)).is_none());
        assert!(PlaneFrame::along_beam(Vector3::zeros()).is_none());
    }

    #[test]
    fn eq5_equals_ray_plane_intersection() {
        let mut s = 11u64;
        for _ in 0..1000 {
            let n = Vector3::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, lcg(&mut s) - 0.5);
            let p0 = Vector3::new(lcg(&mut s) * 4.0 + 0.5, lcg(&mut s) * 4.0 - 2.0, lcg(&mut s) - 0.5);
            let plane = Plane::from_point_normal(p0, n).unwrap();
            let theta = (lcg(&mut s) - 0.5) * 2.0 * std::f64::consts::PI;
            let phi = (lcg(&mut s) - 0.5) * 30f64.to_radians();
            let dir = Vector3::new(phi.cos() * theta.cos(), phi.cos() * theta.sin(), phi.sin());
            // ray-plane intersection by the parametric form: t = (n·p0)/(n·dir)
            let nn = n.normalize();
            let t = nn.dot(&p0) / nn.dot(&dir);
            match plane.range_along(theta, phi) {
                Some(rho) => {
                    assert!((rho - t).abs() <= 1e-9 * t.abs().max(1.0), "{rho} vs {t}");
                    assert!(plane.signed_distance(&(dir * rho)).abs() < 1e-9 * rho.max(1.0));
                    assert_eq!(
                        plane.range_along_dir(&dir).map(|r| (r * 1e6).round()),
                        Some((rho * 1e6).round())
                    );
                }
                None => assert!(t <= 0.0 || !t.is_finite() || nn.dot(&dir).abs() < 1e-12),
            }
        }
    }

    #[test]
    fn transformed_frame_maps_points_like_the_isometry() {
        let f = PlaneFrame::along_beam(Vector3::new(1.0, 0.5, 0.2)).unwrap();
        let iso = Isometry3::from_parts(
            Translation3::new(3.0, -1.0, 0.9),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
        );
        let g = f.transformed(&iso);
        let l = Vector3::new(0.3, -0.2, 0.05);
        let a = iso.transform_point(&f.to_parent(&l).into()).coords;
        assert!((g.to_parent(&l) - a).norm() < 1e-12);
    }

    #[test]
    fn plane_fit_recovers_a_noisy_plane() {
        let mut s = 3u64;
        let truth =
            Plane::from_point_normal(Vector3::new(2.0, 0.0, 0.0), Vector3::new(1.0, 0.3, 0.1)).unwrap();
        let f = PlaneFrame::new(Vector3::new(2.0, 0.0, 0.0), truth.normal).unwrap();
        let pts: Vec<_> = (0..500)
            .map(|_| {
                let noise = (lcg(&mut s) - 0.5) * 0.002 * 12f64.sqrt(); // σ = 2 mm
                f.to_parent(&Vector3::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5, noise))
            })
            .collect();
        let (p, rms) = fit_plane(&pts).unwrap();
        assert!(p.normal.dot(&truth.normal).abs() > (0.2f64.to_radians()).cos());
        assert!((rms - 0.002).abs() < 0.0003, "rms {rms}");
        let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 2.0 * i as f64, 0.0]).collect();
        let line: Vec<_> = line.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect();
        assert!(fit_plane(&line).is_none());
        let ((cx, cy), d) = {
            let (c, d) = fit_line2(&[[0.0, 1.0], [1.0, 3.0], [2.0, 5.0]]).unwrap();
            ((c[0], c[1]), d)
        };
        assert!((cx - 1.0).abs() < 1e-12 && (cy - 3.0).abs() < 1e-12);
        assert!((d[1] / d[0] - 2.0).abs() < 1e-12);
    }
}
