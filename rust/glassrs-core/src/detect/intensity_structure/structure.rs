//! Algorithm 2 of Ye et al. 2023: the four local-structure features of a candidate's sub-cloud
//! projected on its plane G, and their requirements.
//!
//! 1. Sector histogram: the fullest sector on each side of the y′ axis lies along x′ (a spinning
//!    LiDAR samples densely along its rings, so a patch of glass met head-on is an ellipse with
//!    its long axis along x′; a pillar or a frame bar is a vertical stripe).
//! 2. Dispersion: the variance of the projected distances to the candidate lies within bounds.
//! 3. Pitch angles λ1 / λ2: the angles between the beams to the sub-cloud's highest / lowest
//!    points (along y′) and the normal, within bounds.
//! 4. Scale: the sub-cloud holds enough points.

use super::candidates::Peak;
use super::config::Config;
use crate::geometry::sector::{histogram, sectors_from_axis, side_peaks};

/// The features of one sub-cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Features {
    /// Fullest sector on the right (x′ > 0) and on the left, `usize::MAX` when a side is empty.
    pub right_peak: usize,
    pub left_peak: usize,
    /// Their distance from the x′ axis, in sectors (0: the sector touches the axis).
    pub right_off: f64,
    pub left_off: f64,
    /// Variance of the projected distances, m².
    pub dispersion_m2: f64,
    /// Elevation λ1 and depression λ2 (absolute), degrees.
    pub lambda1_deg: f64,
    pub lambda2_deg: f64,
    /// Points in the sub-cloud.
    pub points: usize,
    /// Returns in its bright part (the specular disc) and the ratio σx′ / σy′ of their spreads
    /// (∞ when they lie on one ring).
    pub bright_points: usize,
    pub aspect: f64,
    /// See [`Peak::rim_share`].
    pub rim_share: f64,
}

impl Features {
    /// Features not computed (a candidate that failed DivThreshold): NaN, no points.
    pub fn unknown() -> Features {
        Features {
            right_peak: usize::MAX,
            left_peak: usize::MAX,
            right_off: f64::NAN,
            left_off: f64::NAN,
            dispersion_m2: f64::NAN,
            lambda1_deg: f64::NAN,
            lambda2_deg: f64::NAN,
            points: 0,
            bright_points: 0,
            aspect: f64::NAN,
            rim_share: f64::NAN,
        }
    }
}

/// The features of `peak`'s sub-cloud (coordinates in its candidate frame).
pub fn features(peak: &Peak, intensity: &[f32], cfg: &Config, hist: &mut Vec<u32>) -> Features {
    let local = &peak.local;
    let level = (cfg.bright_level * cfg.intensity_threshold) as f32;
    let (mut nb, mut bx, mut by, mut bxx, mut byy) = (0usize, 0.0, 0.0, 0.0, 0.0);
    for (k, l) in local.iter().enumerate() {
        if l[2].abs() <= cfg.plane_tolerance_m && intensity[peak.subcloud[k] as usize] >= level {
            nb += 1;
            bx += l[0];
            by += l[1];
            bxx += l[0] * l[0];
            byy += l[1] * l[1];
        }
    }
    let aspect = if nb > 1 {
        let m = nb as f64;
        let vx = (bxx / m - (bx / m).powi(2)).max(0.0);
        let vy = (byy / m - (by / m).powi(2)).max(0.0);
        if vy > 0.0 {
            (vx / vy).sqrt()
        } else {
            f64::INFINITY
        }
    } else {
        0.0
    };
    histogram(local.iter().map(|l| (l[0], l[1])), cfg.sectors, hist);
    let (r, l) = side_peaks(hist);
    let off =
        |k: Option<usize>, axis: f64| k.map_or(f64::INFINITY, |k| sectors_from_axis(k, cfg.sectors, axis));
    let n = local.len();
    let (mut s1, mut s2) = (0.0, 0.0);
    let (mut top, mut bot) = (0usize, 0usize);
    for (k, p) in local.iter().enumerate() {
        let d = p[0].hypot(p[1]);
        s1 += d;
        s2 += d * d;
        if p[1] > local[top][1] {
            top = k;
        }
        if p[1] < local[bot][1] {
            bot = k;
        }
    }
    let dispersion = if n > 1 {
        let m = s1 / n as f64;
        (s2 / n as f64 - m * m).max(0.0)
    } else {
        0.0
    };
    // pitch: the sensor sits at z′ = |p| on the normal through the candidate
    let depth = peak.cand.range;
    let pitch = |k: usize| {
        if n == 0 {
            return 0.0;
        }
        let p = local[k];
        p[1].abs().atan2((depth - p[2]).max(1e-6)).to_degrees()
    };
    Features {
        right_peak: r.unwrap_or(usize::MAX),
        left_peak: l.unwrap_or(usize::MAX),
        right_off: off(r, 0.0),
        left_off: off(l, 180.0),
        dispersion_m2: dispersion,
        lambda1_deg: if n > 0 && local[top][1] > 0.0 { pitch(top) } else { 0.0 },
        lambda2_deg: if n > 0 && local[bot][1] < 0.0 { pitch(bot) } else { 0.0 },
        points: n,
        bright_points: nb,
        aspect,
        rim_share: peak.rim_share,
    }
}

/// Whether every feature meets its requirement.
pub fn passes(f: &Features, cfg: &Config) -> bool {
    f.right_off <= cfg.max_peak_sectors
        && f.left_off <= cfg.max_peak_sectors
        && (cfg.min_dispersion_m2..=cfg.max_dispersion_m2).contains(&f.dispersion_m2)
        && (cfg.min_pitch_deg..=cfg.max_pitch_deg).contains(&f.lambda1_deg)
        && (cfg.min_pitch_deg..=cfg.max_pitch_deg).contains(&f.lambda2_deg)
        && f.points >= cfg.min_points
        && f.bright_points >= cfg.min_bright_points
        && f.aspect >= cfg.min_aspect
        && f.rim_share <= cfg.max_rim_share
}

#[cfg(test)]
mod tests {
    use super::super::candidates::Candidate;
    use super::*;
    use crate::geometry::plane::PlaneFrame;
    use nalgebra::Vector3;

    fn peak(local: Vec<[f64; 3]>) -> Peak {
        let p = Vector3::new(1.5, 0.0, 0.0);
        Peak {
            cand: Candidate { ring: 0, column: 0, index: 0, p, intensity: 200.0, range: 1.5 },
            frame: PlaneFrame::along_beam(p).unwrap(),
            divergence: 100.0,
            subcloud: (0..local.len() as u32).collect(),
            rim_share: 0.0,
            local,
        }
    }

    #[test]
    fn glass_patch_passes_and_pillar_stripe_fails() {
        let cfg = Config::default();
        // rings 2° apart at 1.5 m (5.2 cm), columns 0.2° (5.2 mm), a disc of radius 0.18 m
        let mut glass = Vec::new();
        for r in -3i32..=3 {
            for c in -40i32..=40 {
                let (x, y) = (c as f64 * 0.0052, r as f64 * 0.052);
                if x.hypot(y) <= 0.18 {
                    glass.push([x, y, 0.0]);
                }
            }
        }
        let mut h = Vec::new();
        let bright = vec![200.0f32; 4096];
        let f = features(&peak(glass.clone()), &bright, &cfg, &mut h);
        assert!(f.bright_points == glass.len() && f.aspect > 0.8 && f.aspect < 1.25, "{f:?}");
        assert!(passes(&f, &cfg), "{f:?}");
        // λ1 = atan(3 · 0.052 / 1.5)
        assert!((f.lambda1_deg - (0.156f64 / 1.5).atan().to_degrees()).abs() < 1e-9);
        assert!((f.lambda2_deg - f.lambda1_deg).abs() < 1e-9);
        // dispersion against a direct computation
        let d: Vec<f64> = glass.iter().map(|p| p[0].hypot(p[1])).collect();
        let m = d.iter().sum::<f64>() / d.len() as f64;
        let v = d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / d.len() as f64;
        assert!((f.dispersion_m2 - v).abs() < 1e-12);
        // a pillar 10 cm wide: a vertical stripe
        let mut pillar = Vec::new();
        for r in -5i32..=5 {
            for c in -9i32..=9 {
                pillar.push([c as f64 * 0.0052, r as f64 * 0.052, 0.0]);
            }
        }
        let f = features(&peak(pillar), &bright, &cfg, &mut h);
        assert!(f.right_off > 3.0 && f.left_off > 3.0, "{f:?}");
        assert!(f.aspect < 0.2, "{f:?}");
        assert!(!passes(&f, &cfg));
        // too few points
        let f = features(&peak(glass[..5].to_vec()), &bright, &cfg, &mut h);
        assert!(!passes(&f, &cfg));
    }
}
