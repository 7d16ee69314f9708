//! Scalar fields sampled on a square grid of a plane: the intensity matrix of Ye et al. 2023 (the
//! maximum of the values falling into each cell), its gradient and divergence.
//!
//! Derivatives follow `numpy.gradient`: central differences inside, one-sided first differences at
//! the edges, in units of value per cell (multiply by 1/cell to get value per metre).

/// A `n × n` grid centred on the origin of a plane frame, cell size `cell` (m); row index along
/// x′, column index along y′ (the paper's orientation). Empty cells hold NaN until filled.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Cells per side (odd, so that one cell is centred on the origin).
    pub n: usize,
    /// Cell size in metres.
    pub cell: f64,
    /// Row-major values, `v[i * n + j]`, i along x′, j along y′.
    pub v: Vec<f64>,
}

impl Grid {
    /// An empty (all-NaN) grid covering at least `[-half, half]²` with cells of `cell`.
    pub fn new(half: f64, cell: f64) -> Grid {
        let k = (half / cell).ceil().max(1.0) as usize;
        let n = 2 * k + 1;
        Grid { n, cell, v: vec![f64::NAN; n * n] }
    }

    /// Reset to all-NaN, keeping the allocation (for reuse across candidates).
    pub fn reset(&mut self, half: f64, cell: f64) {
        let k = (half / cell).ceil().max(1.0) as usize;
        self.n = 2 * k + 1;
        self.cell = cell;
        self.v.clear();
        self.v.resize(self.n * self.n, f64::NAN);
    }

    /// Index of the centre cell.
    #[inline]
    pub fn centre(&self) -> usize {
        self.n / 2
    }

    /// The cell of local coordinates (x′, y′), if inside.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let c = self.centre() as f64 + 0.5;
        let (i, j) = (x / self.cell + c, y / self.cell + c);
        let n = self.n as f64;
        // on [0, n) the cast's truncation is the floor (and a NaN fails the test)
        (i >= 0.0 && j >= 0.0 && i < n && j < n).then_some((i as usize, j as usize))
    }

    /// Keep the maximum of `value` in the cell of (x′, y′) (points outside are ignored).
    #[inline]
    pub fn put_max(&mut self, x: f64, y: f64, value: f64) {
        if let Some((i, j)) = self.cell_of(x, y) {
            let c = &mut self.v[i * self.n + j];
            if !(c.is_finite() && *c >= value) {
                *c = value;
            }
        }
    }

    /// Fill empty cells: along y′ (the sparse direction of a spinning LiDAR) each empty cell takes
    /// the linear interpolation of the nearest filled cells of its row when both lie within
    /// `max_gap` cells; cells left empty take `background`.
    pub fn fill(&mut self, max_gap: usize, background: f64) {
        let n = self.n;
        for i in 0..n {
            let row = &mut self.v[i * n..(i + 1) * n];
            let mut last: Option<usize> = None;
            for j in 0..n {
                if row[j].is_finite() {
                    if let Some(l) = last {
                        let gap = j - l - 1;
                        if gap > 0 && gap <= max_gap {
                            let (a, b) = (row[l], row[j]);
                            for (k, v) in row.iter_mut().enumerate().take(j).skip(l + 1) {
                                let t = (k - l) as f64 / (j - l) as f64;
                                *v = a + (b - a) * t;
                            }
                        }
                    }
                    last = Some(j);
                }
            }
            for c in row.iter_mut() {
                if !c.is_finite() {
                    *c = background;
                }
            }
        }
    }

    /// Value at (i, j).
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.v[i * self.n + j]
    }
}

/// d/di of `v` (n × n) at (i, j) with `numpy.gradient` semantics along axis 0.
#[inline]
fn d_axis0(v: &[f64], n: usize, i: usize, j: usize) -> f64 {
    if n < 2 {
        return 0.0;
    }
    if i == 0 {
        v[n + j] - v[j]
    } else if i == n - 1 {
        v[i * n + j] - v[(i - 1) * n + j]
    } else {
        0.5 * (v[(i + 1) * n + j] - v[(i - 1) * n + j])
    }
}

#[inline]
fn d_axis1(v: &[f64], n: usize, i: usize, j: usize) -> f64 {
    if n < 2 {
        return 0.0;
    }
    let r = &v[i * n..(i + 1) * n];
    if j == 0 {
        r[1] - r[0]
    } else if j == n - 1 {
        r[j] - r[j - 1]
    } else {
        0.5 * (r[j + 1] - r[j - 1])
    }
}

/// The gradient (∂/∂x′, ∂/∂y′) of every cell (value per cell), as two row-major matrices.
pub fn gradient(g: &Grid) -> (Vec<f64>, Vec<f64>) {
    let n = g.n;
    let mut gx = vec![0.0; n * n];
    let mut gy = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            gx[i * n + j] = d_axis0(&g.v, n, i, j);
            gy[i * n + j] = d_axis1(&g.v, n, i, j);
        }
    }
    (gx, gy)
}

/// The divergence matrix ∂gx/∂x′ + ∂gy/∂y′ of the gradient field (value per cell²).
pub fn divergence(g: &Grid) -> Vec<f64> {
    let n = g.n;
    let (gx, gy) = gradient(g);
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            d[i * n + j] = d_axis0(&gx, n, i, j) + d_axis1(&gy, n, i, j);
        }
    }
    d
}

/// The divergence of the gradient at one cell (the same value as [`divergence`] there, from the
/// cells it needs only).
pub fn divergence_at(g: &Grid, i: usize, j: usize) -> f64 {
    let n = g.n;
    if n < 3 || i == 0 || j == 0 || i >= n - 1 || j >= n - 1 {
        return divergence(g)[i * n + j];
    }
    let gx = |ii: usize| d_axis0(&g.v, n, ii, j);
    let gy = |jj: usize| d_axis1(&g.v, n, i, jj);
    0.5 * (gx(i + 1) - gx(i - 1)) + 0.5 * (gy(j + 1) - gy(j - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(f: impl Fn(f64, f64) -> f64, half: f64, cell: f64) -> Grid {
        let mut g = Grid::new(half, cell);
        let c = g.centre() as f64;
        for i in 0..g.n {
            for j in 0..g.n {
                g.v[i * g.n + j] = f((i as f64 - c) * cell, (j as f64 - c) * cell);
            }
        }
        g
    }

    #[test]
    fn divergence_of_an_analytic_field() {
        // f = a − b x² − c y²: ∇·∇f = −2b − 2c everywhere (per m²), exact for central differences
        // of a quadratic inside the grid
        let (a, b, c, cell) = (250.0, 900.0, 400.0, 0.05);
        let g = sample(|x, y| a - b * x * x - c * y * y, 0.3, cell);
        let d = divergence(&g);
        let want = (-2.0 * b - 2.0 * c) * cell * cell;
        let n = g.n;
        for i in 2..n - 2 {
            for j in 2..n - 2 {
                assert!((d[i * n + j] - want).abs() < 1e-9, "{} vs {want}", d[i * n + j]);
            }
        }
        let m = g.centre();
        assert!((divergence_at(&g, m, m) - want).abs() < 1e-9);
        // a Gaussian peak: ∇²f(0) = −2A/s² … (1/s² per axis): −A(1/sx² + 1/sy²); central
        // differences of spacing 2h: error O(h²/s²)
        let (amp, sx, sy, h) = (200.0, 0.15, 0.1, 0.005);
        let g = sample(|x, y| amp * (-0.5 * (x * x / (sx * sx) + y * y / (sy * sy))).exp(), 0.3, h);
        let m = g.centre();
        let want = -amp * (1.0 / (sx * sx) + 1.0 / (sy * sy)) * h * h;
        let got = divergence_at(&g, m, m);
        assert!((got - want).abs() < 0.01 * want.abs(), "{got} vs {want}");
        // gradient of a plane field: constant
        let g = sample(|x, y| 3.0 * x - 2.0 * y, 0.1, 0.01);
        let (gx, gy) = gradient(&g);
        assert!(gx.iter().all(|v| (v - 0.03).abs() < 1e-12));
        assert!(gy.iter().all(|v| (v + 0.02).abs() < 1e-12));
    }

    #[test]
    fn divergence_matches_numpy_gradient_at_the_edges() {
        // numpy.gradient(numpy.gradient(f)[0])[0] + ...[1] of f = [[0,1,4],[1,2,5],[4,5,8]]
        // computed by hand: gx = [[1,1,1],[2,2,2],[3,3,3]], gy = gx.T → div = 2 everywhere
        let g = Grid { n: 3, cell: 1.0, v: vec![0., 1., 4., 1., 2., 5., 4., 5., 8.] };
        let (gx, _) = gradient(&g);
        assert_eq!(gx, vec![1., 1., 1., 2., 2., 2., 3., 3., 3.]);
        assert!(divergence(&g).iter().all(|v| (v - 2.0).abs() < 1e-12));
    }

    #[test]
    fn max_per_cell_and_fill() {
        let mut g = Grid::new(0.1, 0.05);
        assert_eq!(g.n, 5);
        g.put_max(0.0, 0.0, 10.0);
        g.put_max(0.01, -0.01, 30.0);
        g.put_max(0.02, 0.02, 20.0);
        assert_eq!(g.at(2, 2), 30.0);
        g.put_max(1.0, 0.0, 99.0); // outside: ignored
        assert!(g.v.iter().filter(|v| v.is_finite()).count() == 1);
        g.put_max(0.0, -0.1, 0.0);
        g.fill(1, -1.0);
        assert_eq!(g.at(2, 1), 15.0);
        assert_eq!(g.at(2, 3), -1.0);
        assert_eq!(g.at(0, 0), -1.0);
    }
}
