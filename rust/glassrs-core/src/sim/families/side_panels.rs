//! Glass side panels along a corridor (one side or both), framed on mullions or frameless, with
//! offices behind them; the sensor walks down the corridor, parallel to the glass (grazing
//! incidence).

use super::parts::{furnish, glazed_wall, GlazedWall};
use super::{Build, Draw, Glazing};

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.5, 3.2);
    let len = g.u(12.0, 25.0);
    let cw = g.u(1.8, 3.5);
    let (yl, yr) = (-0.5 * cw, 0.5 * cw);
    let office = g.u(3.0, 6.0);
    let both = g.chance(0.4);
    let lo = [-1.0, if both { yl - office } else { yl }];
    let hi = [len + 1.0, yr + office];
    b.floor([lo[0] - 0.5, lo[1] - 0.5], [hi[0] + 0.5, hi[1] + 0.5], g.u(0.15, 0.45));
    b.ceiling([lo[0] - 0.5, lo[1] - 0.5], [hi[0] + 0.5, hi[1] + 0.5], h, g.u(0.5, 0.85));
    let wr = g.u(0.3, 0.8);
    b.wall([lo[0], lo[1]], [lo[0], hi[1]], 0.0, h, 0.1, wr);
    b.wall([hi[0], lo[1]], [hi[0], hi[1]], 0.0, h, 0.1, wr);
    let sides: Vec<f64> = if both { vec![1.0, -1.0] } else { vec![1.0] };
    for &s in &sides {
        let y = s * 0.5 * cw;
        let back = y + s * office;
        b.wall([lo[0], back], [hi[0], back], 0.0, h, 0.1, g.u(0.3, 0.8));
        // the glazed run, opaque at both ends, maybe broken by a stretch of wall
        let a = g.u(0.0, 2.0);
        let e = len - g.u(0.0, 2.0);
        b.wall([lo[0], y], [a, y], 0.0, h, 0.1, wr);
        b.wall([e, y], [hi[0], y], 0.0, h, 0.1, wr);
        let mut style = if g.chance(0.5) {
            {
                let gl = Glazing::any(g, 0.3);
                GlazedWall::mullioned(g, (1.0, 2.5), gl)
            }
        } else {
            GlazedWall::frameless((1.0, 2.5), Glazing::any(g, 0.3))
        };
        style.mullion_d = style.mullion_d.min(0.12);
        if g.chance(0.5) {
            let m = g.u(a + 0.3 * (e - a), a + 0.6 * (e - a));
            let w = g.u(0.5, 2.0);
            glazed_wall(b, g, [a, y], [m, y], 0.0, h, &style);
            b.wall([m, y], [m + w, y], 0.0, h, 0.1, wr);
            glazed_wall(b, g, [m + w, y], [e, y], 0.0, h, &style);
        } else {
            glazed_wall(b, g, [a, y], [e, y], 0.0, h, &style);
        }
        // offices: partitions across, desks and cabinets
        let mut x = a + g.u(2.5, 5.0);
        while x < e - 1.0 {
            b.wall([x, y + s * 0.06], [x, back], 0.0, h, 0.1, g.u(0.3, 0.8));
            x += g.u(3.0, 5.0);
        }
        let (ya, yb) = if s > 0.0 { (y + 0.3, back - 0.1) } else { (back + 0.1, y - 0.3) };
        furnish(b, g, [a, ya], [e, yb], (3, 8), &[&[[0.0, 0.0], [len, 0.0]]], 0.0, h, false);
    }
    if !both {
        // the opposite wall, with door leaves set in it
        b.wall([lo[0], yl], [hi[0], yl], 0.0, h, 0.1, g.u(0.3, 0.8));
        let mut x = g.u(1.0, 4.0);
        while x < len - 1.0 {
            b.boxed(
                [x, yl + 0.03, 1.0],
                [0.9, 0.04, 2.0],
                0.0,
                crate::sim::scene::MaterialKind::Opaque,
                g.u(0.1, 0.6),
            );
            x += g.u(3.0, 6.0);
        }
    }
    let lat = (0.5 * cw - 0.6).max(0.0);
    let y0 = g.u(-lat, lat);
    let wp = vec![[0.0, y0], [len * g.u(0.6, 0.9), (y0 + g.u(-0.3, 0.3)).clamp(-lat, lat)]];
    wp
}
