//! Glass meeting room: a box of glass walls (3–6 m × 3–5 m; panes on mullions or frameless
//! between corner posts, a glass door with handles, maybe one opaque back wall) with a table
//! and chairs inside, in an open office; the sensor walks around it 1–3 m away.

use super::parts::{furnish, glazed_wall, GlazedWall};
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

/// The room's footprint corners (counter-clockwise), for composing it into other floors.
pub(super) fn meeting_room(
    b: &mut Build,
    g: &mut Draw,
    c: [f64; 2],
    size: [f64; 2],
    h: f64,
) -> [[f64; 2]; 4] {
    let (hx, hy) = (0.5 * size[0], 0.5 * size[1]);
    let k = [[c[0] - hx, c[1] - hy], [c[0] + hx, c[1] - hy], [c[0] + hx, c[1] + hy], [c[0] - hx, c[1] + hy]];
    let top = h;
    let mullioned = g.chance(0.5);
    let glazing = Glazing::any(g, 0.3);
    let post = g.u(0.08, 0.15);
    let (pm, pr) = if g.chance(0.5) {
        (MaterialKind::Metal, g.u(0.2, 0.6))
    } else {
        (MaterialKind::Opaque, g.u(0.3, 0.8))
    };
    for q in &k {
        b.boxed([q[0], q[1], 0.5 * top], [post, post, top], 0.0, pm, pr);
    }
    let opaque_wall = if g.chance(0.4) { Some(g.int(0, 3)) } else { None };
    let door_wall = (opaque_wall.map_or(0, |w| w + 1) + g.int(0, 2)) % 4;
    for i in 0..4 {
        let (a0, e0) = (k[i], k[(i + 1) % 4]);
        let len = ((e0[0] - a0[0]).powi(2) + (e0[1] - a0[1]).powi(2)).sqrt();
        let dir = [(e0[0] - a0[0]) / len, (e0[1] - a0[1]) / len];
        let at = |s: f64| [a0[0] + dir[0] * s, a0[1] + dir[1] * s];
        let (a, e) = (at(0.5 * post), at(len - 0.5 * post));
        if Some(i) == opaque_wall {
            b.wall(a, e, 0.0, top, 0.1, g.u(0.3, 0.8));
            continue;
        }
        let style = if mullioned {
            let mut s = GlazedWall::mullioned(g, (1.0, 1.5), glazing);
            s.mullion_w = g.u(0.04, 0.08);
            s
        } else {
            GlazedWall::frameless((1.0, 1.5), glazing)
        };
        if i == door_wall && len > 2.4 {
            let dw = g.u(0.9, 1.0);
            let s0 = g.u(0.5 * post + 0.5, len - 0.5 * post - 0.5 - dw);
            let dh = g.u(2.0, 2.2).min(top - 0.1);
            glazed_wall(b, g, a, at(s0), 0.0, top, &style);
            glazed_wall(b, g, at(s0 + dw), e, 0.0, top, &style);
            b.pane(at(s0 + 0.005), at(s0 + dw - 0.005), 0.01, dh, &Glazing::single(g));
            b.wall(at(s0), at(s0 + dw), dh + 0.01, top, 0.08, g.u(0.3, 0.8));
            // handles on both faces
            let hq = at(s0 + dw - 0.08);
            let n = [-dir[1], dir[0]];
            for off in [-0.06, 0.06] {
                b.cylinder(
                    [hq[0] + off * n[0], hq[1] + off * n[1]],
                    0.015,
                    0.7,
                    1.3,
                    MaterialKind::Metal,
                    0.35,
                );
            }
        } else {
            glazed_wall(b, g, a, e, 0.0, top, &style);
        }
    }
    // table and chairs inside
    let tl = (size[0] - 1.6).clamp(0.8, 2.4);
    b.block(c, [tl, (size[1] - 1.8).clamp(0.6, 1.2), g.u(0.72, 0.76)], 0.0, g.u(0.2, 0.7));
    for j in 0..g.int(2, 6) {
        let sx = if j % 2 == 0 { 1.0 } else { -1.0 };
        let q = [c[0] + g.u(-0.4, 0.4) * tl, c[1] + sx * ((size[1] - 1.8).clamp(0.6, 1.2) * 0.5 + 0.35)];
        b.block(q, [0.5, 0.5, g.u(0.8, 1.0)], g.u(0.0, 90.0), g.u(0.05, 0.5));
    }
    k
}

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.7, 3.5);
    let (lx, ly) = (g.u(16.0, 30.0), g.u(12.0, 22.0));
    let (x0, x1) = (-0.5 * lx, 0.5 * lx);
    let (y0, y1) = (-0.5 * ly, 0.5 * ly);
    b.room([x0, y0], [x1, y1], h, g.u(0.3, 0.8), g);
    let size = [g.u(3.0, 6.0), g.u(3.0, 5.0)];
    let c = [g.u(-1.0, 1.0), g.u(-1.0, 1.0)];
    let top = if g.chance(0.5) { h } else { g.u(2.4, h) };
    let k = meeting_room(b, g, c, size, top);
    // around two or three sides of the room, 1–3 m away
    let d = g.u(1.0, 3.0);
    let (ax, ay) = (0.5 * size[0] + d, 0.5 * size[1] + d);
    let mut wp = vec![[c[0] - ax - g.u(1.0, 3.0), c[1] - ay], [c[0] + ax, c[1] - ay], [c[0] + ax, c[1] + ay]];
    if g.chance(0.5) {
        wp.push([c[0] - ax, c[1] + ay]);
    }
    for q in &mut wp {
        q[0] = q[0].clamp(x0 + 0.5, x1 - 0.5);
        q[1] = q[1].clamp(y0 + 0.5, y1 - 0.5);
    }
    let room: Vec<[f64; 2]> = vec![k[0], k[1], k[2], k[3], k[0]];
    furnish(b, g, [x0 + 0.3, y0 + 0.3], [x1 - 0.3, y1 - 0.3], (6, 14), &[&wp, &room], 0.6, h, true);
    wp
}
