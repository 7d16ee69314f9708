//! Building parts the families share: glazed walls with mullions and transoms, furniture and
//! clutter placed clear of the walk.

use super::{dist, Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

/// How a glazed wall is divided.
#[derive(Debug, Clone)]
pub(crate) struct GlazedWall {
    /// Pane width range, m: the wall is split into equal panes whose width falls in it.
    pub pane_w: (f64, f64),
    /// Mullion width along the wall and depth across it, m (width 0: frameless butt joints of
    /// 3–5 mm with nothing in them).
    pub mullion_w: f64,
    pub mullion_d: f64,
    pub mullion_refl: f64,
    pub mullion_material: MaterialKind,
    /// Transoms: (height of the bar's centre, bar height), m.
    pub transoms: Vec<(f64, f64)>,
    pub glazing: Glazing,
}

impl GlazedWall {
    /// Aluminium mullions 5–15 cm wide, 8–20 cm deep.
    pub fn mullioned(g: &mut Draw, pane_w: (f64, f64), glazing: Glazing) -> GlazedWall {
        GlazedWall {
            pane_w,
            mullion_w: g.u(0.05, 0.15),
            mullion_d: g.u(0.08, 0.2),
            mullion_refl: g.u(0.2, 0.6),
            mullion_material: MaterialKind::Metal,
            transoms: Vec::new(),
            glazing,
        }
    }
    /// Frameless, butt-jointed panes.
    pub fn frameless(pane_w: (f64, f64), glazing: Glazing) -> GlazedWall {
        GlazedWall {
            pane_w,
            mullion_w: 0.0,
            mullion_d: 0.0,
            mullion_refl: 0.3,
            mullion_material: MaterialKind::Metal,
            transoms: Vec::new(),
            glazing,
        }
    }
}

/// A glazed wall from `a` to `b` between `z0` and `z1`: mullions at both ends and between the
/// panes, transom bars across, one pane per bay and band. Returns the number of panes.
pub(crate) fn glazed_wall(
    b: &mut Build,
    g: &mut Draw,
    a: [f64; 2],
    e: [f64; 2],
    z0: f64,
    z1: f64,
    w: &GlazedWall,
) -> usize {
    let len = dist(a, e);
    let dir = [(e[0] - a[0]) / len, (e[1] - a[1]) / len];
    let yaw = dir[1].atan2(dir[0]).to_degrees();
    let at = |s: f64| [a[0] + dir[0] * s, a[1] + dir[1] * s];
    let target = g.u(w.pane_w.0, w.pane_w.1);
    let joint = if w.mullion_w > 0.0 { w.mullion_w } else { g.u(0.003, 0.005) };
    // as many bays as keep the panes inside the width range (a run too short for the smallest
    // pane is one pane)
    let fewest = ((len / (w.pane_w.1 + joint)).ceil() as usize).max(1);
    let most = ((len / (w.pane_w.0 + joint)).floor() as usize).max(fewest);
    let bays = ((len / (target + joint)).round() as usize).clamp(fewest, most);
    let bay = len / bays as f64;
    if w.mullion_w > 0.0 {
        for i in 0..=bays {
            let s = (i as f64 * bay).clamp(0.5 * w.mullion_w, len - 0.5 * w.mullion_w);
            let c = at(s);
            b.boxed(
                [c[0], c[1], 0.5 * (z0 + z1)],
                [w.mullion_w, w.mullion_d, z1 - z0],
                yaw,
                w.mullion_material,
                w.mullion_refl,
            );
        }
    }
    // bands between transoms
    let mut edges = vec![(z0, z0)];
    for &(zc, h) in &w.transoms {
        if zc - 0.5 * h > z0 + 0.2 && zc + 0.5 * h < z1 - 0.2 {
            let m = at(0.5 * len);
            b.boxed(
                [m[0], m[1], zc],
                [len, w.mullion_d.max(0.06), h],
                yaw,
                w.mullion_material,
                w.mullion_refl,
            );
            edges.push((zc - 0.5 * h, zc + 0.5 * h));
        }
    }
    edges.push((z1, z1));
    let mut panes = 0;
    for i in 0..bays {
        let s0 = i as f64 * bay + 0.5 * joint;
        let s1 = (i + 1) as f64 * bay - 0.5 * joint;
        for k in 0..edges.len() - 1 {
            let (zb, zt) = (edges[k].1, edges[k + 1].0);
            if zt - zb > 0.05 && s1 - s0 > 0.05 {
                b.pane(at(s0), at(s1), zb, zt, &w.glazing);
                panes += 1;
            }
        }
    }
    panes
}

/// Distance from `q` to the polyline `wp`.
pub(crate) fn dist_to_path(q: [f64; 2], wp: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for w in wp.windows(2) {
        let (a, e) = (w[0], w[1]);
        let d = [e[0] - a[0], e[1] - a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t =
            if l2 > 0.0 { (((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0) } else { 0.0 };
        best = best.min(dist(q, [a[0] + t * d[0], a[1] + t * d[1]]));
    }
    if wp.len() == 1 {
        best = dist(q, wp[0]);
    }
    best
}

/// `n.0`–`n.1` pieces of furniture and clutter (desks, cabinets, chairs, planters, bins, people, columns)
/// in the rectangle `lo`–`hi`, each at least `clear` m (plus 0.5 m) from every polyline of `avoid` (the walk,
/// panes); `columns` allows
/// opaque or metal columns up to the ceiling `h`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn furnish(
    b: &mut Build,
    g: &mut Draw,
    lo: [f64; 2],
    hi: [f64; 2],
    n: (usize, usize),
    avoid: &[&[[f64; 2]]],
    clear: f64,
    h: f64,
    columns: bool,
) {
    if hi[0] - lo[0] < 0.8 || hi[1] - lo[1] < 0.8 {
        return;
    }
    let n = g.int(n.0, n.1);
    for _ in 0..n {
        for _try in 0..8 {
            let c = [g.u(lo[0] + 0.4, hi[0] - 0.4), g.u(lo[1] + 0.4, hi[1] - 0.4)];
            if avoid.iter().any(|wp| dist_to_path(c, wp) < clear + 0.5) {
                continue;
            }
            let kind = g.int(0, if columns { 6 } else { 5 });
            match kind {
                // desk or table
                0 => {
                    b.block(c, [g.u(1.0, 1.8), g.u(0.6, 0.9), g.u(0.7, 0.78)], g.u(0.0, 90.0), g.u(0.2, 0.7))
                }
                // cabinet
                1 => b.block(c, [g.u(0.4, 1.2), g.u(0.4, 0.6), g.u(1.0, 2.0)], g.u(0.0, 90.0), g.u(0.2, 0.8)),
                // chair
                2 => b.block(
                    c,
                    [g.u(0.45, 0.6), g.u(0.45, 0.6), g.u(0.8, 1.1)],
                    g.u(0.0, 90.0),
                    g.u(0.05, 0.5),
                ),
                // planter or bin
                3 => b.cylinder(c, g.u(0.15, 0.4), 0.0, g.u(0.4, 1.2), MaterialKind::Opaque, g.u(0.1, 0.5)),
                // a person standing
                4 => b.cylinder(c, g.u(0.15, 0.25), 0.0, g.u(1.5, 1.9), MaterialKind::Opaque, g.u(0.05, 0.6)),
                // a metal bin or pole
                5 => b.cylinder(c, g.u(0.03, 0.25), 0.0, g.u(0.6, 1.2), MaterialKind::Metal, g.u(0.2, 0.5)),
                // column to the ceiling
                _ => {
                    if g.chance(0.5) {
                        b.cylinder(c, g.u(0.15, 0.4), 0.0, h, MaterialKind::Opaque, g.u(0.3, 0.8));
                    } else {
                        let s = g.u(0.3, 0.6);
                        b.block(c, [s, s, h], 0.0, g.u(0.3, 0.8));
                    }
                }
            }
            break;
        }
    }
}
