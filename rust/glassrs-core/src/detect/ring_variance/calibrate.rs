//! Threshold calibration from labelled frames (Eq. 1–3).

use super::*;

/// Threshold calibration (Eq. 1–3).
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Typical rolling σ of through-glass points (PCoG, [`Label::BehindGlass`]), m.
    pub sigma_glass_m: f64,
    /// Typical rolling σ of direct hits (PCoO, [`Label::Opaque`] and [`Label::Glass`]), m.
    pub sigma_object_m: f64,
    /// Trh = (σ_PCoG + σ_PCoO) / 2, m.
    pub threshold_m: f64,
    /// PCoG points used.
    pub glass_points: usize,
    /// PCoO points used.
    pub object_points: usize,
}

/// Calibrate the σ threshold from labelled frames: the rolling σ (the filter's window, edges as
/// the filter resolves them) of every labelled return is computed; each group's σ is the median
/// over its points (robust against the few windows that straddle depth edges); the threshold is
/// their mean (Eq. 3). `labels` holds one `rings × columns` label array per frame.
pub fn calibrate(frames: &[&Frame], labels: &[&[u8]], cfg: &Config) -> Result<Calibration> {
    if frames.len() != labels.len() {
        return Err(Error::input(
            "labels",
            format!("{} label arrays (one per frame)", frames.len()),
            labels.len(),
        ));
    }
    let mut g: Vec<f64> = Vec::new();
    let mut o: Vec<f64> = Vec::new();
    for (i, (f, l)) in frames.iter().zip(labels).enumerate() {
        f.validate()?;
        if l.len() != f.layer_len() {
            return Err(Error::input(
                &format!("labels[{i}]"),
                format!("{}×{} values", f.rings, f.columns),
                l.len(),
            ));
        }
        let edge = edge_for(f, cfg.edge, cfg.before + 1 + cfg.after);
        let sigma = stats::rolling_std(&f.range[..f.layer_len()], f.rings, f.columns, &cfg.window(edge))?;
        for (s, &lab) in sigma.iter().zip(l.iter()) {
            if !s.is_finite() {
                continue;
            }
            if lab == Label::BehindGlass as u8 {
                g.push(*s);
            } else if lab == Label::Opaque as u8 || lab == Label::Glass as u8 {
                o.push(*s);
            }
        }
    }
    if g.is_empty() || o.is_empty() {
        return Err(Error::input(
            "labels",
            "through-glass (BEHIND_GLASS) and direct-hit (OPAQUE/GLASS) returns",
            format!("{} and {}", g.len(), o.len()),
        ));
    }
    let med = |v: &mut Vec<f64>| -> f64 {
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
    };
    let (sg, so) = (med(&mut g), med(&mut o));
    Ok(Calibration {
        sigma_glass_m: sg,
        sigma_object_m: so,
        threshold_m: 0.5 * (sg + so),
        glass_points: g.len(),
        object_points: o.len(),
    })
}
