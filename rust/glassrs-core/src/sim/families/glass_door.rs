//! Glass door(s) across a corridor: one leaf (0.9–1.0 m) or two (0.8–0.9 m each), framed or
//! frameless, with bar handles, kick plates, a door case and a wall above; the corridor goes on
//! 5–20 m behind the door. The sensor walks up to the door.

use super::parts::furnish;
use super::{Build, Draw, Glazing};
use crate::sim::scene::MaterialKind;

pub(super) fn build(b: &mut Build, g: &mut Draw) -> Vec<[f64; 2]> {
    let h = g.u(2.5, 3.0);
    let cw = g.u(1.8, 3.0);
    let d = g.u(6.0, 10.0); // the door line x = d
    let start = -1.0;
    let beyond = d + g.u(5.0, 20.0);
    let (yl, yr) = (-0.5 * cw, 0.5 * cw);
    b.floor([start - 0.5, yl - 0.5], [beyond + 0.5, yr + 0.5], g.u(0.15, 0.45));
    b.ceiling([start - 0.5, yl - 0.5], [beyond + 0.5, yr + 0.5], h, g.u(0.5, 0.85));
    let wr = g.u(0.3, 0.8);
    b.wall([start, yl], [beyond, yl], 0.0, h, 0.1, wr);
    b.wall([start, yr], [beyond, yr], 0.0, h, 0.1, wr);
    b.wall([start, yl], [start, yr], 0.0, h, 0.1, wr);
    b.wall([beyond, yl], [beyond, yr], 0.0, h, 0.1, g.u(0.2, 0.8));
    // the opening and its leaves
    let double = g.chance(0.5) && cw > 2.0;
    let leaf = if double { g.u(0.8, 0.9) } else { g.u(0.9, 1.0) };
    let case_w = g.u(0.05, 0.1);
    let open = if double { 2.0 * leaf + 0.008 } else { leaf };
    let free = cw - open - 2.0 * case_w;
    let yc = if free > 0.0 { g.u(-0.5 * free, 0.5 * free) } else { 0.0 };
    let (oa, ob) = (yc - 0.5 * open, yc + 0.5 * open);
    let dh = g.u(2.0, 2.3).min(h - 0.1);
    let part_refl = g.u(0.3, 0.8);
    b.wall([d, yl], [d, oa - case_w], 0.0, h, 0.12, part_refl);
    b.wall([d, ob + case_w], [d, yr], 0.0, h, 0.12, part_refl);
    b.wall([d, oa - case_w], [d, ob + case_w], dh + case_w, h, 0.12, part_refl);
    // door case: two posts and a head, metal or painted wood
    let (case_mat, case_refl) = if g.chance(0.5) {
        (MaterialKind::Metal, g.u(0.2, 0.6))
    } else {
        (MaterialKind::Opaque, g.u(0.2, 0.8))
    };
    let case_d = g.u(0.1, 0.16);
    b.boxed([d, oa - 0.5 * case_w, 0.5 * dh], [case_d, case_w, dh], 0.0, case_mat, case_refl);
    b.boxed([d, ob + 0.5 * case_w, 0.5 * dh], [case_d, case_w, dh], 0.0, case_mat, case_refl);
    b.boxed([d, yc, dh + 0.5 * case_w], [case_d, open + 2.0 * case_w, case_w], 0.0, case_mat, case_refl);
    let mut glazing = Glazing::single(g);
    if g.chance(0.5) {
        glazing = glazing.framed(g);
    }
    let leaves: Vec<(f64, f64)> =
        if double { vec![(oa, oa + leaf), (ob - leaf, ob)] } else { vec![(oa, ob)] };
    let kick = if g.chance(0.6) { Some(g.u(0.1, 0.3)) } else { None };
    let handle_len = g.u(0.3, 1.2);
    let handle_r = g.u(0.012, 0.02);
    for (i, &(a, e)) in leaves.iter().enumerate() {
        b.pane([d, a + 0.002], [d, e - 0.002], 0.01, dh - 0.005, &glazing);
        // bar handles on both faces near the leaf's meeting edge
        let hy = if double {
            if i == 0 {
                e - 0.08
            } else {
                a + 0.08
            }
        } else if g.chance(0.5) {
            e - 0.08
        } else {
            a + 0.08
        };
        let zc = g.u(0.9, 1.1);
        let (z0, z1) = ((zc - 0.5 * handle_len).max(0.1), (zc + 0.5 * handle_len).min(dh - 0.1));
        for off in [-0.06, 0.06] {
            b.cylinder([d + off, hy], handle_r, z0, z1, MaterialKind::Metal, g.u(0.2, 0.5));
        }
        if let Some(k) = kick {
            for off in [-0.012, 0.012] {
                b.boxed(
                    [d + off, 0.5 * (a + e), 0.01 + 0.5 * k],
                    [0.003, e - a - 0.02, k],
                    0.0,
                    MaterialKind::Metal,
                    g.u(0.2, 0.6),
                );
            }
        }
    }
    // the walk up to the door
    let lim = (0.5 * cw - 0.5).max(0.0);
    let wp = vec![
        [d - g.u(5.0, 9.0).min(d - 0.5 - start), g.u(-lim, lim)],
        [d - g.u(0.8, 1.5), yc.clamp(-lim, lim)],
    ];
    // the corridor behind the door: a few objects
    furnish(b, g, [d + 1.0, yl + 0.1], [beyond - 0.2, yr - 0.1], (1, 4), &[&wp], 0.6, h, false);
    wp
}
