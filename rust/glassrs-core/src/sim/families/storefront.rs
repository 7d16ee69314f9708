//! Storefront / atrium: a glass façade of large panes (1.5–3 m, frameless or on slim mullions)
//! between opaque piers, onto a large space with furniture, planters and columns 2–15 m behind
//! it; the sensor walks along a mall corridor in front of it and turns towards the glass.

use super::parts::{furnish, glazed_wall, GlazedWall};
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.8, 4.5);
    let len = g.u(14.0, 24.0);
    let (x0, x1) = (-0.5 * len, 0.5 * len);
    let corridor = g.u(3.0, 8.0);
    let inside = g.u(10.0, 25.0);
    // corridor (y < 0) and the space behind the glass (y > 0) under one ceiling
    b.floor([x0 - 0.5, -corridor - 0.5], [x1 + 0.5, inside + 0.5], g.u(0.15, 0.45));
    b.ceiling([x0 - 0.5, -corridor - 0.5], [x1 + 0.5, inside + 0.5], h, g.u(0.5, 0.85));
    let wr = g.u(0.3, 0.8);
    b.wall([x0, -corridor], [x1, -corridor], 0.0, h, 0.1, wr);
    b.wall([x0, -corridor], [x0, inside], 0.0, h, 0.1, wr);
    b.wall([x1, -corridor], [x1, inside], 0.0, h, 0.1, wr);
    b.wall([x0, inside], [x1, inside], 0.0, h, 0.1, g.u(0.2, 0.8));
    // the façade along y = 0: piers and glazed bays, maybe an open entrance
    let pier_refl = g.u(0.2, 0.8);
    let frameless = g.chance(0.5);
    let glazing = Glazing::any(g, 0.3);
    let head = g.u(2.2, h - 0.2).max(2.2);
    let mut x = x0;
    let mut entrance_done = !g.chance(0.5);
    while x < x1 - 0.5 {
        let pier = g.u(0.3, 1.2).min(x1 - x);
        b.wall([x, 0.0], [x + pier, 0.0], 0.0, h, 0.3, pier_refl);
        x += pier;
        if x >= x1 - 0.5 {
            break;
        }
        let bay = g.u(3.0, 8.0).min(x1 - x);
        if bay < 1.0 {
            b.wall([x, 0.0], [x1, 0.0], 0.0, h, 0.3, pier_refl);
            break;
        }
        if !entrance_done && bay > 3.0 {
            // an open entrance in the middle of the bay
            let gap = g.u(1.5, 2.5).min(bay - 1.5);
            let a = x + 0.5 * (bay - gap);
            let style = style(g, frameless, glazing);
            glazed_wall(b, g, [x, 0.0], [a, 0.0], 0.0, head, &style);
            glazed_wall(b, g, [a + gap, 0.0], [x + bay, 0.0], 0.0, head, &style);
            entrance_done = true;
        } else {
            let style = style(g, frameless, glazing);
            glazed_wall(b, g, [x, 0.0], [x + bay, 0.0], 0.0, head, &style);
        }
        // fascia above the glass
        b.wall([x, 0.0], [x + bay, 0.0], head, h, 0.3, pier_refl);
        x += bay;
    }
    // the walk along the corridor, then towards the glass
    let d = g.u(1.5, (corridor - 0.8).min(4.0));
    let s = g.sign();
    let xa = s * g.u(0.3 * len, 0.4 * len);
    let xb = -s * g.u(0.0, 0.3 * len);
    let wp = vec![[xa, -d], [xb, -d], [xb + g.u(-1.0, 1.0), -g.u(0.8, 1.5)]];
    // behind the glass: furniture, planters, columns 2–15 m from it
    furnish(b, g, [x0 + 0.3, 2.0], [x1 - 0.3, (inside - 0.3).min(15.0)], (6, 14), &[&wp], 0.6, h, true);
    // a few things in the corridor (benches, bins, people)
    for _ in 0..g.int(0, 3) {
        let c = [g.u(x0 + 0.5, x1 - 0.5), -corridor + g.u(0.3, 0.8)];
        b.cylinder(c, g.u(0.15, 0.3), 0.0, g.u(0.5, 1.8), MaterialKind::Opaque, g.u(0.1, 0.6));
    }
    wp
}

fn style(g: &mut Draw, frameless: bool, glazing: Glazing) -> GlazedWall {
    if frameless {
        GlazedWall::frameless((1.5, 3.0), glazing)
    } else {
        let mut s = GlazedWall::mullioned(g, (1.5, 3.0), glazing);
        s.mullion_w = g.u(0.05, 0.08);
        s
    }
}
