//! Tests of the depth repair: the fast paths against a plainly written reference of the
//! documented algorithm, edge shapes, and the kernels built for the CPU against the portable loops.

#![allow(clippy::needless_range_loop)]

use super::*;

fn run_f32(d: &[f32], m: &[u8], w: usize, h: usize, p: &RepairParams) -> Vec<f32> {
    let mut out = vec![0f32; d.len()];
    repair(d, m, w, h, p, &mut out).unwrap();
    out
}

#[test]
fn linear_ramp_is_exact_inside_a_mask() {
    // a plane z = 1 + 0.01·i + 0.02·j: both axis interpolations are exact, so is Eq. 4
    let (w, h) = (40, 30);
    let d: Vec<f32> = (0..w * h).map(|k| 1.0 + 0.01 * (k / w) as f32 + 0.02 * (k % w) as f32).collect();
    let mut m = vec![0u8; w * h];
    for i in 8..20 {
        for j in 5..33 {
            m[i * w + j] = 255;
        }
    }
    let out = run_f32(&d, &m, w, h, &RepairParams::default());
    for k in 0..w * h {
        assert!((out[k] - d[k]).abs() < 1e-5, "{k}: {} vs {}", out[k], d[k]);
    }
}

#[test]
fn eq4_weights_by_hand() {
    // one void pixel: up 1.0 at 1 px, down 3.0 at 3 px, left 2.0 at 2 px, right 4.0 at 2 px
    let (w, h) = (5, 5);
    let mut d = vec![0f32; 25];
    let mut m = vec![0u8; 25];
    // void column/row around (1, 2): rows 1..4 in column 2, columns 1..4 in row 1 (the rest valid)
    for k in 0..25 {
        d[k] = 9.0;
    }
    for &(i, j) in &[(1usize, 2usize), (2, 2), (3, 2), (1, 1), (1, 3)] {
        m[i * w + j] = 1;
    }
    d[2] = 1.0; // up of (1,2): (0,2), distance 1
    d[4 * w + 2] = 3.0; // down: (4,2), distance 3
    d[w] = 2.0; // left: (1,0), distance 2
    d[w + 4] = 4.0; // right: (1,4), distance 2
    let out = run_f32(&d, &m, w, h, &RepairParams::default());
    let (dw, ds, da, dd) = (1.0f32, 3.0f32, 2.0f32, 2.0f32);
    let (pw, ps, pa, pd) = (1.0f32, 3.0f32, 2.0f32, 4.0f32);
    let want = ((da + dd) * (dw * ps + ds * pw) / (dw + ds) + (dw + ds) * (dd * pa + da * pd) / (da + dd))
        / (dw + ds + da + dd);
    assert!((out[w + 2] - want).abs() < 1e-6, "{} vs {want}", out[w + 2]);
}

#[test]
fn small_holes_get_the_median_big_ones_stay() {
    let (w, h) = (20, 20);
    let mut d = vec![2000u16; w * h];
    d[5 * w + 5] = 0; // a 1-pixel hole
    for i in 10..18 {
        for j in 10..18 {
            d[i * w + j] = 0; // 64 px
        }
    }
    let p = RepairParams { median_max_hole_px: 10, ..Default::default() };
    let mut out = vec![0u16; w * h];
    let st = repair(&d, &[], w, h, &p, &mut out).unwrap();
    assert_eq!(out[5 * w + 5], 2000);
    assert_eq!(out[12 * w + 12], 0);
    assert_eq!(st.median_filled, 1);
    let p = RepairParams { median_max_hole_px: 64, ..Default::default() };
    let st = repair(&d, &[], w, h, &p, &mut out).unwrap();
    assert_eq!(st.median_filled, 65);
    assert!(out.iter().all(|&v| v == 2000));
}

#[test]
fn bad_shapes_are_errors() {
    let mut out = vec![0f32; 4];
    assert!(repair(&[1f32; 4], &[0; 3], 2, 2, &RepairParams::default(), &mut out).is_err());
    assert!(repair(&[1f32; 3], &[], 2, 2, &RepairParams::default(), &mut out).is_err());
    assert!(repair(&[1f32; 0], &[], 0, 2, &RepairParams::default(), &mut out[..0]).is_err());
}

#[test]
fn no_boundary_stays_a_hole() {
    let (w, h) = (6, 4);
    let d = vec![1.5f32; w * h];
    let m = vec![1u8; w * h];
    let out = run_f32(&d, &m, w, h, &RepairParams::default());
    assert!(out.iter().all(|&v| v == 0.0));
}

#[test]
fn sort8_sorts_every_0_1_input() {
    // the 0–1 principle: a comparator network that sorts all 2^8 binary inputs sorts all inputs
    for bits in 0u32..256 {
        let mut v: [f32; 8] = std::array::from_fn(|i| ((bits >> i) & 1) as f32);
        sort8(&mut v);
        let ones = bits.count_ones() as usize;
        let want: [f32; 8] = std::array::from_fn(|i| (i >= 8 - ones) as u8 as f32);
        assert_eq!(v, want, "{bits:08b}");
    }
}

/// A plain reference of the documented algorithm: flood-filled components, neighbour medians
/// by sorting, and the four boundaries found by walking from each void pixel.
fn reference(d: &[f32], m: &[u8], w: usize, h: usize, p: &RepairParams) -> Vec<f32> {
    let n = w * h;
    let (wi, hi) = (w as i64, h as i64);
    let inside = |i: i64, j: i64| i >= 0 && j >= 0 && i < hi && j < wi;
    let mg = p.mask_margin_px as i64;
    let valid = |x: f32| x.is_finite() && x > 0.0;
    let void: Vec<bool> = (0..n)
        .map(|k| {
            let (i, j) = ((k / w) as i64, (k % w) as i64);
            let glass = !m.is_empty()
                && (-mg..=mg).any(|a| {
                    (-mg..=mg).any(|b| inside(i + a, j + b) && m[((i + a) * wi + j + b) as usize] != 0)
                });
            glass && (p.replace_glass_depth || !valid(d[k]))
        })
        .collect();
    let mut v: Vec<f32> = (0..n).map(|k| if void[k] || !valid(d[k]) { 0.0 } else { d[k] }).collect();
    let nb = |k: usize| {
        let (i, j) = ((k / w) as i64, (k % w) as i64);
        let mut r = Vec::new();
        for a in -1..=1 {
            for b in -1..=1 {
                if (a, b) != (0, 0) && inside(i + a, j + b) {
                    r.push(((i + a) * wi + j + b) as usize);
                }
            }
        }
        r
    };
    if p.median_max_hole_px > 0 {
        let hole = |k: usize, v: &[f32]| v[k] == 0.0 && !void[k];
        let mut seen = vec![false; n];
        for k0 in 0..n {
            if seen[k0] || !hole(k0, &v) {
                continue;
            }
            let (mut comp, mut stack) = (vec![], vec![k0]);
            seen[k0] = true;
            while let Some(k) = stack.pop() {
                comp.push(k);
                for q in nb(k) {
                    if !seen[q] && hole(q, &v) {
                        seen[q] = true;
                        stack.push(q);
                    }
                }
            }
            if comp.len() > p.median_max_hole_px {
                continue;
            }
            loop {
                let before = v.clone();
                let mut any = false;
                for &k in &comp {
                    if before[k] > 0.0 {
                        continue;
                    }
                    let mut s: Vec<f32> = nb(k).into_iter().map(|q| before[q]).filter(|&x| x > 0.0).collect();
                    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
                    let c = s.len();
                    if c > 0 {
                        v[k] = if c % 2 == 1 { s[c / 2] } else { 0.5 * (s[c / 2 - 1] + s[c / 2]) };
                        any = true;
                    }
                }
                if !any {
                    break;
                }
            }
        }
    }
    let lim = if p.max_search_px == 0 { i64::MAX } else { p.max_search_px as i64 };
    let mut out = v.clone();
    for k in (0..n).filter(|&k| void[k]) {
        let (i, j) = ((k / w) as i64, (k % w) as i64);
        // (depth, distance) of the nearest valid depth along (a, b), distance 0 = none
        let side = |a: i64, b: i64| {
            let mut t = 1;
            while inside(i + a * t, j + b * t) && t <= lim {
                let x = v[((i + a * t) * wi + j + b * t) as usize];
                if x > 0.0 {
                    return (x, t as f32);
                }
                t += 1;
            }
            (0.0, 0.0)
        };
        let s = [side(-1, 0), side(1, 0), side(0, -1), side(0, 1)];
        out[k] = if p.idw_power > 0.0 {
            let ws: Vec<(f32, f32)> =
                s.iter().filter(|x| x.1 > 0.0).map(|&(x, t)| (x, t.powf(-p.idw_power))).collect();
            let den: f32 = ws.iter().map(|x| x.1).sum();
            if den > 0.0 {
                ws.iter().map(|x| x.0 * x.1).sum::<f32>() / den
            } else {
                0.0
            }
        } else {
            // each axis: the interpolation, or the one side (span 2·d)
            let axis = |(a, da): (f32, f32), (b, db): (f32, f32)| match (da > 0.0, db > 0.0) {
                (true, true) => Some(((db * a + da * b) / (da + db), da + db)),
                (true, false) => Some((a, 2.0 * da)),
                (false, true) => Some((b, 2.0 * db)),
                _ => None,
            };
            match (axis(s[0], s[1]), axis(s[2], s[3])) {
                (Some((pv, sv)), Some((ph, sh))) => (sh * pv + sv * ph) / (sh + sv),
                (Some((pv, _)), None) => pv,
                (None, Some((ph, _))) => ph,
                (None, None) => 0.0,
            }
        };
    }
    out
}

#[test]
fn matches_a_plain_reference_on_random_images() {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let params = [
        RepairParams::default(),
        RepairParams { mask_margin_px: 2, ..Default::default() },
        RepairParams { replace_glass_depth: false, max_search_px: 4, ..Default::default() },
        RepairParams { idw_power: 2.0, median_max_hole_px: 3, ..Default::default() },
        RepairParams { median_max_hole_px: 0, ..Default::default() },
    ];
    for case in 0..60 {
        let (w, h) = (5 + (rnd() % 40) as usize, 3 + (rnd() % 30) as usize);
        let holes = rnd() % 60;
        let d: Vec<f32> = (0..w * h)
            .map(|_| if rnd() % 100 < holes { 0.0 } else { 0.5 + (rnd() % 1000) as f32 / 100.0 })
            .collect();
        // a few rectangles of glass (none in some cases)
        let mut m = vec![0u8; if case % 7 == 3 { 0 } else { w * h }];
        if !m.is_empty() {
            for _ in 0..(rnd() % 4) {
                let (i0, j0) = ((rnd() % h as u64) as usize, (rnd() % w as u64) as usize);
                let (i1, j1) =
                    ((i0 + 1 + (rnd() % 9) as usize).min(h), (j0 + 1 + (rnd() % 15) as usize).min(w));
                for i in i0..i1 {
                    m[i * w + j0..i * w + j1].fill(255);
                }
            }
        }
        for p in &params {
            let got = run_f32(&d, &m, w, h, p);
            let want = reference(&d, &m, w, h, p);
            for k in 0..w * h {
                assert!(
                    (got[k] - want[k]).abs() <= 1e-5 * want[k].abs(),
                    "case {case} {p:?} pixel {k}: {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
}

/// A random generator for the tests below.
fn xorshift(mut x: u64) -> impl FnMut() -> u64 {
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    }
}

#[test]
fn uint16_from_depth_rounds_and_clamps() {
    // the plain definition: rounded half up, clamped to 0 … 65535, NaN 0, valid depths ≥ 1
    let plain = |v: f32| ((v + 0.5).clamp(0.0, 65535.0) as i32).max((v > 0.0) as i32) as u16;
    let check = |v: f32| assert_eq!(u16::from_depth(v), plain(v), "{v:e} ({:#x})", v.to_bits());
    for b in (0..=u32::MAX).step_by(65_521) {
        check(f32::from_bits(b));
    }
    for k in 0..140_000u32 {
        let v = k as f32 * 0.5;
        for x in [v, v.next_up(), v.next_down(), -v] {
            check(x);
        }
    }
    for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE, 65535.49, 65535.5, 1e-30] {
        check(x);
    }
}

#[test]
fn kernels_built_for_the_cpu_match_the_portable_loops() {
    let mut rnd = xorshift(0x5851_f42d_4c95_7f2d);
    for n in [0usize, 1, 15, 16, 17, 33, 640] {
        let mask: Vec<u8> = (0..n).map(|_| [0u8, 0, 1, 255][(rnd() % 4) as usize]).collect();
        let du: Vec<u16> = (0..n).map(|_| if rnd() % 3 < 1 { 0 } else { rnd() as u16 }).collect();
        let specials = [0.0, -1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE, 2.5];
        let df: Vec<f32> = (0..n).map(|_| specials[(rnd() % 7) as usize]).collect();
        for m in [&[][..], &mask[..]] {
            for replace in [false, true] {
                let run = |f: &dyn Fn(Row<'_, u16>)| {
                    let (mut o, mut h, mut v) = (vec![7u16; n], vec![9u8; n], vec![9u8; n]);
                    f(Row { depth: &du, mask: m, out: &mut o, hole: &mut h, void: &mut v });
                    (o, h, v)
                };
                assert_eq!(run(&|r| classify_row_u16(r, replace)), run(&|r| classify_row(r, replace)));
                let run = |f: &dyn Fn(Row<'_, f32>)| {
                    let (mut o, mut h, mut v) = (vec![7f32; n], vec![9u8; n], vec![9u8; n]);
                    f(Row { depth: &df, mask: m, out: &mut o, hole: &mut h, void: &mut v });
                    (o.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), h, v)
                };
                assert_eq!(run(&|r| classify_row_f32(r, replace)), run(&|r| classify_row(r, replace)));
            }
        }
        let v: Vec<f32> = (0..n)
            .map(|_| [0.0, 0.2, 0.5, 1.5, 65535.4, 65535.6, 1e9, -3.0, f32::NAN][(rnd() % 9) as usize])
            .collect();
        let (mut a, mut b) = (vec![0u16; n], vec![0u16; n]);
        from_depths_u16(&v, &mut a);
        from_depths(&v, &mut b);
        assert_eq!(a, b);
    }
}

#[test]
fn medians_side_by_side_match_one_at_a_time() {
    let mut rnd = xorshift(0x2545_f491_4f6c_dd1d);
    for n in [0usize, 1, 5, 8, 9, 31, 64, 77] {
        // few distinct values (ties), no depth (0) in every proportion, huge finite depths
        let v: [Vec<f32>; 8] = std::array::from_fn(|_| {
            (0..n)
                .map(|_| match rnd() % 8 {
                    0..=2 => 0.0,
                    3 => f32::MAX,
                    4 => 1.0 + (rnd() % 3) as f32,
                    _ => 0.25 + (rnd() % 1000) as f32 / 7.0,
                })
                .collect()
        });
        let (mut got, mut portable) = (vec![0f32; n], vec![0f32; n]);
        let found = medians(&v, &mut got);
        medians_body(&v, &mut portable);
        for p in 0..n {
            let want = median_of_valid(std::array::from_fn(|q| v[q][p]));
            assert_eq!(got[p].to_bits(), want.to_bits(), "n {n} pixel {p}");
            assert_eq!(portable[p].to_bits(), want.to_bits(), "n {n} pixel {p}");
        }
        assert_eq!(found, got.iter().filter(|&&m| m > 0.0).count());
    }
}

#[test]
fn matches_the_reference_on_edge_shapes() {
    let mut rnd = xorshift(0x853c_49e6_748f_ea9b);
    let params = [
        RepairParams::default(),
        RepairParams { median_max_hole_px: 1, ..Default::default() },
        RepairParams { median_max_hole_px: 1000, mask_margin_px: 1, ..Default::default() },
        RepairParams { replace_glass_depth: false, max_search_px: 3, ..Default::default() },
        RepairParams { idw_power: 1.0, ..Default::default() },
    ];
    let shapes =
        [(1usize, 1usize), (1, 9), (9, 1), (2, 2), (63, 5), (64, 4), (65, 6), (127, 3), (129, 7), (200, 9)];
    for (w, h) in shapes {
        // holes: none, some, most, all; masks: none, empty, a block, all
        for holes in [0u64, 15, 70, 100] {
            let d: Vec<f32> = (0..w * h)
                .map(|_| if rnd() % 100 < holes { 0.0 } else { 0.5 + (rnd() % 1000) as f32 / 100.0 })
                .collect();
            let block: Vec<u8> = (0..w * h)
                .map(|k| ((k % w) * 3 > w && (k / w) * 2 >= h && (k % w) * 3 < 2 * w) as u8)
                .collect();
            for m in [vec![], vec![0u8; w * h], block, vec![1u8; w * h]] {
                for p in &params {
                    let got = run_f32(&d, &m, w, h, p);
                    let want = reference(&d, &m, w, h, p);
                    for k in 0..w * h {
                        assert!(
                            (got[k] - want[k]).abs() <= 1e-5 * want[k].abs(),
                            "{w}×{h} holes {holes}% mask {} {p:?} pixel {k}: {} vs {}",
                            m.len(),
                            got[k],
                            want[k]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn matches_the_reference_on_wide_random_images() {
    // rows of several words, clusters of holes of every size around `median_max_hole_px`
    let mut rnd = xorshift(0xda94_2042_e4dd_58b5);
    for case in 0..12 {
        let (w, h) = (60 + (rnd() % 150) as usize, 4 + (rnd() % 20) as usize);
        let holes = 5 + rnd() % 40;
        let mut d: Vec<f32> = (0..w * h)
            .map(|_| if rnd() % 100 < holes { 0.0 } else { 0.5 + (rnd() % 1000) as f32 / 100.0 })
            .collect();
        for _ in 0..(rnd() % 4) {
            let (i0, j0) = ((rnd() % h as u64) as usize, (rnd() % w as u64) as usize);
            for i in i0..(i0 + 1 + (rnd() % 6) as usize).min(h) {
                for j in j0..(j0 + 1 + (rnd() % 12) as usize).min(w) {
                    d[i * w + j] = 0.0;
                }
            }
        }
        let mut m = vec![0u8; w * h];
        for _ in 0..(rnd() % 3) {
            let (i0, j0) = ((rnd() % h as u64) as usize, (rnd() % w as u64) as usize);
            for i in i0..(i0 + 1 + (rnd() % 9) as usize).min(h) {
                m[i * w + j0..(j0 + 1 + (rnd() % 70) as usize).min(w) + i * w].fill(1);
            }
        }
        for max in [0usize, 1, 2, 5, 20, 64] {
            let p = RepairParams { median_max_hole_px: max, ..Default::default() };
            let got = run_f32(&d, &m, w, h, &p);
            let want = reference(&d, &m, w, h, &p);
            for k in 0..w * h {
                assert!(
                    (got[k] - want[k]).abs() <= 1e-5 * want[k].abs(),
                    "case {case} {w}×{h} max {max} pixel {k}: {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
}
