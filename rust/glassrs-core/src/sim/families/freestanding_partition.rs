//! Freestanding glazed partition: one pane 1.5–4 m long, single or double glazed (6–24 mm gap),
//! framed or frameless, standing at 15–75° to the path in an open hall with nothing flanking it;
//! the sensor walks past it.

use super::parts::furnish;
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.8, 4.0);
    let (lx, ly) = (g.u(15.0, 25.0), g.u(12.0, 20.0));
    let (x0, x1) = (-0.45 * lx, 0.55 * lx);
    let (y0, y1) = (-0.5 * ly, 0.5 * ly);
    b.room([x0, y0], [x1, y1], h, g.u(0.3, 0.8), g);
    let len = g.u(1.5, 4.0);
    let alpha = g.u(15.0, 75.0).to_radians() * g.sign();
    let side = g.sign();
    let off = 0.5 * len * alpha.sin().abs() + g.u(0.7, 2.0);
    let c = [g.u(-1.0, 1.0), side * off];
    let (s, co) = alpha.sin_cos();
    let a = [c[0] - 0.5 * len * co, c[1] - 0.5 * len * s];
    let e = [c[0] + 0.5 * len * co, c[1] + 0.5 * len * s];
    let mut glazing = Glazing::any(g, 0.5);
    if g.chance(0.4) {
        glazing = glazing.framed(g);
    }
    let base = if g.chance(0.5) { 0.0 } else { g.u(0.03, 0.1) };
    let top = base + g.u(1.8, 2.5);
    b.pane(a, e, base, top, &glazing);
    if base > 0.0 {
        // two small metal feet under a raised pane
        for t in [0.15, 0.85] {
            let q = [a[0] + t * (e[0] - a[0]), a[1] + t * (e[1] - a[1])];
            b.cylinder(q, 0.02, 0.0, base, MaterialKind::Metal, 0.4);
        }
    }
    // inside the hall, 0.8 m from its walls
    let wp =
        vec![[-g.u(4.0, 7.0).min(-x0 - 0.8), g.u(-0.3, 0.3)], [g.u(2.0, 5.0).min(x1 - 0.8), g.u(-0.3, 0.3)]];
    furnish(b, g, [x0 + 0.3, y0 + 0.3], [x1 - 0.3, y1 - 0.3], (5, 12), &[&wp, &[a, e]], 0.6, h, true);
    wp
}
