//! Curved glass: a frameless curved pane of radius 1–6 m (arc 40–120°, at most 8 m long), convex
//! or concave towards the sensor, in a room with objects behind it; the sensor walks towards it
//! or past it.

use super::parts::furnish;
use super::{Build, Draw};

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.6, 3.5);
    let (lx, ly) = (g.u(14.0, 22.0), g.u(12.0, 18.0));
    let (x0, x1) = (-0.4 * lx, 0.6 * lx);
    let (y0, y1) = (-0.5 * ly, 0.5 * ly);
    b.room([x0, y0], [x1, y1], h, g.u(0.3, 0.8), g);
    let r = g.u(1.0, 6.0);
    let span = g.u(40.0, 120.0).min((8.0 / r).to_degrees());
    // the arc's middle at (d, 0); convex: the centre beyond it, concave: on the sensor's side
    let d = g.u(3.0, 6.0);
    let convex = g.chance(0.5);
    let (c, mid) = if convex { ([d + r, 0.0], 180.0) } else { ([d - r, 0.0], 0.0) };
    let base = if g.chance(0.5) { 0.0 } else { g.u(0.05, 0.4) };
    let top = (base + g.u(1.2, 2.6)).min(h - 0.05);
    b.curved(c, r, mid - 0.5 * span, mid + 0.5 * span, base, top, g.u(0.005, 0.012));
    let wp = if g.chance(0.5) {
        vec![[d - g.u(5.0, 8.0).min(d - x0 - 0.5), g.u(-0.5, 0.5)], [d - g.u(1.0, 1.5), g.u(-0.3, 0.3)]]
    } else {
        // in front of the whole arc, from beyond one end to beyond the other
        let near = if convex { d } else { d - r * (1.0 - (0.5 * span).to_radians().cos()) };
        let x = (near - g.u(1.0, 2.0)).max(x0 + 0.5);
        let y = g.sign() * (r * (0.5 * span).to_radians().sin() + g.u(0.5, 1.5)).min(y1 - 0.5);
        vec![[x, y], [x, -y]]
    };
    // the arc as a polyline, to keep furniture off it
    let arc: Vec<[f64; 2]> = (0..=16)
        .map(|i| {
            let t = (mid - 0.5 * span + span * i as f64 / 16.0).to_radians();
            [c[0] + r * t.cos(), c[1] + r * t.sin()]
        })
        .collect();
    furnish(b, g, [x0 + 0.3, y0 + 0.3], [x1 - 0.3, y1 - 0.3], (5, 12), &[&wp, &arc], 0.6, h, true);
    wp
}
