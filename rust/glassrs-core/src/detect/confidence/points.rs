//! Incidence angles of the beams of a 16-line frame on the surface normals estimated from the
//! frame's own neighbours (the cross product of the differences along the ring and across the
//! rings, one-sided at a gap): the θ input of the (I, θ, d) classifier for LiDAR points.

use crate::frame::Frame;

/// Incidence angle (degrees) of every beam of layer 0 on the local surface; NaN where a point or
/// its neighbours are missing.
pub fn frame_incidence(frame: &Frame, max_neighbour_m: f64) -> Vec<f32> {
    let (rings, cols) = (frame.rings, frame.columns);
    let n = rings * cols;
    let p = |k: usize| [frame.x[k] as f64, frame.y[k] as f64, frame.z[k] as f64];
    let ok = |k: usize| frame.range[k].is_finite();
    let max2 = max_neighbour_m * max_neighbour_m;
    let near = |a: [f64; 3], b: [f64; 3]| {
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= max2).then_some(d)
    };
    // the difference to a neighbour on either side (the sum of both where both are near)
    let diff = |k: usize, prev: Option<usize>, next: Option<usize>| -> Option<[f64; 3]> {
        let c = p(k);
        let a = prev.filter(|&q| ok(q)).and_then(|q| near(p(q), c));
        let b = next.filter(|&q| ok(q)).and_then(|q| near(c, p(q)));
        match (a, b) {
            (Some(a), Some(b)) => Some([a[0] + b[0], a[1] + b[1], a[2] + b[2]]),
            (Some(a), None) => Some(a),
            (None, Some(b)) => Some(b),
            _ => None,
        }
    };
    let mut out = vec![f32::NAN; n];
    for r in 0..rings {
        for c in 0..cols {
            let k = r * cols + c;
            if !ok(k) {
                continue;
            }
            let along = diff(k, (c > 0).then(|| k - 1), (c + 1 < cols).then(|| k + 1));
            let across = diff(k, (r > 0).then(|| k - cols), (r + 1 < rings).then(|| k + cols));
            let (Some(a), Some(b)) = (along, across) else { continue };
            let nrm = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            let nn = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
            let q = p(k);
            let qn = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            if nn > 0.0 && qn > 0.0 {
                let cos = ((nrm[0] * q[0] + nrm[1] * q[1] + nrm[2] * q[2]) / (nn * qn)).abs().min(1.0);
                out[k] = cos.acos().to_degrees() as f32;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incidence_on_a_wall_in_front() {
        // a wall x = 5 m seen by 3 rings × 5 columns: incidence = angle of the beam from +x
        let (rings, cols) = (3, 5);
        let mut f = Frame::new(rings, cols, 1).unwrap();
        for r in 0..rings {
            for c in 0..cols {
                let k = r * cols + c;
                let (y, z) = (-0.2 + 0.1 * c as f32, -0.1 + 0.1 * r as f32);
                f.x[k] = 5.0;
                f.y[k] = y;
                f.z[k] = z;
                f.range[k] = (25.0 + y * y + z * z).sqrt();
            }
        }
        let inc = frame_incidence(&f, 0.5);
        for (k, got) in inc.iter().enumerate() {
            let want = (5.0 / f.range[k]).acos().to_degrees();
            assert!((got - want).abs() < 1e-3, "{k}: {got} vs {want}");
        }
    }
}
