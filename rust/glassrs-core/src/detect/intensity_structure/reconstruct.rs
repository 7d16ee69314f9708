//! Reconstruction of framed glass (Ye et al. 2023, Sec. III-C-1): from the candidate, search the
//! left and right boundaries along ∓x′ of G (a column whose returns lie on G over the pitch range
//! [−λ2, λ1] of the sub-cloud), then the upper and lower boundaries along ±y′ from inside the left
//! and right boundaries, take the common part, and move every beam inside onto G with Eq. 5.
//! Returns on G inside are the pane (GLASS); returns beyond G passed through it (BEHIND_GLASS,
//! reconstructed, raw range kept); returns before G are left alone (something in front).
//! A column whose returns lie before G over the pitch range (a wall corner, a jamb standing
//! proud) is a boundary too. A side without a boundary within reach is open: the region ends
//! there at the sub-cloud's extent. Returns less than `min_behind_m` behind G are solid, not
//! through-glass (a surface just behind a mis-fitted G is not seen through a pane).

use nalgebra::Vector3;

use super::candidates::{point, Peak};
use super::config::Config;
use super::structure::Features;
use crate::frame::Frame;
use crate::geometry::neighbourhood::{ring_window, Columns};
use crate::geometry::plane::PlaneFrame;
use crate::labels::Label;

/// The pane region found on G, in G's (x′, y′), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
    /// Which boundaries were found (left = −x′, right = +x′, top = +y′, bottom = −y′).
    pub left: bool,
    pub right: bool,
    pub top: bool,
    pub bottom: bool,
    /// Beams moved onto G / returns labelled GLASS.
    pub reconstructed: usize,
    pub on_pane: usize,
    /// The region failed the pane test (`min_pane_share`): nothing was labelled.
    pub rejected: bool,
}

impl Region {
    /// Framed: both side boundaries found.
    pub fn framed(&self) -> bool {
        self.left && self.right
    }
}

/// Per-point outputs the reconstruction writes into (layer 0, `rings × columns`).
pub struct Outputs<'a> {
    pub labels: &'a mut [u8],
    pub prob: &'a mut [f32],
    pub range: &'a mut [f32],
    pub x: &'a mut [f32],
    pub y: &'a mut [f32],
    pub z: &'a mut [f32],
    pub reconstructed: &'a mut [bool],
}

/// The nominal unit direction of (ring, column).
#[inline]
pub(crate) fn nominal_dir(frame: &Frame, ring: usize, col: usize) -> Vector3<f64> {
    let (sa, ca) = (frame.azimuth_deg[col] as f64).to_radians().sin_cos();
    let (se, ce) = (frame.elevation_deg[ring] as f64).to_radians().sin_cos();
    Vector3::new(ce * ca, ce * sa, se)
}

struct Ctx<'a> {
    frame: &'a Frame,
    g: PlaneFrame,
    n: Vector3<f64>,
    d: f64,
    cfg: &'a Config,
    cos_cone: f64,
    bright: f32,
}

impl Ctx<'_> {
    /// Range along `dir` to G.
    #[inline]
    fn rho(&self, dir: &Vector3<f64>) -> Option<f64> {
        let den = self.n.dot(dir);
        (den > 1e-6).then(|| self.d / den)
    }

    /// (x′, y′) where the nominal beam of (ring, col) meets G.
    #[inline]
    fn hit(&self, ring: usize, col: usize) -> Option<(f64, f64)> {
        let dir = nominal_dir(self.frame, ring, col);
        let rho = self.rho(&dir)?;
        let l = self.g.to_local(&(dir * rho));
        Some((l.x, l.y))
    }

    /// Whether the return at `i` lies before G (something between the sensor and the pane).
    #[inline]
    fn in_front(&self, i: usize) -> bool {
        let Some(p) = point(self.frame, i) else { return false };
        let r = self.frame.range[i] as f64;
        self.rho(&(p / r)).is_some_and(|rho| r < rho - self.cfg.plane_tolerance_m)
    }

    /// Whether the return at `i` is boundary material: on G, bright enough, and not the glass's
    /// own specular disc.
    #[inline]
    fn material(&self, i: usize) -> bool {
        let Some(p) = point(self.frame, i) else { return false };
        let r = self.frame.range[i] as f64;
        let dir = p / r;
        let Some(rho) = self.rho(&dir) else { return false };
        if (r - rho).abs() > self.cfg.plane_tolerance_m {
            return false;
        }
        let it = self.frame.intensity[i];
        if (it as f64) < self.cfg.boundary_min_intensity {
            return false;
        }
        !(it >= self.bright && self.n.dot(&dir) >= self.cos_cone)
    }
}

/// Find the region of `peak`'s pane and write its labels and corrected ranges into `out`.
pub fn reconstruct(
    frame: &Frame,
    cols: &Columns,
    peak: &Peak,
    feat: &Features,
    cfg: &Config,
    out: &mut Outputs<'_>,
) -> Region {
    let g = peak.frame;
    let n = g.normal();
    let ctx = Ctx {
        frame,
        g,
        n,
        d: n.dot(&g.origin),
        cfg,
        cos_cone: cfg.specular_cone_deg.to_radians().cos(),
        bright: (0.5 * cfg.intensity_threshold) as f32,
    };
    let (r0, c0) = (peak.cand.ring, peak.cand.column);
    let cols_n = frame.columns;
    // sub-cloud extent on G (the candidate frame and G share the beam through the candidate)
    let (mut sx0, mut sx1, mut sy0, mut sy1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for l in &peak.local {
        sx0 = sx0.min(l[0]);
        sx1 = sx1.max(l[0]);
        sy0 = sy0.min(l[1]);
        sy1 = sy1.max(l[1]);
    }
    // the rings of the pitch rule
    let el0 = frame.elevation_deg[r0] as f64;
    let rings = ring_window(&frame.elevation_deg, el0, 0.0);
    let lo = ring_window(&frame.elevation_deg, el0 - feat.lambda2_deg, 0.0).start.min(rings.start);
    let hi = ring_window(&frame.elevation_deg, el0 + feat.lambda1_deg, 0.0).end.max(rings.end);
    let pitch_rings = lo.min(r0)..hi.max(r0 + 1);
    // which way along the columns x′ grows
    let right_step: isize = match (ctx.hit(r0, c0), cols.offset(c0, 1).and_then(|c| ctx.hit(r0, c))) {
        (Some((a, _)), Some((b, _))) if b < a => -1,
        _ => 1,
    };
    // side search: returns (boundary found, x′ of the last column inside, that column)
    let side = |step: isize, extent: f64| -> (bool, f64, usize, usize) {
        let mut last = c0; // the last column inside
        for k in 1..cols_n as isize / 2 {
            let Some(col) = cols.offset(c0, step * k) else { break };
            let Some((x, _)) = ctx.hit(r0, col) else { break };
            if x.abs() > cfg.max_half_width_m {
                break;
            }
            let (mut hits, mut total) = (0usize, 0usize);
            for ring in pitch_rings.clone() {
                total += 1;
                let i = ring * cols_n + col;
                if ctx.material(i) || ctx.in_front(i) {
                    hits += 1;
                }
            }
            if total > 0 && hits as f64 >= cfg.boundary_coverage * total as f64 {
                return (true, x, last, col);
            }
            last = col;
        }
        (false, extent, c0, c0)
    };
    let (right, xr, cr, br) = side(right_step, sx1);
    let (left, xl, cl, bl) = side(-right_step, sx0);
    // returns of the boundaries found (the frame, the wall around the pane): with the specular
    // disc they pin the pane's plane over its whole width
    let mut anchors: Vec<usize> = Vec::new();
    for (found, col) in [(left, bl), (right, br)] {
        if found {
            anchors.extend((0..frame.rings).map(|ring| ring * cols_n + col).filter(|&i| ctx.material(i)));
        }
    }
    // column of the open side's extent, for the vertical probes
    let probe_of = |found: bool, c: usize, ext: f64, step: isize| -> usize {
        if found {
            return c;
        }
        let mut best = c0;
        for k in 1..cols_n as isize / 2 {
            let Some(col) = cols.offset(c0, step * k) else { break };
            match ctx.hit(r0, col) {
                Some((x, _)) if x.abs() <= ext.abs() => best = col,
                _ => break,
            }
        }
        best
    };
    let probes = [probe_of(left, cl, xl, -right_step), c0, probe_of(right, cr, xr, right_step)];
    // vertical search at each probe column
    let mut top_found = false;
    let mut bot_found = false;
    let mut y_top = f64::INFINITY;
    let mut y_bot = f64::NEG_INFINITY;
    for &col in &probes {
        let mut ring = r0 + 1;
        while ring < frame.rings {
            let Some((_, y)) = ctx.hit(ring, col) else { break };
            if y.abs() > cfg.max_half_height_m {
                break;
            }
            if ctx.material(ring * cols_n + col) {
                anchors.push(ring * cols_n + col);
                top_found = true;
                y_top = y_top.min(y);
                break;
            }
            ring += 1;
        }
        let mut ring = r0 as isize - 1;
        while ring >= 0 {
            let Some((_, y)) = ctx.hit(ring as usize, col) else { break };
            if y.abs() > cfg.max_half_height_m {
                break;
            }
            if ctx.material(ring as usize * cols_n + col) {
                anchors.push(ring as usize * cols_n + col);
                bot_found = true;
                y_bot = y_bot.max(y);
                break;
            }
            ring -= 1;
        }
    }
    if !top_found {
        y_top = sy1;
    }
    if !bot_found {
        y_bot = sy0;
    }
    let mut reg = Region {
        x_min: xl.min(0.0),
        x_max: xr.max(0.0),
        y_min: y_bot.min(0.0),
        y_max: y_top.max(0.0),
        left,
        right,
        top: top_found,
        bottom: bot_found,
        reconstructed: 0,
        on_pane: 0,
        rejected: false,
    };
    // the beams inside, from the left to the right end: decided first, applied when the region
    // looks like a pane (most of its returns passed through G or are glass's own echo)
    let prob = if reg.framed() { 0.95 } else { 0.8 };
    let mut moves: Vec<(usize, f64, Vector3<f64>)> = Vec::new(); // (index, range, direction); range 0 = on the pane
    let mut solid = 0usize;
    let visit = |col: usize, reg: &Region, moves: &mut Vec<(usize, f64, Vector3<f64>)>, solid: &mut usize| {
        for ring in 0..frame.rings {
            let i = ring * cols_n + col;
            let Some(p) = point(frame, i) else { continue };
            let r = frame.range[i] as f64;
            let dir = p / r;
            let Some(rho) = ctx.rho(&dir) else { continue };
            let l = g.to_local(&(dir * rho));
            // strictly inside (boundary beams stay what they are); the candidate's own beam too
            let inside = l.x > reg.x_min && l.x < reg.x_max && l.y > reg.y_min && l.y < reg.y_max;
            if !inside && i != peak.cand.index {
                continue;
            }
            if out.labels[i] == Label::Glass as u8 || out.labels[i] == Label::BehindGlass as u8 {
                continue; // already claimed by another pane
            }
            if r > rho + cfg.min_behind_m.max(cfg.plane_tolerance_m) {
                moves.push((i, rho, dir));
            } else if r >= rho - cfg.plane_tolerance_m && !ctx.material(i) {
                moves.push((i, 0.0, dir));
            } else {
                *solid += 1;
            }
        }
    };
    visit(c0, &reg, &mut moves, &mut solid);
    for step in [right_step, -right_step] {
        for k in 1..cols_n as isize / 2 {
            let Some(col) = cols.offset(c0, step * k) else { break };
            let Some((x, _)) = ctx.hit(r0, col) else { break };
            if x <= reg.x_min || x >= reg.x_max {
                break;
            }
            visit(col, &reg, &mut moves, &mut solid);
        }
    }
    let pass = moves.len() as f64;
    if pass < cfg.min_pane_share * (pass + solid as f64) {
        reg.rejected = true;
        return reg;
    }
    let refit = refit_plane(frame, peak, &anchors, &ctx, cfg);
    for (i, rho, dir) in moves {
        out.prob[i] = prob;
        if rho > 0.0 {
            let rho = refit
                .and_then(|pl| pl.range_along_dir(&dir))
                .filter(|r| (r - rho).abs() < 0.5)
                .unwrap_or(rho);
            out.labels[i] = Label::BehindGlass as u8;
            out.reconstructed[i] = true;
            out.range[i] = rho as f32;
            let q = dir * rho;
            out.x[i] = q.x as f32;
            out.y[i] = q.y as f32;
            out.z[i] = q.z as f32;
            reg.reconstructed += 1;
        } else {
            out.labels[i] = Label::Glass as u8;
            reg.on_pane += 1;
        }
    }
    reg
}

/// The plane through the boundaries found and the specular disc: a least-squares fit over the
/// pane's whole width (the disc alone spans a few decimetres, so a small tilt of its fit grows
/// across a wide pane). `None` with fewer than two boundaries' returns, or a poor fit.
fn refit_plane(
    frame: &Frame,
    peak: &Peak,
    anchors: &[usize],
    ctx: &Ctx<'_>,
    cfg: &Config,
) -> Option<crate::geometry::Plane> {
    if anchors.len() < 4 {
        return None;
    }
    let level = (cfg.bright_level * cfg.intensity_threshold) as f32;
    let mut pts: Vec<Vector3<f64>> = anchors.iter().filter_map(|&i| point(frame, i)).collect();
    for &i in &peak.subcloud {
        let i = i as usize;
        if frame.intensity[i] >= level {
            if let Some(p) = point(frame, i) {
                let r = frame.range[i] as f64;
                if ctx.rho(&(p / r)).is_some_and(|rho| (r - rho).abs() <= cfg.plane_tolerance_m) {
                    pts.push(p);
                }
            }
        }
    }
    let (pl, rms) = crate::geometry::plane::fit_plane(&pts)?;
    let tilt = pl.normal.dot(&ctx.n).abs().clamp(-1.0, 1.0).acos().to_degrees();
    (rms <= 0.5 * cfg.plane_tolerance_m && tilt <= 10.0).then_some(pl)
}

#[cfg(test)]
mod tests {
    use super::super::{candidates, structure, Config};
    use super::*;

    /// A framed pane x = 1.5, |y| < 0.5, z ∈ [−0.4, 0.4] (frame bars 5 cm wide around it, a wall
    /// beside it in the same plane), a room wall at x = 4 behind it; the specular disc of glass
    /// within 7° of the normal.
    fn scene() -> Frame {
        let el: Vec<f32> = (0..16).map(|r| -15.0 + 2.0 * r as f32).collect();
        let az: Vec<f32> = (0..1800).map(|c| (180.0 - 0.2 * c as f32).rem_euclid(360.0)).collect();
        let (mut rg, mut it) = (Vec::new(), Vec::new());
        for &e in &el {
            for &a in &az {
                let a = ((a as f64 + 180.0).rem_euclid(360.0) - 180.0).to_radians();
                let e = (e as f64).to_radians();
                let d = Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
                if d.x < 0.2 {
                    rg.push(f32::NAN);
                    it.push(0.0);
                    continue;
                }
                let t = 1.5 / d.x;
                let (y, z) = (d.y * t, d.z * t);
                let th = d.x.acos().to_degrees();
                if y.abs() < 0.5 && z.abs() < 0.4 {
                    if th <= 7.0 {
                        rg.push(t as f32);
                        it.push((250.0 * (1.0 - 0.6 * (th / 7.0).powi(2))) as f32);
                    } else {
                        rg.push((4.0 / d.x) as f32); // through the pane
                        it.push(20.0);
                    }
                } else {
                    rg.push(t as f32); // frame bars and the wall around the pane
                    it.push(40.0);
                }
            }
        }
        let mut f = Frame::from_ranges(rg, az, el).unwrap();
        f.intensity = it;
        f
    }

    #[test]
    fn framed_pane_is_bounded_and_moved_onto_its_plane_with_eq5() {
        let f = scene();
        let cfg = Config { intensity_threshold: 120.0, ..Config::default() };
        let cols = Columns::new(&f.azimuth_deg);
        let mut cands = Vec::new();
        candidates::select(&f, &cfg, &mut cands);
        let mut s = candidates::Scratch::default();
        let pk = candidates::evaluate(&f, &cols, &cands[0], &cfg, &mut s).unwrap();
        let mut h = Vec::new();
        let feat = structure::features(&pk, &f.intensity, &cfg, &mut h);
        let n = f.layer_len();
        let (mut labels, mut prob, mut range) = (vec![1u8; n], vec![0f32; n], f.range.clone());
        let (mut x, mut y, mut z, mut rec) = (f.x.clone(), f.y.clone(), f.z.clone(), vec![false; n]);
        let mut out = Outputs {
            labels: &mut labels,
            prob: &mut prob,
            range: &mut range,
            x: &mut x,
            y: &mut y,
            z: &mut z,
            reconstructed: &mut rec,
        };
        let reg = reconstruct(&f, &cols, &pk, &feat, &cfg, &mut out);
        assert!(reg.left && reg.right && reg.top && reg.bottom, "{reg:?}");
        // X′ points to −y: the region spans the pane to within a column / a ring
        assert!((reg.x_min + 0.5).abs() < 0.03 && (reg.x_max - 0.5).abs() < 0.03, "{reg:?}");
        assert!((reg.y_min + 0.4).abs() < 0.06 && (reg.y_max - 0.4).abs() < 0.06, "{reg:?}");
        // every through-pane beam is moved onto x = 1.5 (Eq. 5 against the ray–plane intersection)
        let mut moved = 0;
        for i in 0..n {
            let through = f.range[i].is_finite() && f.range[i] > 2.0 && (f.x[i] as f64) < 4.1;
            let t = f.range[i] as f64 / 4.0 * 1.5; // the same beam meets x = 1.5 at 1.5/4 of its range
            if rec[i] {
                moved += 1;
                assert!(through);
                assert!((range[i] as f64 - t).abs() < 2e-3, "{} vs {t}", range[i]);
                assert!((x[i] as f64 - 1.5).abs() < 2e-3);
                assert_eq!(labels[i], Label::BehindGlass as u8);
            }
        }
        assert!(moved > 100 && moved == reg.reconstructed);
        // frame bars and wall stay opaque
        for (l, it) in labels.iter().zip(&f.intensity) {
            if *it == 40.0 {
                assert_eq!(*l, 1);
            }
        }
    }
}
