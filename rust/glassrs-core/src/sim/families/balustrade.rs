//! Glass balustrade / parapet: panes 0.9–1.1 m high (1–2 m wide, on a kerb or clamped with
//! posts, maybe a handrail) along the edge of a gallery over a void 3–8 m deep; the sensor walks
//! along it or up to it, 0.5–3 m away.

use super::parts::furnish;
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let len = g.u(10.0, 20.0);
    let (x0, x1) = (-0.5 * len, 0.5 * len);
    let gallery = g.u(3.0, 6.0);
    let drop = g.u(3.0, 8.0);
    let void = g.u(8.0, 25.0);
    let h = g.u(2.6, 3.5);
    // the gallery (y < 0) with its back wall and ceiling; the edge at y = 0
    b.floor([x0 - 0.5, -gallery - 0.5], [x1 + 0.5, 0.0], g.u(0.15, 0.45));
    b.ceiling([x0 - 0.5, -gallery - 0.5], [x1 + 0.5, -0.5], h, g.u(0.5, 0.85));
    b.wall([x0, -gallery], [x1, -gallery], 0.0, h, 0.1, g.u(0.3, 0.8));
    // the void: a lower floor, the far side of the atrium
    b.slab([x0 - 5.0, 0.0], [x1 + 5.0, void + 1.0], -drop - 0.1, -drop, g.u(0.15, 0.45));
    b.boxed([0.0, void, -drop + 6.0], [len + 10.0, 0.3, 12.0], 0.0, MaterialKind::Opaque, g.u(0.2, 0.8));
    b.slab([x0 - 0.5, -0.01], [x1 + 0.5, 0.0], -0.4, 0.0, 0.4); // the slab edge
    let kerb = if g.chance(0.5) { g.u(0.05, 0.15) } else { 0.0 };
    if kerb > 0.0 {
        b.boxed([0.0, 0.0, 0.5 * kerb], [len, 0.12, kerb], 0.0, MaterialKind::Opaque, g.u(0.2, 0.7));
    }
    let height = g.u(0.9, 1.1);
    let glazing = Glazing::single(g);
    let posts = g.chance(0.5);
    let w = g.u(1.0, 2.0);
    let n = ((len / w).round() as usize).max(1);
    let w = len / n as f64;
    for i in 0..n {
        let a = x0 + i as f64 * w;
        b.pane([a + 0.01, 0.0], [a + w - 0.01, 0.0], kerb, kerb + height, &glazing);
        if posts {
            b.cylinder([a, 0.0], g.u(0.02, 0.03), 0.0, kerb + height + 0.05, MaterialKind::Metal, 0.35);
        }
    }
    if g.chance(0.6) {
        b.boxed([0.0, 0.0, kerb + height + 0.03], [len, 0.05, 0.05], 0.0, MaterialKind::Metal, g.u(0.2, 0.5));
    }
    let wp = if g.chance(0.5) {
        let far = 3.0f64.min(gallery - 0.6);
        let d = g.u(0.5, far);
        vec![[x0 + 1.0, -d], [x1 - 1.0, -g.u(0.5, far)]]
    } else {
        let x = g.u(x0 + 2.0, x1 - 2.0);
        vec![[x, -(gallery - 0.5).min(g.u(3.0, 5.0))], [x + g.u(-1.0, 1.0), -g.u(0.5, 0.8)]]
    };
    furnish(b, g, [x0 + 0.3, -gallery + 0.2], [x1 - 0.3, -0.6], (0, 4), &[&wp], 0.5, h, false);
    wp
}
