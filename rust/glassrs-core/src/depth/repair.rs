//! Depth repair inside glass (Zhang et al. 2024, §3.3, Eq. 4–5).
//!
//! Two steps, in this order:
//! 1. **Small defects**: every 8-connected component of holes (no depth) outside the void set with
//!    at most `median_max_hole_px` pixels is filled from the outside in, each pixel taking the median
//!    of the valid depths among its 8 neighbours (a pass fills the pixels that have at least one valid
//!    neighbour; passes repeat until the component is full).
//! 2. **Large voids**: every pixel of the void set — the glass mask (dilated by `mask_margin_px`),
//!    either all of it (`replace_glass_depth`, the default: depth seen through glass is wrong by
//!    centimetres to metres) or only its holes — gets the depth interpolated from the nearest valid
//!    depth outside the void set in each of the four directions, weighted by distance:
//!
//!    `P = [(d_A + d_D)(d_W·P_S + d_S·P_W)/(d_W + d_S) + (d_W + d_S)(d_D·P_A + d_A·P_D)/(d_A + d_D)] / (d_W + d_S + d_A + d_D)`
//!
//!    with W / S up / down, A / D left / right, d the pixel distances and P the boundary depths: a
//!    linear interpolation along each axis, the axis with the shorter span weighted more. A pair
//!    with one side missing (the image border, or nothing valid before `max_search_px`) takes the
//!    side it has, as if mirrored (span 2·d); a pixel with no side at all stays a hole.
//!
//! Holes are 0 in uint16 images and 0 / non-finite in float images; holes the repair cannot fill
//! are 0 in the output. The work is spread over blocks of rows with rayon.

use rayon::prelude::*;

use crate::error::{Error, Result};

/// A depth pixel type: `u16` (a unit such as millimetres, 0 = no depth) or `f32` (metres, 0 or
/// non-finite = no depth).
pub trait DepthPixel: Copy + Send + Sync + 'static {
    /// The depth as f32, 0 for no depth.
    fn to_depth(self) -> f32;
    /// Back from f32 (0 = no depth).
    fn from_depth(v: f32) -> Self;
}

impl DepthPixel for u16 {
    #[inline]
    fn to_depth(self) -> f32 {
        self as f32
    }
    #[inline]
    fn from_depth(v: f32) -> Self {
        // rounded and clamped to 0 … 65535 first (a conversion that vectorises); a valid depth never
        // rounds to 0 (no depth)
        let c = (v + 0.5).clamp(0.0, 65535.0) as i32;
        c.max((v > 0.0) as i32) as u16
    }
}

impl DepthPixel for f32 {
    #[inline]
    fn to_depth(self) -> f32 {
        if self.is_finite() && self > 0.0 {
            self
        } else {
            0.0
        }
    }
    #[inline]
    fn from_depth(v: f32) -> Self {
        v
    }
}

/// Settings of [`repair`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepairParams {
    /// Hole components of at most this many pixels are median-filled (0 = no median step).
    pub median_max_hole_px: usize,
    /// Every pixel inside the mask is a void (true), or only its holes (false).
    pub replace_glass_depth: bool,
    /// The mask is dilated by this many pixels (a square) before the fill: mask edges mix glass
    /// and background.
    pub mask_margin_px: usize,
    /// Boundary depths farther than this many pixels are not used (0 = no limit).
    pub max_search_px: usize,
    /// 0: the four sides combined by Eq. 4; p > 0: by inverse-distance weights d^−p instead.
    pub idw_power: f32,
}

impl Default for RepairParams {
    fn default() -> Self {
        RepairParams {
            median_max_hole_px: 64,
            replace_glass_depth: true,
            mask_margin_px: 0,
            max_search_px: 0,
            idw_power: 0.0,
        }
    }
}

/// What [`repair`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RepairStats {
    /// Pixels filled by the median step.
    pub median_filled: usize,
    /// Pixels of the void set.
    pub void_pixels: usize,
    /// Void pixels filled by the boundary interpolation.
    pub void_filled: usize,
}

/// Repair `depth` (row-major `height × width`) inside `mask` (non-zero = glass; an empty slice =
/// no mask, only the median step) into `out` (same length; it may not alias `depth`).
pub fn repair<T: DepthPixel>(
    depth: &[T],
    mask: &[u8],
    width: usize,
    height: usize,
    params: &RepairParams,
    out: &mut [T],
) -> Result<RepairStats> {
    let n = width
        .checked_mul(height)
        .filter(|&n| n > 0)
        .ok_or_else(|| Error::input("depth shape", "a non-empty 2-D image", format!("{height}×{width}")))?;
    if depth.len() != n {
        return Err(Error::input("depth", format!("{n} pixels ({height}×{width})"), depth.len()));
    }
    if !mask.is_empty() && mask.len() != n {
        return Err(Error::input(
            "mask",
            format!("the depth's shape {height}×{width}"),
            format!("{} pixels", mask.len()),
        ));
    }
    if out.len() != n {
        return Err(Error::input("out", format!("{n} pixels"), out.len()));
    }
    let mut stats = RepairStats::default();

    // working depths (0 = no depth) and the void set, in one pass over blocks of rows
    let chunk = (16_384 / width).max(1) * width;
    let mut w: Vec<f32> = vec![0.0; n];
    let void: Vec<u8> = if mask.is_empty() {
        w.par_chunks_mut(chunk).zip(depth.par_chunks(chunk)).for_each(|(wr, dr)| {
            for (a, &b) in wr.iter_mut().zip(dr) {
                *a = b.to_depth();
            }
        });
        Vec::new()
    } else {
        let mut v = if params.mask_margin_px > 0 {
            dilate(mask, width, height, params.mask_margin_px)
        } else {
            mask.to_vec()
        };
        let replace = params.replace_glass_depth;
        w.par_chunks_mut(chunk).zip(v.par_chunks_mut(chunk)).zip(depth.par_chunks(chunk)).for_each(
            |((wr, vr), dr)| {
                for ((a, g), &b) in wr.iter_mut().zip(vr.iter_mut()).zip(dr) {
                    let d = b.to_depth();
                    let is_void = *g != 0 && (replace || d == 0.0);
                    *g = is_void as u8;
                    *a = if is_void { 0.0 } else { d };
                }
            },
        );
        v
    };

    if params.median_max_hole_px > 0 {
        stats.median_filled = median_fill(&mut w, &void, width, height, params.median_max_hole_px);
    }

    if void.is_empty() {
        out.par_chunks_mut(chunk).zip(w.par_chunks(chunk)).for_each(|(o, wr)| {
            for (a, &b) in o.iter_mut().zip(wr) {
                *a = T::from_depth(b);
            }
        });
    } else {
        let (vs, vf) =
            void_fill_into(&w, &void, width, height, params.max_search_px, params.idw_power, chunk, out);
        stats.void_pixels = vs;
        stats.void_filled = vf;
    }
    Ok(stats)
}

/// Mask (non-zero) dilated by a (2m+1)² square, as 0/1.
fn dilate(mask: &[u8], width: usize, height: usize, m: usize) -> Vec<u8> {
    let mut v: Vec<u8> = mask.iter().map(|&a| (a != 0) as u8).collect();
    // rows: a pixel is set if a set pixel lies within m columns
    let mut h = vec![0u8; v.len()];
    h.par_chunks_mut(width).zip(v.par_chunks(width)).for_each(|(hr, vr)| {
        let mut last: Option<usize> = None;
        for j in 0..width {
            if vr[j] != 0 {
                last = Some(j);
            }
            if last.is_some_and(|l| j - l <= m) {
                hr[j] = 1;
            }
        }
        let mut next: Option<usize> = None;
        for j in (0..width).rev() {
            if vr[j] != 0 {
                next = Some(j);
            }
            if next.is_some_and(|l| l - j <= m) {
                hr[j] = 1;
            }
        }
    });
    // columns: a pixel is set if a row-dilated pixel lies within m rows
    v.par_chunks_mut(width).enumerate().for_each(|(i, vr)| {
        let lo = i.saturating_sub(m);
        let hi = (i + m).min(height - 1);
        for (j, a) in vr.iter_mut().enumerate() {
            *a = (lo..=hi).any(|k| h[k * width + j] != 0) as u8;
        }
    });
    v
}

/// Runs [start, end) of the ones of a 0/1 byte row; eight bytes at a time over long stretches.
fn runs_of_ones(m: &[u8]) -> Vec<(u32, u32)> {
    const ONES: u64 = 0x0101_0101_0101_0101;
    let word = |j: usize| {
        u64::from_ne_bytes([m[j], m[j + 1], m[j + 2], m[j + 3], m[j + 4], m[j + 5], m[j + 6], m[j + 7]])
    };
    let n = m.len();
    let mut r = Vec::new();
    let mut j = 0;
    while j < n {
        while j + 8 <= n && word(j) == 0 {
            j += 8;
        }
        while j < n && m[j] == 0 {
            j += 1;
        }
        if j >= n {
            break;
        }
        let s = j;
        while j + 8 <= n && word(j) == ONES {
            j += 8;
        }
        while j < n && m[j] != 0 {
            j += 1;
        }
        r.push((s as u32, j as u32));
    }
    r
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let p = parent[parent[a as usize] as usize];
        parent[a as usize] = p;
        a = p;
    }
    a
}

#[allow(clippy::needless_range_loop)] // index kernels over several arrays
/// Median-fill the hole components (outside the void set) of at most `max_px` pixels. Returns the
/// number of pixels filled.
fn median_fill(w: &mut [f32], void: &[u8], width: usize, height: usize, max_px: usize) -> usize {
    let is_hole = |k: usize, w: &[f32]| w[k] == 0.0 && (void.is_empty() || void[k] == 0);
    // runs of holes per row: (row, start, end exclusive)
    let runs_per_row: Vec<Vec<(u32, u32)>> = (0..height)
        .into_par_iter()
        .map_init(
            || vec![0u8; width],
            |hole, i| {
                // holes outside the void set as 0/1 bytes (a loop that vectorises), then their runs
                let row = &w[i * width..(i + 1) * width];
                if void.is_empty() {
                    for (h, &d) in hole.iter_mut().zip(row) {
                        *h = (d == 0.0) as u8;
                    }
                } else {
                    let vrow = &void[i * width..(i + 1) * width];
                    for ((h, &d), &v) in hole.iter_mut().zip(row).zip(vrow) {
                        *h = ((d == 0.0) & (v == 0)) as u8;
                    }
                }
                runs_of_ones(hole)
            },
        )
        .collect();
    let mut first = Vec::with_capacity(height + 1);
    let mut total = 0usize;
    for r in &runs_per_row {
        first.push(total);
        total += r.len();
    }
    first.push(total);
    if total == 0 {
        return 0;
    }
    let runs: Vec<(u32, u32)> = runs_per_row.into_iter().flatten().collect();
    let mut parent: Vec<u32> = (0..total as u32).collect();
    // 8-connectivity: runs of consecutive rows touch if [s−1, e] overlaps
    for i in 1..height {
        let (a0, a1) = (first[i - 1], first[i]);
        let (b0, b1) = (first[i], first[i + 1]);
        let (mut a, mut b) = (a0, b0);
        while a < a1 && b < b1 {
            let (sa, ea) = runs[a];
            let (sb, eb) = runs[b];
            if sa <= eb && sb <= ea {
                let (ra, rb) = (find(&mut parent, a as u32), find(&mut parent, b as u32));
                if ra != rb {
                    parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
            if ea < eb {
                a += 1;
            } else {
                b += 1;
            }
        }
    }
    let mut size = vec![0usize; total];
    for k in 0..total {
        let r = find(&mut parent, k as u32) as usize;
        size[r] += (runs[k].1 - runs[k].0) as usize;
    }
    let mut todo: Vec<u32> = Vec::new();
    for i in 0..height {
        for k in first[i]..first[i + 1] {
            let r = find(&mut parent, k as u32) as usize;
            if size[r] <= max_px {
                let (s, e) = runs[k];
                todo.extend((s..e).map(|j| (i * width + j as usize) as u32));
            }
        }
    }
    let mut filled = 0usize;
    // the median of the valid 8-neighbours of pixel k (0: none)
    let median_at = |w: &[f32], k: usize| -> f32 {
        let (i, j) = (k / width, k % width);
        let mut vals = [0f32; 8];
        let mut c = 0;
        let mut take = |v: f32| {
            if v > 0.0 {
                vals[c] = v;
                c += 1;
            }
        };
        if i > 0 && j > 0 && i + 1 < height && j + 1 < width {
            // interior: no bounds to test
            for o in [
                k - width - 1,
                k - width,
                k - width + 1,
                k - 1,
                k + 1,
                k + width - 1,
                k + width,
                k + width + 1,
            ] {
                take(w[o]);
            }
        } else {
            for di in -1i64..=1 {
                for dj in -1i64..=1 {
                    let (ii, jj) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) != (0, 0) && ii >= 0 && jj >= 0 && ii < height as i64 && jj < width as i64 {
                        take(w[ii as usize * width + jj as usize]);
                    }
                }
            }
        }
        if c == 0 {
            return 0.0;
        }
        let s = &mut vals[..c];
        // insertion sort: at most 8 values
        for x in 1..c {
            let mut y = x;
            while y > 0 && s[y - 1] > s[y] {
                s.swap(y - 1, y);
                y -= 1;
            }
        }
        if c % 2 == 1 {
            s[c / 2]
        } else {
            0.5 * (s[c / 2 - 1] + s[c / 2])
        }
    };
    while !todo.is_empty() {
        // one pass: every pixel from the depths before the pass (in parallel), then written
        let wr: &[f32] = w;
        let meds: Vec<f32> = if todo.len() > 4096 {
            todo.par_iter().map(|&k| median_at(wr, k as usize)).collect()
        } else {
            todo.iter().map(|&k| median_at(wr, k as usize)).collect()
        };
        let mut rest: Vec<u32> = Vec::new();
        let mut n = 0;
        for (&k, &m) in todo.iter().zip(&meds) {
            if m > 0.0 {
                w[k as usize] = m;
                n += 1;
            } else {
                rest.push(k);
            }
        }
        if n == 0 {
            break; // a component with no valid neighbour at all
        }
        filled += n;
        debug_assert!(rest.iter().all(|&k| is_hole(k as usize, w)));
        todo = rest;
    }
    filled
}

/// The fill of one void pixel from its (depth, distance) up, down, left, right (distance 0 = none):
/// Eq. 4 for `power` 0, else inverse-distance weights d^−power.
#[inline]
fn combine(sides: [(f32, f32); 4], power: f32) -> f32 {
    if power > 0.0 {
        let (mut num, mut den) = (0f32, 0f32);
        for (v, d) in sides {
            if d > 0.0 {
                let w = d.powf(-power);
                num += w * v;
                den += w;
            }
        }
        return if den > 0.0 { num / den } else { 0.0 };
    }
    let [(pw, dw), (ps, ds), (pa, da), (pd, dd)] = sides;
    let (v, sv) = pair(pw, dw, ps, ds);
    let (h, sh) = pair(pa, da, pd, dd);
    // Eq. 4: each axis weighted by the other's span
    if sh > 0.0 && sv > 0.0 {
        (sh * v + sv * h) / (sh + sv)
    } else if sh > 0.0 {
        h
    } else if sv > 0.0 {
        v
    } else {
        0.0
    }
}

/// Side of a pair: (depth, distance), distance 0 = none.
#[inline]
fn pair(a: f32, da: f32, b: f32, db: f32) -> (f32, f32) {
    // value and span of the interpolation between a (at da) and b (at db)
    match (da > 0.0, db > 0.0) {
        (true, true) => ((db * a + da * b) / (da + db), da + db),
        (true, false) => (a, 2.0 * da),
        (false, true) => (b, 2.0 * db),
        (false, false) => (0.0, 0.0),
    }
}

/// Fill every void pixel from the nearest valid depths up / down / left / right (Eq. 4) and
/// write the whole image to `out`. Returns (void pixels, filled).
///
/// The void set is taken as runs per row. Two vertical passes over all rows keep, per column, the
/// last valid depth and its row (branch-free selects the compiler vectorises) and record it for the
/// void pixels of each row, indexed by their order; then, per block of rows in parallel, each run
/// finds its nearest valid depth left and right (skipping holes) and its pixels are combined.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn void_fill_into<T: DepthPixel>(
    w: &[f32],
    void: &[u8],
    width: usize,
    height: usize,
    max_search: usize,
    power: f32,
    chunk: usize,
    out: &mut [T],
) -> (usize, usize) {
    let lim = if max_search == 0 { f32::INFINITY } else { max_search as f32 };
    // runs of the void set per row, and the index of each row's first void pixel
    let runs_per_row: Vec<Vec<(u32, u32)>> = void.par_chunks(width).map(runs_of_ones).collect();
    let mut first = Vec::with_capacity(height + 1);
    let mut nv = 0usize;
    for r in &runs_per_row {
        first.push(nv);
        nv += r.iter().map(|&(s, e)| (e - s) as usize).sum::<usize>();
    }
    first.push(nv);
    // up and down: (value, distance) per void pixel, distance 0 = none
    let vertical = |down: bool| -> (Vec<f32>, Vec<f32>) {
        let mut val = vec![0f32; nv];
        let mut dist = vec![0f32; nv];
        let mut last_v = vec![0f32; width];
        let mut last_i = vec![f32::NEG_INFINITY; width];
        for step in 0..height {
            let i = if down { height - 1 - step } else { step };
            let row = &w[i * width..(i + 1) * width];
            let fi = i as f32;
            let mut o = first[i];
            for &(s, e) in &runs_per_row[i] {
                let (s, e) = (s as usize, e as usize);
                for (lv, li) in last_v[s..e].iter().zip(&last_i[s..e]) {
                    let d = (fi - li).abs();
                    if d.is_finite() && d <= lim {
                        val[o] = *lv;
                        dist[o] = d;
                    }
                    o += 1;
                }
            }
            // branch-free selects (bit masks), so that the loop vectorises without blend instructions
            let fib = fi.to_bits();
            for ((lv, li), &x) in last_v.iter_mut().zip(last_i.iter_mut()).zip(row) {
                let m = ((x > 0.0) as u32).wrapping_neg();
                *lv = f32::from_bits((x.to_bits() & m) | (lv.to_bits() & !m));
                *li = f32::from_bits((fib & m) | (li.to_bits() & !m));
            }
        }
        (val, dist)
    };
    let ((uv, ud), (dv, dd)) = rayon::join(|| vertical(false), || vertical(true));
    let rows_per = (chunk / width).max(1);
    let counts: Vec<usize> = out
        .par_chunks_mut(rows_per * width)
        .enumerate()
        .map(|(b, ob)| {
            let mut filled = 0usize;
            for (r, orow) in ob.chunks_mut(width).enumerate() {
                let i = b * rows_per + r;
                let row = &w[i * width..(i + 1) * width];
                for (a, &x) in orow.iter_mut().zip(row) {
                    *a = T::from_depth(x);
                }
                let mut o = first[i];
                for &(s, e) in &runs_per_row[i] {
                    let (s, e) = (s as usize, e as usize);
                    // nearest valid depth left of the run and right of it (holes skipped)
                    let mut l = s;
                    let left = loop {
                        if l == 0 || ((s - l + 1) as f32) > lim {
                            break None;
                        }
                        l -= 1;
                        if row[l] > 0.0 {
                            break Some((row[l], l));
                        }
                    };
                    let mut rr = e;
                    let right = loop {
                        if rr >= width || ((rr + 1 - e) as f32) > lim {
                            break None;
                        }
                        if row[rr] > 0.0 {
                            break Some((row[rr], rr));
                        }
                        rr += 1;
                    };
                    for c in s..e {
                        let lsd = match left {
                            Some((v, li)) if ((c - li) as f32) <= lim => (v, (c - li) as f32),
                            _ => (0.0, 0.0),
                        };
                        let rsd = match right {
                            Some((v, ri)) if ((ri - c) as f32) <= lim => (v, (ri - c) as f32),
                            _ => (0.0, 0.0),
                        };
                        let v = combine([(uv[o], ud[o]), (dv[o], dd[o]), lsd, rsd], power);
                        if v > 0.0 {
                            filled += 1;
                        }
                        orow[c] = T::from_depth(v);
                        o += 1;
                    }
                }
            }
            filled
        })
        .collect();
    (nv, counts.iter().sum())
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    fn run_f32(d: &[f32], m: &[u8], w: usize, h: usize, p: &RepairParams) -> Vec<f32> {
        let mut out = vec![0f32; d.len()];
        repair(d, m, w, h, p, &mut out).unwrap();
        out
    }

    #[test]
    fn linear_ramp_is_exact_inside_a_mask() {
        // a plane z = 1 + 0.01·i + 0.02·j: both axis interpolations are exact, so is Eq. 4
        let (w, h) = (40, 30);
        let d: Vec<f32> = (0..w * h).map(|k| 1.0 + 0.01 * (k / w) as f32 + 0.02 * (k % w) as f32).collect();
        let mut m = vec![0u8; w * h];
        for i in 8..20 {
            for j in 5..33 {
                m[i * w + j] = 255;
            }
        }
        let out = run_f32(&d, &m, w, h, &RepairParams::default());
        for k in 0..w * h {
            assert!((out[k] - d[k]).abs() < 1e-5, "{k}: {} vs {}", out[k], d[k]);
        }
    }

    #[test]
    fn eq4_weights_by_hand() {
        // one void pixel: up 1.0 at 1 px, down 3.0 at 3 px, left 2.0 at 2 px, right 4.0 at 2 px
        let (w, h) = (5, 5);
        let mut d = vec![0f32; 25];
        let mut m = vec![0u8; 25];
        // void column/row around (1, 2): rows 1..4 in column 2, columns 1..4 in row 1 (the rest valid)
        for k in 0..25 {
            d[k] = 9.0;
        }
        for &(i, j) in &[(1usize, 2usize), (2, 2), (3, 2), (1, 1), (1, 3)] {
            m[i * w + j] = 1;
        }
        d[2] = 1.0; // up of (1,2): (0,2), distance 1
        d[4 * w + 2] = 3.0; // down: (4,2), distance 3
        d[w] = 2.0; // left: (1,0), distance 2
        d[w + 4] = 4.0; // right: (1,4), distance 2
        let out = run_f32(&d, &m, w, h, &RepairParams::default());
        let (dw, ds, da, dd) = (1.0f32, 3.0f32, 2.0f32, 2.0f32);
        let (pw, ps, pa, pd) = (1.0f32, 3.0f32, 2.0f32, 4.0f32);
        let want = ((da + dd) * (dw * ps + ds * pw) / (dw + ds)
            + (dw + ds) * (dd * pa + da * pd) / (da + dd))
            / (dw + ds + da + dd);
        assert!((out[w + 2] - want).abs() < 1e-6, "{} vs {want}", out[w + 2]);
    }

    #[test]
    fn small_holes_get_the_median_big_ones_stay() {
        let (w, h) = (20, 20);
        let mut d = vec![2000u16; w * h];
        d[5 * w + 5] = 0; // a 1-pixel hole
        for i in 10..18 {
            for j in 10..18 {
                d[i * w + j] = 0; // 64 px
            }
        }
        let p = RepairParams { median_max_hole_px: 10, ..Default::default() };
        let mut out = vec![0u16; w * h];
        let st = repair(&d, &[], w, h, &p, &mut out).unwrap();
        assert_eq!(out[5 * w + 5], 2000);
        assert_eq!(out[12 * w + 12], 0);
        assert_eq!(st.median_filled, 1);
        let p = RepairParams { median_max_hole_px: 64, ..Default::default() };
        let st = repair(&d, &[], w, h, &p, &mut out).unwrap();
        assert_eq!(st.median_filled, 65);
        assert!(out.iter().all(|&v| v == 2000));
    }

    #[test]
    fn runs_of_ones_matches_a_plain_scan() {
        let mut x = 12345u64;
        for n in [0usize, 1, 7, 8, 9, 31, 64, 100] {
            let m: Vec<u8> = (0..n)
                .map(|_| {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    ((x >> 60) > 9) as u8 // long runs of both
                })
                .collect();
            let mut want = Vec::new();
            let mut j = 0;
            while j < n {
                if m[j] == 1 {
                    let s = j;
                    while j < n && m[j] == 1 {
                        j += 1;
                    }
                    want.push((s as u32, j as u32));
                } else {
                    j += 1;
                }
            }
            assert_eq!(runs_of_ones(&m), want, "{m:?}");
        }
    }

    #[test]
    fn bad_shapes_are_errors() {
        let mut out = vec![0f32; 4];
        assert!(repair(&[1f32; 4], &[0; 3], 2, 2, &RepairParams::default(), &mut out).is_err());
        assert!(repair(&[1f32; 3], &[], 2, 2, &RepairParams::default(), &mut out).is_err());
        assert!(repair(&[1f32; 0], &[], 0, 2, &RepairParams::default(), &mut out[..0]).is_err());
    }

    #[test]
    fn no_boundary_stays_a_hole() {
        let (w, h) = (6, 4);
        let d = vec![1.5f32; w * h];
        let m = vec![1u8; w * h];
        let out = run_f32(&d, &m, w, h, &RepairParams::default());
        assert!(out.iter().all(|&v| v == 0.0));
    }
}
