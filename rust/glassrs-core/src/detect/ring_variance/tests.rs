//! Unit tests of the filter on analytic frames.

use super::*;

/// A wall at 3 m along x = 3 (one ring, elevation 0) with a glass pane for |y| < 1: through
/// the pane the beams return from a wall at x = 8 with range noise and low intensity.
fn wall_frame(noise: f64) -> (Frame, Vec<bool>) {
    wall_frame_dim(noise, 10.0)
}

fn wall_frame_dim(noise: f64, behind_intensity: f32) -> (Frame, Vec<bool>) {
    let cols = 400;
    let az: Vec<f32> = (0..cols).map(|c| -40.0 + 80.0 * c as f32 / cols as f32).collect();
    let mut range = vec![0f32; cols];
    let mut inten = vec![0f32; cols];
    let mut glass = vec![false; cols];
    let mut seed = 3u64;
    for c in 0..cols {
        let a = (az[c] as f64).to_radians();
        let y3 = 3.0 * a.tan();
        if y3.abs() < 1.0 {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            range[c] = (8.0 / a.cos() + noise * u) as f32;
            inten[c] = behind_intensity;
            glass[c] = true;
        } else {
            range[c] = (3.0 / a.cos()) as f32;
            inten[c] = 60.0;
        }
    }
    let mut f = Frame::from_ranges(range, az, vec![0.0]).unwrap();
    f.intensity = inten;
    (f, glass)
}

#[test]
fn finds_the_pane_and_moves_points_onto_it() {
    let (f, glass) = wall_frame(0.3);
    let cfg = Config { threshold_m: 0.05, ..Config::default() };
    let d = detect(&f, &cfg).unwrap();
    assert_eq!(d.edge, Edge::Truncate);
    assert_eq!(d.spans.len(), 1);
    for c in 0..f.columns {
        assert_eq!(d.detection.labels[c] == Label::BehindGlass as u8, glass[c], "column {c}");
        if glass[c] {
            let a = (f.azimuth_deg[c] as f64).to_radians();
            let truth = 3.0 / a.cos();
            assert!(
                (d.detection.range[c] as f64 - truth).abs() < 0.01,
                "{} vs {truth}",
                d.detection.range[c]
            );
            assert!(d.detection.glass_prob[c] > 0.5 && d.detection.reconstructed[c]);
        } else {
            assert!(d.detection.glass_prob[c] < 0.5 && d.detection.range[c] == d.detection.raw_range[c]);
        }
    }
}

#[test]
fn a_quiet_far_patch_is_not_glass() {
    // same geometry, no noise, the far wall 1.2× dimmer than the near one (an opening, not
    // the transmission loss of a pane): neither σ nor intensity evidence, the span is rejected
    let (f, _) = wall_frame_dim(0.0, 50.0);
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    assert!(d.detection.labels.iter().all(|&l| l == Label::Opaque as u8));
}

#[test]
fn a_quiet_dim_patch_is_glass_by_its_transmission_loss() {
    // no σ evidence, but 6× dimmer than the wall around it: accepted by the intensity ratio,
    // unless that rule is off
    let (f, glass) = wall_frame(0.0);
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    for c in 0..f.columns {
        assert_eq!(d.detection.labels[c] == Label::BehindGlass as u8, glass[c], "column {c}");
    }
    let off = Config { threshold_m: 0.05, transmission_ratio: 0.0, ..Config::default() };
    let d = detect(&f, &off).unwrap();
    assert!(d.detection.labels.iter().all(|&l| l == Label::Opaque as u8));
    assert!(detect(&f, &Config { transmission_ratio: 1.0, ..Config::default() }).is_err());
}

/// A room seen by rings at `elevations` from 0.9 m above the floor (z = −0.9 in the sensor
/// frame): a wall at x = 3 with a glass pane for |y| < 1 standing on the floor, a far wall at
/// x = 8 behind it and, with `object`, a box face at x = 5 for 0.2 < y < 0.5 behind the pane.
/// Through the pane the beams lose intensity and gain range noise. Returns the frame, which
/// returns went through the pane, and the true range to the pane (NaN elsewhere).
fn pane_room(elevations: &[f32], object: bool) -> (Frame, Vec<bool>, Vec<f64>) {
    let cols = 400;
    let az: Vec<f32> = (0..cols).map(|c| -40.0 + 80.0 * c as f32 / cols as f32).collect();
    let n = elevations.len() * cols;
    let (mut range, mut inten) = (vec![0f32; n], vec![0f32; n]);
    let (mut glass, mut pane_range) = (vec![false; n], vec![f64::NAN; n]);
    let mut seed = 11u64;
    for (r, &el) in elevations.iter().enumerate() {
        let (se, ce) = (el as f64).to_radians().sin_cos();
        for c in 0..cols {
            let (sa, ca) = (az[c] as f64).to_radians().sin_cos();
            let (dx, dy) = (ce * ca, ce * sa);
            // distance along the beam to the floor and to the plane x = `x`
            let floor = if se < 0.0 { -0.9 / se } else { f64::INFINITY };
            let plane = |x: f64| x / dx;
            let t3 = plane(3.0);
            let i = r * cols + c;
            let through = (t3 * dy).abs() < 1.0 && t3 < floor;
            let (t, lum) = if !through {
                (t3.min(floor), 60.0)
            } else {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                let t5 = plane(5.0);
                let behind = if object && (0.2..0.5).contains(&(t5 * dy)) { t5 } else { plane(8.0) };
                glass[i] = true;
                pane_range[i] = t3;
                (behind.min(floor) + 0.3 * u, 10.0)
            };
            range[i] = t as f32;
            inten[i] = lum;
        }
    }
    let mut f = Frame::from_ranges(range, az, elevations.to_vec()).unwrap();
    f.intensity = inten;
    (f, glass, pane_range)
}

fn check_pane(d: &Output, glass: &[bool], pane_range: &[f64], tol: f64) {
    for i in 0..glass.len() {
        let (r, c) = (i / d.detection.columns, i % d.detection.columns);
        assert_eq!(d.detection.labels[i] == Label::BehindGlass as u8, glass[i], "ring {r} column {c}");
        if glass[i] {
            let err = d.detection.range[i] as f64 - pane_range[i];
            assert!(err.abs() < tol, "ring {r} column {c}: {} vs {}", d.detection.range[i], pane_range[i]);
        }
    }
}

#[test]
fn an_object_seen_through_the_pane_stays_in_its_span() {
    // the box behind the pane makes a fall and a rise inside it: one span from edge to edge
    let (f, glass, pane_range) = pane_room(&[0.0], true);
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    assert_eq!(d.spans.len(), 1, "{:?}", d.spans);
    check_pane(&d, &glass, &pane_range, 0.01);
}

#[test]
fn a_jump_over_two_returns_starts_a_span() {
    // the return before the pane's first through-glass one lies half-way (a beam grazing
    // the edge): neither step alone is a jump, both together are
    let (mut f, glass) = wall_frame(0.3);
    let first = glass.iter().position(|&g| g).unwrap();
    let (near, far) = (f.range[first - 1], f.range[first]);
    f.range[first] = 0.5 * (near + far) - 0.1;
    f.compute_xyz();
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    assert_eq!(d.spans.len(), 1);
    assert!(glass
        .iter()
        .zip(&d.detection.labels)
        .skip(first + 1)
        .all(|(&g, &l)| g == (l == Label::BehindGlass as u8)));
}

#[test]
fn the_floor_just_behind_the_pane_is_through_glass() {
    // rings 2° apart from −15° to 5°: the lowest rings cross the pane close to its foot and
    // meet the floor a little behind it, without a range jump; the rings above show the pane
    let el: Vec<f32> = (0..11).map(|k| -15.0 + 2.0 * k as f32).collect();
    let (f, glass, pane_range) = pane_room(&el, false);
    let low = (0..f.columns).filter(|&c| glass[c]).count();
    assert!(low > 0, "ring 0 crosses the pane");
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    // (returns within the margin of the pane stay as they are: a few at the foot)
    let near = |i: usize| (f.range[i] as f64 - pane_range[i]) < 0.06;
    for i in (0..glass.len()).filter(|&i| glass[i] && !near(i)) {
        assert_eq!(
            d.detection.labels[i],
            Label::BehindGlass as u8,
            "ring {} column {}",
            i / f.columns,
            i % f.columns
        );
        assert!((d.detection.range[i] as f64 - pane_range[i]).abs() < 0.01);
    }
    assert!((0..glass.len()).all(|i| glass[i] || d.detection.labels[i] != Label::BehindGlass as u8));
    // those floor returns are found by the column rule alone
    let off = detect(&f, &Config { threshold_m: 0.05, column_margin_m: 1e9, ..Config::default() }).unwrap();
    let missed =
        (0..glass.len()).filter(|&i| glass[i] && off.detection.labels[i] != Label::BehindGlass as u8).count();
    assert!(missed > 20, "{missed}");
}

/// Rings 2° apart from −8° to 8°, azimuth 0°–50° in 0.1° steps: a wall whose face is the
/// plane x = 3 (0.1 m thick) with an opening for 0.5 < y < 2 and a pane set back in it at
/// x = 3.05; the beams through the pane return from a wall at x = 8 (dim, with range noise).
/// The opening's reveal (its side face y = 2, 3 ≤ x ≤ 3.1) shows beyond the span's far end:
/// bright in front of the pane, dimmed by the pane's transmittance behind it. Returns the
/// frame, which returns went through the pane to the far wall, and the true range to the pane.
fn recessed_pane(elevations: &[f32]) -> (Frame, Vec<bool>, Vec<f64>) {
    let cols = 500;
    let az: Vec<f32> = (0..cols).map(|c| 0.1 * c as f32).collect();
    let n = elevations.len() * cols;
    let (mut range, mut inten) = (vec![0f32; n], vec![0f32; n]);
    let (mut glass, mut pane_range) = (vec![false; n], vec![f64::NAN; n]);
    let mut seed = 5u64;
    for (r, &el) in elevations.iter().enumerate() {
        let ce = (el as f64).to_radians().cos();
        for c in 0..cols {
            let (sa, ca) = (az[c] as f64).to_radians().sin_cos();
            let i = r * cols + c;
            // horizontal distance to the hit, intensity
            let (rho, lum) = if !(0.5..2.0).contains(&(3.0 * sa / ca)) {
                (3.0 / ca, 40.0)
            } else if 2.0 * ca / sa <= 3.1 {
                // the reveal: in front of the pane or seen through it
                let x = 2.0 * ca / sa;
                (2.0 / sa, if x < 3.05 { 40.0 } else { 15.0 })
            } else {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                glass[i] = true;
                pane_range[i] = 3.05 / ca / ce;
                (8.0 / ca + 0.3 * u, 10.0)
            };
            range[i] = (rho / ce) as f32;
            inten[i] = lum;
        }
    }
    let mut f = Frame::from_ranges(range, az, elevations.to_vec()).unwrap();
    f.intensity = inten;
    (f, glass, pane_range)
}

#[test]
fn a_pane_set_back_in_its_opening_is_found_where_the_reveal_dims() {
    let el: Vec<f32> = (0..9).map(|k| -8.0 + 2.0 * k as f32).collect();
    let (f, glass, pane_range) = recessed_pane(&el);
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    assert!(glass.iter().filter(|&&g| g).count() > 1500);
    let mut worst = 0.0f64;
    for i in (0..glass.len()).filter(|&i| glass[i]) {
        let (r, c) = (i / f.columns, i % f.columns);
        assert_eq!(d.detection.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
        worst = worst.max((d.detection.range[i] as f64 - pane_range[i]).abs());
    }
    // the span's ends lie on the wall face (5 cm before the pane) and on the reveal behind
    // it: the line through them misses the pane by up to 5 cm; the reveal's dimming puts the
    // pane within half a reveal sample (≈ 6 mm) of its depth
    assert!(worst < 0.01, "{worst}");
    // without intensity there is no such cue: the correction stays on the line through the
    // span's ends, in front of the pane
    let off =
        detect(&f, &Config { threshold_m: 0.05, intensity: IntensityMode::Ignore, ..Config::default() })
            .unwrap();
    let short = (0..glass.len())
        .filter(|&i| glass[i] && off.detection.labels[i] == Label::BehindGlass as u8)
        .map(|i| pane_range[i] - off.detection.range[i] as f64)
        .fold(0.0f64, f64::max);
    assert!(short > 0.03, "{short}");
}

#[test]
fn the_reveal_behind_a_set_back_pane_is_seen_through_it() {
    let el: Vec<f32> = (0..9).map(|k| -8.0 + 2.0 * k as f32).collect();
    let (f, glass, _) = recessed_pane(&el);
    let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
    // the reveal (y = 2, 3 <= x <= 3.1): the beams to its part behind the pane (x > 3.05)
    // crossed the pane's plane x = 3.05, at the range 3.05 / (cos az cos el)
    let (mut behind, mut front) = (0, 0);
    for i in (0..glass.len()).filter(|&i| !glass[i]) {
        let (r, c) = (i / f.columns, i % f.columns);
        let (x, y) = (f.x[i] as f64, f.y[i] as f64);
        if (y - 2.0).abs() > 1e-3 || x > 3.1 + 1e-3 {
            // the wall face: not through the pane
            assert_ne!(d.detection.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
            continue;
        }
        if x > 3.05 {
            behind += 1;
            assert_eq!(d.detection.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
            let (az, el) = ((f.azimuth_deg[c] as f64).to_radians(), (el[r] as f64).to_radians());
            let pane = 3.05 / (az.cos() * el.cos());
            assert!(
                (d.detection.range[i] as f64 - pane).abs() < 0.01,
                "ring {r} column {c}: {}",
                d.detection.range[i]
            );
        } else {
            front += 1;
            assert_ne!(d.detection.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
        }
    }
    // a few columns of each ring on either side of the pane's depth
    assert!(behind >= 2 * el.len() && front >= 2 * el.len(), "{behind} {front}");
}

#[test]
fn frames_in_parallel_give_each_frame_its_own_result() {
    // in a pool with more threads than frames a frame's rings run in parallel too, and a
    // thread waiting inside one frame may take up another: each result is still its frame's
    let el: Vec<f32> = (0..16).map(|r| -15.0 + 2.0 * r as f32).collect();
    let frames = [
        pane_room(&el, false).0,
        pane_room(&el, true).0,
        recessed_pane(&el).0,
        wall_frame(0.3).0,
        pane_room(&el[..5], true).0,
    ];
    let cfg = Config { threshold_m: 0.05, ..Config::default() };
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
    // (most of them through a pane)
    let with_spans = frames.iter().filter(|f| !detect(f, &cfg).unwrap().spans.is_empty()).count();
    assert!(with_spans >= 3, "{with_spans}");
    for n in 1..=frames.len() {
        let refs: Vec<&Frame> = frames[..n].iter().collect();
        let many = pool.install(|| detect_many(&refs, &cfg)).unwrap();
        for (k, (f, m)) in refs.iter().zip(&many).enumerate() {
            let one = detect(f, &cfg).unwrap();
            assert_eq!(
                (&one.detection.labels, &one.detection.reconstructed, &one.spans),
                (&m.detection.labels, &m.detection.reconstructed, &m.spans)
            );
            for (a, b) in [
                (&one.detection.glass_prob, &m.detection.glass_prob),
                (&one.detection.range, &m.detection.range),
                (&one.detection.raw_range, &m.detection.raw_range),
                (&one.detection.x, &m.detection.x),
                (&one.detection.y, &m.detection.y),
                (&one.detection.z, &m.detection.z),
                (&one.sigma, &m.sigma),
            ] {
                assert_eq!(bits(a), bits(b), "{n} frames, frame {k}");
            }
        }
    }
}

/// Uniform values in [0, 1) from a seed (a 64-bit LCG).
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The surface test gives that of float64 where |Δz| and ½|Δρ| are far apart, within a few
/// float32 ulps, equal, or within 1e-5 of each other.
#[test]
fn flat_surface_test_is_that_of_float64() {
    let mut u = uniform(11);
    let cols = 4000;
    let mut frame = Frame::new(2, cols, 1).unwrap();
    let (mut rho, mut rho_up) = (vec![0f32; cols], vec![0f32; cols]);
    for c in 0..cols {
        let (p, dz) = ((0.5 + 20.0 * u()) as f32, (2.0 * u() - 1.0) as f32);
        let zi = (3.0 * u() - 1.5) as f32;
        frame.z[c] = zi;
        frame.range[c] = if c % 97 == 0 { f32::NAN } else { 1.0 };
        frame.range[cols + c] = 1.0;
        rho[c] = p;
        // ½|Δρ| against |Δz|: far apart, within a few float32 ulps, or equal
        let h = match c % 4 {
            0 => dz.abs() * (0.2 + 1.6 * u() as f32),
            1 => f32::from_bits(dz.abs().to_bits().wrapping_add((u() * 9.0) as u32).wrapping_sub(4)),
            2 => dz.abs(),
            _ => dz.abs() * (1.0 + 1e-5 * (2.0 * u() as f32 - 1.0)),
        };
        rho_up[c] = p + 2.0 * h * if u() < 0.5 { 1.0 } else { -1.0 };
        frame.z[cols + c] = zi + dz;
    }
    let mut up = vec![false; cols];
    flat_above(&frame, 0, &rho, &rho_up, &mut up);
    let (mut flat, mut ties) = (0, 0);
    for c in 0..cols {
        let dz = (frame.z[cols + c] as f64 - frame.z[c] as f64).abs();
        let h = 0.5 * (rho_up[c] as f64 - rho[c] as f64).abs();
        let want = frame.range[c].is_finite() && dz < h;
        assert_eq!(up[c], want, "column {c}: |dz| {dz:e}, h {h:e}");
        flat += usize::from(want);
        ties += usize::from(frame.range[c].is_finite() && (dz - h).abs() <= 1e-6 * h);
    }
    assert!(flat > 1000 && ties > 1000, "{flat} flat, {ties} near ties");
}

/// The definition of a full rotation, step by step: the steps wrapped with `rem_euclid`, their
/// sum, their median magnitude by sorting.
fn full_rotation_by_definition(az: &[f32], partial: bool) -> bool {
    if partial || az.len() < 8 {
        return false;
    }
    let steps: Vec<f64> = az
        .windows(2)
        .map(|w| {
            let d = (w[1] as f64 - w[0] as f64).rem_euclid(360.0);
            if d > 180.0 {
                d - 360.0
            } else {
                d
            }
        })
        .collect();
    let sweep: f64 = steps.iter().sum();
    let mut mags: Vec<f64> = steps.iter().map(|d| d.abs()).collect();
    mags.sort_by(|a, b| a.total_cmp(b));
    let step = mags[mags.len() / 2];
    sweep.abs() + step >= 360.0 - 1.5 * step
}

#[test]
fn full_rotation_is_its_definition() {
    let mut u = uniform(7);
    let (mut full, mut not) = (0, 0);
    for case in 0..600 {
        let cols = 8 + (u() * 1800.0) as usize;
        // a sweep of 300–420° (either direction), from any start, jittered; some azimuths
        // written outside [0°, 360°) or with a step of a whole turn added
        let sweep = (300.0 + 120.0 * u()) * if case % 5 == 0 { -1.0 } else { 1.0 };
        let (start, wide) = (360.0 * u(), case % 3 == 0);
        let az: Vec<f32> = (0..cols)
            .map(|c| {
                let a = start + sweep * c as f64 / cols as f64 + 0.02 * (u() - 0.5);
                let a = if wide && u() < 0.1 { a + 720.0 * (u() - 0.5).round() } else { a.rem_euclid(360.0) };
                a as f32
            })
            .collect();
        let mut frame = Frame::new(1, cols, 1).unwrap();
        frame.azimuth_deg = az.clone();
        frame.partial = case % 17 == 0;
        let want = full_rotation_by_definition(&az, frame.partial);
        assert_eq!(is_full_rotation(&frame), want, "case {case}: {cols} columns, sweep {sweep:.1}°");
        if want {
            full += 1;
        } else {
            not += 1;
        }
    }
    // (both outcomes are tested)
    assert!(full > 100 && not > 100, "{full} full, {not} not");
    // the median at the edge of the steps that fail: 8 steps, 4 (full) or 5 (not) of 10°,
    // the others of 60°
    for (small, want) in [(4, true), (5, false)] {
        let mut az = vec![0f32];
        for k in 0..8 {
            az.push(az[k] + if k < small { 10.0 } else { 60.0 });
        }
        let mut frame = Frame::new(1, 9, 1).unwrap();
        frame.azimuth_deg = az.iter().map(|a| a.rem_euclid(360.0)).collect();
        assert_eq!(full_rotation_by_definition(&frame.azimuth_deg, false), want);
        assert_eq!(is_full_rotation(&frame), want, "{small} steps of 10°");
    }
}

/// The events filter 2 finds along the columns (steady blocks passed over, returns mapped to
/// their index of the sequence) are those of testing every index of the sequence in full, on
/// linear and closed rings with missing returns (NaN, ±Inf) and range steps of every size;
/// and the sequence is the ring's returns, rotated, with every return at one index where
/// events are taken (but the first of a linear ring).
#[test]
fn scan_events_are_those_of_every_index_tested_in_full() {
    let mut next = uniform(11);
    let cfg = Config::default();
    let mut found = 0;
    for cols in [3, 5, 17, 40, 200, 1800] {
        for trial in 0..60 {
            let missing = [0.0, 0.02, 0.2, 0.6][trial % 4];
            let mut level = 1.0 + 9.0 * next();
            let range: Vec<f32> = (0..cols)
                .map(|_| {
                    let u = next();
                    if u < 0.08 {
                        // a step: below, near or far above the jump threshold
                        level =
                            (level + [0.1, 0.21, 0.3, 2.0, -0.25, -3.0][(u * 75.0) as usize % 6]).max(0.0);
                    }
                    let v = next();
                    if v < missing {
                        if v < 0.1 * missing {
                            f32::INFINITY
                        } else {
                            f32::NAN
                        }
                    } else {
                        (level + 0.01 * (next() - 0.5)) as f32
                    }
                })
                .collect();
            for edge in [Edge::Truncate, Edge::Wrap] {
                let valid: Vec<usize> = (0..cols).filter(|&c| range[c].is_finite()).collect();
                let nv = valid.len();
                let Some(scan) = Scan::new(&range, edge, &cfg) else {
                    let fall = (0..nv).any(|j| falls(&cfg, range[valid[(j + nv - 1) % nv]], range[valid[j]]));
                    assert!(nv < 3 || (edge == Edge::Wrap && !fall), "{cols} {trial} {edge:?}");
                    continue;
                };
                assert_eq!(scan.valid, valid);
                let seq = scan.seq();
                for (k, &c) in seq.iter().enumerate() {
                    assert_eq!(c, valid[(scan.rot + k) % nv], "{cols} {trial} {edge:?} k={k}");
                }
                let mut inside: Vec<usize> = seq[scan.first_event..=scan.last].to_vec();
                inside.sort_unstable();
                let skip = usize::from(edge == Edge::Truncate);
                assert_eq!(inside, valid[skip..], "{cols} {trial} {edge:?}");
                let want: Vec<(usize, Event)> = (scan.first_event..=scan.last)
                    .map(|k| (k, scan.event(&range, &cfg, k)))
                    .filter(|&(_, ev)| ev != Event::None)
                    .collect();
                assert_eq!(scan.events(&range, &cfg), want, "{cols} {trial} {edge:?}");
                found += want.len();
            }
        }
    }
    assert!(found > 5000, "{found} events");
}

#[test]
fn calibration_separates_the_groups() {
    let (f, glass) = wall_frame(0.3);
    let labels: Vec<u8> =
        glass.iter().map(|&g| if g { Label::BehindGlass as u8 } else { Label::Opaque as u8 }).collect();
    let c = calibrate(&[&f], &[&labels], &Config::default()).unwrap();
    assert!(c.sigma_glass_m > 0.05 && c.sigma_object_m < 0.03, "{c:?}");
    assert!((c.threshold_m - 0.5 * (c.sigma_glass_m + c.sigma_object_m)).abs() < 1e-12);
    assert!(calibrate(&[&f], &[&labels[..3]], &Config::default()).is_err());
}
