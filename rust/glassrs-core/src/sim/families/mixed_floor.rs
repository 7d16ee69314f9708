//! A mixed floor: one open office with several kinds of glass — a curtain wall at one end, a glass
//! meeting room, a partition with a glass door (and glass side lights) at the other end, maybe a
//! freestanding glass screen — walked from the door past the room up to the façade.

use super::glass_room::meeting_room;
use super::parts::{furnish, glazed_wall, GlazedWall};
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.7, 3.6);
    let (xw, xe) = (-g.u(10.0, 14.0), g.u(10.0, 14.0));
    let (ys, yn) = (-g.u(7.0, 10.0), g.u(7.0, 10.0));
    let lobby = xw - g.u(4.0, 8.0);
    b.floor([lobby - 0.5, ys - 0.5], [xe + 0.1, yn + 0.5], g.u(0.15, 0.45));
    b.ceiling([lobby - 0.5, ys - 0.5], [xe + 0.1, yn + 0.5], h, g.u(0.5, 0.85));
    let wr = g.u(0.3, 0.8);
    b.wall([lobby, ys], [xe, ys], 0.0, h, 0.1, wr);
    b.wall([lobby, yn], [xe, yn], 0.0, h, 0.1, wr);
    b.wall([lobby, ys], [lobby, yn], 0.0, h, 0.1, wr);
    // east: a curtain wall between opaque ends, a street beyond
    let (fa, fb) = (ys + g.u(0.5, 2.0), yn - g.u(0.5, 2.0));
    let fr = g.u(0.3, 0.8);
    b.wall([xe, ys], [xe, fa], 0.0, h, 0.2, fr);
    b.wall([xe, fb], [xe, yn], 0.0, h, 0.2, fr);
    let mut cw = {
        let gl = Glazing::any(g, 0.5);
        GlazedWall::mullioned(g, (0.8, 1.6), gl)
    };
    if h > 2.9 {
        cw.transoms.push((g.u(2.1, 2.8), g.u(0.05, 0.12)));
    }
    glazed_wall(b, g, [xe, fa], [xe, fb], 0.0, h, &cw);
    let far = xe + g.u(8.0, 25.0);
    b.floor([xe + 0.1, ys - 5.0], [far + 1.0, yn + 5.0], g.u(0.1, 0.4));
    b.wall([far, ys - 5.0], [far, yn + 5.0], 0.0, g.u(3.0, 10.0), 0.3, g.u(0.2, 0.7));
    for _ in 0..g.int(1, 5) {
        let c = [g.u(xe + 2.0, far - 1.0), g.u(ys, yn)];
        b.block(c, [g.u(1.5, 4.5), g.u(0.6, 1.9), g.u(0.5, 1.6)], g.u(0.0, 180.0), g.u(0.05, 0.8));
    }
    // west: a partition with a glass door and glass side lights, a lobby behind it
    let yd = g.u(ys + 2.0, ys + 4.0);
    let leaf = g.u(0.9, 1.0);
    let light = g.u(0.6, 1.5);
    let dh = g.u(2.0, 2.3).min(h - 0.1);
    let pr = g.u(0.3, 0.8);
    b.wall([xw, ys], [xw, yd - 0.5 * leaf - light], 0.0, h, 0.12, pr);
    b.wall([xw, yd + 0.5 * leaf + light], [xw, yn], 0.0, h, 0.12, pr);
    b.wall([xw, yd - 0.5 * leaf - light], [xw, yd + 0.5 * leaf + light], dh + 0.05, h, 0.12, pr);
    let mut dg = Glazing::single(g);
    if g.chance(0.5) {
        dg = dg.framed(g);
    }
    b.pane([xw, yd - 0.5 * leaf], [xw, yd + 0.5 * leaf], 0.01, dh, &dg);
    for off in [-0.06, 0.06] {
        b.cylinder([xw + off, yd + 0.5 * leaf - 0.08], 0.015, 0.6, 1.4, MaterialKind::Metal, 0.35);
    }
    let lg = Glazing::single(g);
    for s in [-1.0, 1.0] {
        // a metal post between the leaf and the side light, then the light
        b.boxed(
            [xw, yd + s * (0.5 * leaf + 0.025), 0.5 * dh],
            [0.1, 0.05, dh],
            0.0,
            MaterialKind::Metal,
            0.35,
        );
        let (a, e) = (yd + s * (0.5 * leaf + 0.05), yd + s * (0.5 * leaf + light));
        b.pane([xw, a.min(e)], [xw, a.max(e)], 0.0, dh, &lg);
    }
    // the meeting room in the middle of the floor, north of the walk
    let size = [g.u(3.0, 5.0), g.u(3.0, 4.0)];
    let c = [g.u(-3.0, 2.0), yd + 1.5 + 0.5 * size[1] + g.u(1.0, 2.5)];
    let top = if g.chance(0.5) { h } else { g.u(2.4, h) };
    let k = if c[1] + 0.5 * size[1] < yn - 0.5 { Some(meeting_room(b, g, c, size, top)) } else { None };
    // the walk: from the door, past the room, up to the façade
    // (south of the room, then east of it before turning to the façade)
    let yw = yd + g.u(0.0, 1.0);
    let wp = vec![
        [xw + g.u(0.8, 1.5), yd + g.u(-0.3, 0.3)],
        [c[0], yw],
        [xe - g.u(3.0, 4.5), yw + g.u(-0.3, 0.3)],
        [xe - g.u(1.0, 2.0), g.u(fa + 1.0, fb - 1.0)],
    ];
    // maybe a freestanding glass screen south of the walk
    let mut screen = vec![[0.0, ys + 0.3], [0.0, ys + 0.3]];
    if g.chance(0.5) && yd - ys > 3.0 {
        let x = g.u(xw + 3.0, xe - 3.0);
        let len = g.u(1.5, 2.5);
        let a = g.u(15.0, 75.0).to_radians();
        let y = ys + 0.5 * len + 0.4;
        let p0 = [x - 0.5 * len * a.cos(), y - 0.5 * len * a.sin()];
        let p1 = [x + 0.5 * len * a.cos(), y + 0.5 * len * a.sin()];
        if (p1[1].max(p0[1])) < yd - 1.5 {
            b.pane(p0, p1, 0.0, g.u(1.8, 2.2), &Glazing::any(g, 0.5));
            screen = vec![p0, p1];
        }
    }
    let room: Vec<[f64; 2]> = match k {
        Some(k) => vec![k[0], k[1], k[2], k[3], k[0]],
        None => vec![c, c],
    };
    furnish(b, g, [xw + 0.5, ys + 0.3], [xe - 0.8, yn - 0.3], (8, 16), &[&wp, &room, &screen], 0.6, h, true);
    furnish(b, g, [lobby + 0.3, ys + 0.3], [xw - 0.5, yn - 0.3], (1, 4), &[&wp], 0.6, h, false);
    wp
}
