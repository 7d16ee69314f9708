//! Curtain wall: a façade of panes 0.8–1.6 m wide between aluminium mullions (5–15 cm) and
//! transoms, seen from 1–12 m inside a lobby; a street or courtyard with objects beyond it.

use super::parts::{furnish, glazed_wall, GlazedWall};
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.6, 4.0);
    let w = g.u(6.0, 14.0);
    let side = g.u(0.5, 3.0);
    let depth = 14.0;
    let (y0, y1) = (-0.5 * w, 0.5 * w);
    let wall_refl = g.u(0.3, 0.8);
    // lobby: floor, ceiling, walls; the façade line is x = 0
    b.floor([-depth - 0.5, y0 - side - 0.5], [0.1, y1 + side + 0.5], g.u(0.15, 0.45));
    b.ceiling([-depth - 0.5, y0 - side - 0.5], [0.1, y1 + side + 0.5], h, g.u(0.5, 0.85));
    b.wall([-depth, y0 - side], [-depth, y1 + side], 0.0, h, 0.1, wall_refl);
    b.wall([-depth, y0 - side], [0.0, y0 - side], 0.0, h, 0.1, wall_refl);
    b.wall([-depth, y1 + side], [0.0, y1 + side], 0.0, h, 0.1, wall_refl);
    // opaque façade on both sides of the glazing
    let fr = g.u(0.3, 0.8);
    b.wall([0.0, y0 - side], [0.0, y0], 0.0, h, 0.2, fr);
    b.wall([0.0, y1], [0.0, y1 + side], 0.0, h, 0.2, fr);
    // spandrel under a raised sill
    let sill = if g.chance(0.5) { g.u(0.1, 0.6) } else { 0.0 };
    if sill > 0.0 {
        b.wall([0.0, y0], [0.0, y1], 0.0, sill, 0.2, fr);
    }
    let mut style = {
        let gl = Glazing::any(g, 0.5);
        GlazedWall::mullioned(g, (0.8, 1.6), gl)
    };
    if h > 2.9 {
        style.transoms.push((g.u(2.1, 2.8), g.u(0.05, 0.12)));
    }
    if g.chance(0.3) {
        style.transoms.push((g.u(0.9, 1.3), g.u(0.05, 0.12)));
    }
    glazed_wall(b, g, [0.0, y0], [0.0, y1], sill, h, &style);
    // outside: ground, a far building, street objects
    let far = g.u(8.0, 30.0);
    let wide = g.u(2.0, 10.0);
    b.floor([0.1, y0 - wide - 1.0], [far + 1.0, y1 + wide + 1.0], g.u(0.1, 0.4));
    b.wall([far, y0 - wide], [far, y1 + wide], 0.0, g.u(3.0, 12.0), 0.3, g.u(0.2, 0.7));
    if g.chance(0.5) {
        b.wall([0.0, y0 - wide], [far, y0 - wide], 0.0, g.u(3.0, 8.0), 0.3, g.u(0.2, 0.7));
        b.wall([0.0, y1 + wide], [far, y1 + wide], 0.0, g.u(3.0, 8.0), 0.3, g.u(0.2, 0.7));
    }
    for _ in 0..g.int(2, 8) {
        let c = [g.u(2.0, far - 1.0), g.u(y0 - wide + 0.5, y1 + wide - 0.5)];
        if g.chance(0.5) {
            b.block(c, [g.u(1.5, 4.5), g.u(0.6, 1.9), g.u(0.5, 1.6)], g.u(0.0, 180.0), g.u(0.05, 0.8));
        } else {
            b.cylinder(c, g.u(0.05, 0.5), 0.0, g.u(1.0, 5.0), MaterialKind::Opaque, g.u(0.1, 0.5));
        }
    }
    // the walk: towards the façade, diagonally past it, or along it
    let yr = 0.5 * w - 1.0;
    let wp = match g.int(0, 3) {
        0 | 1 => vec![[-g.u(6.0, 12.0), g.u(-yr, yr)], [-g.u(1.0, 1.8), g.u(-yr, yr)]],
        2 => {
            let s = g.sign();
            vec![[-g.u(6.0, 12.0), -s * yr], [-g.u(1.0, 2.0), s * yr]]
        }
        _ => vec![[-g.u(2.0, 4.0), -yr], [-g.u(1.0, 4.0), yr], [-g.u(5.0, 9.0), g.u(-yr, yr)]],
    };
    furnish(b, g, [-depth + 0.3, y0 - side + 0.3], [-0.8, y1 + side - 0.3], (2, 8), &[&wp], 0.6, h, true);
    wp
}
