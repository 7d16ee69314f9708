//! Quadratic Bézier curves in the plane (top view), Eq. 6 of Ye et al. 2023:
//! p(t) = (1 − t)² p_l + 2t(1 − t) p_m + t² p_o, t ∈ [0, 1], and their intersection with rays.

/// A quadratic Bézier curve from `a` (t = 0) through the control point `m` to `b` (t = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadBezier2 {
    /// Start point p_l (t = 0).
    pub a: [f64; 2],
    /// Control point p_m.
    pub m: [f64; 2],
    /// End point p_o (t = 1).
    pub b: [f64; 2],
}

#[inline]
fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

impl QuadBezier2 {
    /// The point at parameter `t`.
    #[inline]
    pub fn eval(&self, t: f64) -> [f64; 2] {
        let (u, w) = ((1.0 - t) * (1.0 - t), 2.0 * t * (1.0 - t));
        let v = t * t;
        [u * self.a[0] + w * self.m[0] + v * self.b[0], u * self.a[1] + w * self.m[1] + v * self.b[1]]
    }

    /// The curve joining `a` and `b` whose tangents at the ends lie along the lines through `a`
    /// with direction `da` and through `b` with direction `db` (the traces of two glass planes):
    /// the control point is the lines' intersection. When the lines are (nearly) parallel, or
    /// meet outside the band between the two ends, the control point is the midpoint (a straight
    /// segment).
    pub fn joining(a: [f64; 2], da: [f64; 2], b: [f64; 2], db: [f64; 2]) -> QuadBezier2 {
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let den = cross(da, db);
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len2 = ab[0] * ab[0] + ab[1] * ab[1];
        if den.abs() > 1e-6 && len2 > 0.0 {
            let s = cross(ab, db) / den;
            let m = [a[0] + s * da[0], a[1] + s * da[1]];
            // the control point must project between the ends (else the curve would loop)
            let t = ((m[0] - a[0]) * ab[0] + (m[1] - a[1]) * ab[1]) / len2;
            if m.iter().all(|v| v.is_finite()) && (0.0..=1.0).contains(&t) {
                return QuadBezier2 { a, m, b };
            }
        }
        QuadBezier2 { a, m: mid, b }
    }

    /// Where the ray `origin + u · dir` (u > 0) first meets the curve: `(u, t)`, `None` if it
    /// does not. Solves cross(p(t) − origin, dir) = 0, a quadratic in t.
    pub fn intersect_ray(&self, origin: [f64; 2], dir: [f64; 2]) -> Option<(f64, f64)> {
        let s = [self.a[0] - origin[0], self.a[1] - origin[1]];
        let p1 = [2.0 * (self.m[0] - self.a[0]), 2.0 * (self.m[1] - self.a[1])];
        let p2 = [self.a[0] - 2.0 * self.m[0] + self.b[0], self.a[1] - 2.0 * self.m[1] + self.b[1]];
        // c2 t² + c1 t + c0 = 0
        let (c2, c1, c0) = (cross(p2, dir), cross(p1, dir), cross(s, dir));
        let dd = dir[0] * dir[0] + dir[1] * dir[1];
        if dd == 0.0 {
            return None;
        }
        let mut roots = [f64::NAN; 2];
        let scale = c2.abs().max(c1.abs()).max(c0.abs());
        if scale == 0.0 {
            return None;
        }
        if c2.abs() <= 1e-12 * scale {
            if c1.abs() > 1e-15 * scale {
                roots[0] = -c0 / c1;
            }
        } else {
            let disc = c1 * c1 - 4.0 * c2 * c0;
            if disc < 0.0 {
                return None;
            }
            let q = -0.5 * (c1 + c1.signum().max(0.0).mul_add(2.0, -1.0) * disc.sqrt());
            // numerically stable pair (q / c2, c0 / q)
            roots[0] = q / c2;
            if q != 0.0 {
                roots[1] = c0 / q;
            }
        }
        let mut best: Option<(f64, f64)> = None;
        for t in roots {
            if !(t.is_finite() && (-1e-12..=1.0 + 1e-12).contains(&t)) {
                continue;
            }
            let t = t.clamp(0.0, 1.0);
            let p = self.eval(t);
            let u = ((p[0] - origin[0]) * dir[0] + (p[1] - origin[1]) * dir[1]) / dd;
            if u > 0.0 && best.is_none_or(|(bu, _)| u < bu) {
                best = Some((u, t));
            }
        }
        best
    }

    /// Distance from `p` to the curve (sampled at `n` + 1 parameters, then refined by Newton
    /// steps on the nearest sample).
    pub fn distance(&self, p: [f64; 2], n: usize) -> f64 {
        let n = n.max(2);
        let d2 = |t: f64| {
            let q = self.eval(t);
            (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)
        };
        let mut bt = 0.0;
        let mut bd = f64::INFINITY;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let d = d2(t);
            if d < bd {
                bd = d;
                bt = t;
            }
        }
        // golden-section refinement on the bracket around the best sample
        let (mut lo, mut hi) = ((bt - 1.0 / n as f64).max(0.0), (bt + 1.0 / n as f64).min(1.0));
        for _ in 0..60 {
            let m1 = lo + (hi - lo) * 0.381_966;
            let m2 = lo + (hi - lo) * 0.618_034;
            if d2(m1) < d2(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        d2(0.5 * (lo + hi)).min(bd).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_its_known_points() {
        let c = QuadBezier2 { a: [0.0, 0.0], m: [1.0, 2.0], b: [2.0, 0.0] };
        assert_eq!(c.eval(0.0), [0.0, 0.0]);
        assert_eq!(c.eval(1.0), [2.0, 0.0]);
        // p(½) = ¼ a + ½ m + ¼ b
        assert_eq!(c.eval(0.5), [1.0, 1.0]);
        // p(t) = (2t, 4t(1−t)): a parabola y = x(2 − x)
        for k in 0..=20 {
            let t = k as f64 / 20.0;
            let p = c.eval(t);
            assert!((p[1] - p[0] * (2.0 - p[0])).abs() < 1e-12);
        }
    }

    #[test]
    fn joining_two_tangent_lines_approximates_the_arc() {
        // two tangents of a circle of radius 1.5 at ±20°: the control point is where they meet,
        // and the curve stays within 5 mm of the arc
        let r = 1.5;
        let (a0, a1) = ((-20f64).to_radians(), 20f64.to_radians());
        let a = [r * a0.cos(), r * a0.sin()];
        let b = [r * a1.cos(), r * a1.sin()];
        let c = QuadBezier2::joining(a, [-a0.sin(), a0.cos()], b, [-a1.sin(), a1.cos()]);
        let want_m = r / 20f64.to_radians().cos();
        assert!((c.m[0] - want_m).abs() < 1e-12 && c.m[1].abs() < 1e-12);
        for k in 0..=50 {
            let p = c.eval(k as f64 / 50.0);
            let rr = (p[0] * p[0] + p[1] * p[1]).sqrt();
            assert!((rr - r).abs() < 0.005, "{rr}");
        }
        // parallel tangents: a straight segment
        let s = QuadBezier2::joining([0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0]);
        assert_eq!(s.m, [1.0, 0.0]);
    }

    #[test]
    fn ray_intersection_matches_sampling() {
        let c = QuadBezier2 { a: [2.0, -1.0], m: [3.0, 0.0], b: [2.0, 1.0] };
        for k in -9..=9 {
            let ang = (k as f64 * 2.5).to_radians();
            let dir = [ang.cos(), ang.sin()];
            let (u, t) = c.intersect_ray([0.0, 0.0], dir).unwrap();
            let p = c.eval(t);
            assert!((p[0] - u * dir[0]).abs() < 1e-9 && (p[1] - u * dir[1]).abs() < 1e-9);
            // brute force: the curve point whose bearing matches
            let mut best = (f64::INFINITY, 0.0);
            for s in 0..=100_000 {
                let q = c.eval(s as f64 / 100_000.0);
                let e = (q[1].atan2(q[0]) - ang).abs();
                if e < best.0 {
                    best = (e, (q[0] * q[0] + q[1] * q[1]).sqrt());
                }
            }
            assert!((best.1 - u).abs() < 1e-3, "{} vs {u}", best.1);
            assert!(c.distance(p, 64) < 1e-9);
        }
        // a ray pointing away, and one beyond the ends
        assert!(c.intersect_ray([0.0, 0.0], [-1.0, 0.0]).is_none());
        assert!(c.intersect_ray([0.0, 0.0], [0.0, 1.0]).is_none());
        // straight curve (control on the chord): the degenerate linear case
        let l = QuadBezier2 { a: [1.0, -1.0], m: [1.0, 0.0], b: [1.0, 1.0] };
        let (u, _) = l.intersect_ray([0.0, 0.0], [1.0, 0.5]).unwrap();
        assert!((u - 1.0).abs() < 1e-12);
        assert!((c.distance([4.0, 0.0], 64) - 1.5).abs() < 1e-9);
    }
}
