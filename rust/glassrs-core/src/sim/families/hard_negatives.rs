//! Hard negatives, no glass: a corridor and a room with open doorways (empty door cases, some
//! metal), dark (3–10 %) and white (85–95 %) walls, metal pillars and empty metal frames, shelves
//! with gaps, and people-sized clutter — everything that makes range jump or intensity peak the
//! way glass does. The false-alarm family.

use super::parts::furnish;
use super::{Build, Draw};
use crate::sim::scene::MaterialKind;

fn wall_refl(g: &mut Draw) -> f64 {
    match g.int(0, 2) {
        0 => g.u(0.03, 0.1),
        1 => g.u(0.85, 0.95),
        _ => g.u(0.3, 0.7),
    }
}

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.5, 3.5);
    let len = g.u(14.0, 24.0);
    let cw = g.u(2.0, 3.5);
    let room = g.u(4.0, 8.0);
    let (yl, yr) = (-0.5 * cw, 0.5 * cw);
    b.floor([-1.5, yl - room - 0.5], [len + 1.5, yr + 0.5], g.u(0.1, 0.5));
    b.ceiling([-1.5, yl - room - 0.5], [len + 1.5, yr + 0.5], h, g.u(0.5, 0.9));
    b.wall([-1.0, yl - room], [-1.0, yr], 0.0, h, 0.1, wall_refl(g));
    b.wall([len + 1.0, yl - room], [len + 1.0, yr], 0.0, h, 0.1, wall_refl(g));
    b.wall([-1.0, yl - room], [len + 1.0, yl - room], 0.0, h, 0.1, wall_refl(g));
    // the far wall of the corridor in stretches of different reflectivity
    let mut x = -1.0;
    while x < len + 1.0 {
        let w = g.u(1.0, 4.0).min(len + 1.0 - x);
        b.wall([x, yr], [x + w, yr], 0.0, h, 0.1, wall_refl(g));
        x += w;
    }
    // the near wall (between corridor and room) with open doorways in door cases
    let mut x = -1.0;
    let case_mat = if g.chance(0.5) { MaterialKind::Metal } else { MaterialKind::Opaque };
    while x < len + 1.0 {
        let w = g.u(1.5, 4.0).min(len + 1.0 - x);
        let r = wall_refl(g);
        b.wall([x, yl], [x + w, yl], 0.0, h, 0.12, r);
        x += w;
        if x < len - 1.0 {
            let dw = g.u(0.8, 1.6);
            let dh = g.u(2.0, 2.3).min(h - 0.1);
            b.wall([x, yl], [x + dw, yl], dh, h, 0.12, r);
            let cr = g.u(0.2, 0.6);
            for q in [x + 0.03, x + dw - 0.03] {
                b.boxed([q, yl, 0.5 * dh], [0.06, 0.16, dh], 0.0, case_mat, cr);
            }
            b.boxed([x + 0.5 * dw, yl, dh - 0.03], [dw, 0.16, 0.06], 0.0, case_mat, cr);
            x += dw;
        }
    }
    let lat = (0.5 * cw - 0.6).max(0.0);
    let wp = vec![[0.0, g.u(-lat, lat)], [len * g.u(0.6, 0.95), g.u(-lat, lat)]];
    // in the corridor: metal pillars, an empty metal frame, a shelf against the far wall
    for _ in 0..g.int(1, 3) {
        let c = [g.u(1.0, len - 1.0), if g.chance(0.5) { yr - 0.3 } else { yl + 0.3 }];
        b.cylinder(c, g.u(0.05, 0.2), 0.0, h, MaterialKind::Metal, g.u(0.2, 0.6));
    }
    let fx = g.u(2.0, len - 2.0);
    let fw = g.u(0.8, 2.0);
    let fh = g.u(1.8, 2.3);
    let bar = g.u(0.03, 0.08);
    let fy = yr - 0.15;
    for q in [fx, fx + fw] {
        b.boxed([q, fy, 0.5 * fh], [bar, bar, fh], 0.0, MaterialKind::Metal, g.u(0.2, 0.6));
    }
    b.boxed([fx + 0.5 * fw, fy, fh - 0.5 * bar], [fw, bar, bar], 0.0, MaterialKind::Metal, g.u(0.2, 0.6));
    let sx = g.u(1.0, len - 3.0);
    let sw = g.u(1.0, 2.5);
    let sd = 0.35f64.min(0.5 * cw - 0.7).max(0.2);
    let sh = g.u(1.5, 2.2);
    let sy = yr - 0.06 - 0.5 * sd;
    b.boxed([sx, sy, 0.5 * sh], [0.02, sd, sh], 0.0, MaterialKind::Opaque, 0.5);
    b.boxed([sx + sw, sy, 0.5 * sh], [0.02, sd, sh], 0.0, MaterialKind::Opaque, 0.5);
    let boards = g.int(3, 6);
    for k in 0..boards {
        let z = 0.1 + (sh - 0.1) * k as f64 / (boards - 1) as f64;
        b.boxed([sx + 0.5 * sw, sy, z], [sw, sd, 0.02], 0.0, MaterialKind::Opaque, g.u(0.2, 0.7));
        // things on the shelf, with gaps between them
        let mut t = sx + 0.05;
        while t < sx + sw - 0.15 && z < sh - 0.2 {
            let w = g.u(0.05, 0.4);
            if g.chance(0.6) && t + w < sx + sw - 0.02 {
                let hh = g.u(0.1, 0.3);
                b.boxed(
                    [t + 0.5 * w, sy + g.u(-0.05, 0.05), z + 0.01 + 0.5 * hh],
                    [w, sd * 0.7, hh],
                    0.0,
                    MaterialKind::Opaque,
                    g.u(0.05, 0.9),
                );
            }
            t += w + g.u(0.02, 0.3);
        }
    }
    // people and clutter in the corridor, clear of the walk
    for _ in 0..g.int(0, 3) {
        let c = [g.u(1.0, len - 1.0), g.u(yl + 0.3, yr - 0.3)];
        if super::parts::dist_to_path(c, &wp) > 0.8 {
            b.cylinder(c, g.u(0.15, 0.25), 0.0, g.u(1.5, 1.9), MaterialKind::Opaque, g.u(0.05, 0.6));
        }
    }
    // the room: clutter, pillars, dark and white furniture
    furnish(b, g, [-0.7, yl - room + 0.2], [len + 0.7, yl - 0.3], (6, 14), &[&wp], 0.3, h, true);
    wp
}
