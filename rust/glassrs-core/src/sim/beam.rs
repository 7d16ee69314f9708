//! One laser pulse through a scene: the surfaces it meets, the echoes they send back, and what
//! the receiver makes of them. Shared by the spinning LiDAR and the 2-D scanner.

use super::fastmath::{exp, round};
use super::physics::{GlassPhysics, SensorModel};
use super::raycast::{Candidates, Hit, Tracer};
use super::rng::BeamRng;
use super::scene::MaterialKind;
use crate::labels::Label;

/// Most surfaces one pulse is followed through (panes + the final opaque surface).
const MAX_SURFACES: usize = 12;
/// Most echoes kept per pulse.
const MAX_ECHOES: usize = 8;

/// One echo as reported by the receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    /// Measured range, m (noise, glass bias and quantisation included).
    pub range: f64,
    /// Reported intensity on the sensor's scale.
    pub intensity: f64,
    /// Received amplitude (relative, speckle included).
    pub amplitude: f64,
    pub label: Label,
    /// Pane the echo comes from (GLASS), or −1.
    pub pane_id: i16,
}

/// What one pulse produced, with its ground truth.
#[derive(Debug, Clone, Copy)]
pub struct BeamResult {
    /// Strongest echo.
    pub strongest: Option<Echo>,
    /// Last (farthest) echo.
    pub last: Option<Echo>,
    /// Second strongest echo (reported by dual-return sensors when strongest = last).
    pub second: Option<Echo>,
    /// True range to the first pane along the beam (NaN if none within range).
    pub glass_range: f64,
    /// First pane along the beam, −1 if none.
    pub pane_id: i16,
    /// True range to the first non-glass surface along the beam (NaN if none within range).
    pub true_range: f64,
}

#[derive(Debug, Clone, Copy)]
struct Raw {
    range: f64,
    /// amplitude before speckle
    amp: f64,
    /// range-compensated strength (ρ·cosθ·T² for a Lambertian surface) for the intensity
    strength: f64,
    /// range noise σ of a specular glass return; None: the receiver's σ of the amplitude
    sigma: Option<f64>,
    label: Label,
    pane_id: i16,
}

/// `d` (unit) turned by a small random angle: Gaussian components of standard deviation `sigma`
/// (radians) along two directions perpendicular to it, each capped at 4σ so the beam stays in its
/// column's candidate sector.
fn deviate(d: [f64; 3], sigma: f64, rng: &mut BeamRng) -> [f64; 3] {
    // an orthonormal pair (u, v) perpendicular to d: u = d × a / |d × a| (a = z, or x near the
    // vertical), v = d × u
    let u = if d[2].abs() < 0.9 { [d[1], -d[0], 0.0] } else { [0.0, d[2], -d[1]] };
    let k = 1.0 / dot(u, u).sqrt();
    let u = [u[0] * k, u[1] * k, u[2] * k];
    let v = [d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0]];
    let e1 = (sigma * rng.normal()).clamp(-4.0 * sigma, 4.0 * sigma);
    let e2 = (sigma * rng.normal()).clamp(-4.0 * sigma, 4.0 * sigma);
    // d, u, v orthonormal: |d + e1·u + e2·v|² = 1 + e1² + e2²
    let k = 1.0 / (1.0 + e1 * e1 + e2 * e2).sqrt();
    [
        (d[0] + e1 * u[0] + e2 * v[0]) * k,
        (d[1] + e1 * u[1] + e2 * v[1]) * k,
        (d[2] + e1 * u[2] + e2 * v[2]) * k,
    ]
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Everything needed to trace pulses in one scene, with the per-scene constants of the receiver.
pub struct BeamContext<'a> {
    pub tracer: &'a Tracer,
    pub physics: &'a GlassPhysics,
    pub sensor: &'a SensorModel,
    /// 1 / range quantum (0: no quantisation)
    inv_resolution: f64,
    /// σ₀², and the jitter σ_j² of a unit amplitude
    noise2: f64,
    jitter2: f64,
}

impl<'a> BeamContext<'a> {
    pub fn new(tracer: &'a Tracer, physics: &'a GlassPhysics, sensor: &'a SensorModel) -> Self {
        let res = sensor.range_resolution_m;
        BeamContext {
            tracer,
            physics,
            sensor,
            inv_resolution: if res > 0.0 { 1.0 / res } else { 0.0 },
            noise2: sensor.range_noise_m * sensor.range_noise_m,
            jitter2: sensor.jitter_m * sensor.jitter_m,
        }
    }

    /// [`SensorModel::range_sigma`], the square-root law's constants precomputed.
    #[inline]
    fn range_sigma(&self, a: f64) -> f64 {
        if self.sensor.jitter_exponent == 0.5 {
            (self.noise2 + self.jitter2 / a.max(1e-12)).sqrt()
        } else {
            self.sensor.range_sigma(a)
        }
    }

    /// Follow one pulse from `origin` along unit `dir` (world frame) and return its echoes.
    /// `candidates` holds the objects that can lie along the beam (distance bounds measured from
    /// `origin`, see [`Tracer::fill_candidates`]).
    pub fn trace(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        candidates: &Candidates,
        rng: &mut BeamRng,
    ) -> BeamResult {
        let ph = self.physics;
        let sm = self.sensor;
        let max_t = sm.max_range_m * 1.05 + 1.0;
        let mut raws =
            [Raw { range: 0.0, amp: 0.0, strength: 0.0, sigma: None, label: Label::None, pane_id: -1 };
                MAX_ECHOES];
        let mut nraw = 0usize;
        let mut push = |raws: &mut [Raw; MAX_ECHOES], r: Raw| {
            if nraw < MAX_ECHOES {
                raws[nraw] = r;
                nraw += 1;
            }
        };
        let mut t = 0.0f64;
        let mut t2 = 1.0f64; // round-trip power transmittance of the panes crossed so far
        let mut bias = 0.0f64; // extra apparent range picked up in the panes
        let mut first_pane: Option<(i16, f64)> = None;
        let mut true_range = f64::NAN;
        let mut skip: Option<usize> = None;
        let mut p = origin;
        let mut dir = dir;
        let dev = ph.transmission_deviation_mrad * 1e-3;
        for _ in 0..MAX_SURFACES {
            let Some(Hit { object, t: dt, normal }) =
                self.tracer.nearest_in(p, dir, max_t - t, candidates, skip, t)
            else {
                break;
            };
            let r = t + dt;
            let ob = &self.tracer.objects[object];
            let cos_t = (-dot(dir, normal)).clamp(0.0, 1.0);
            match ob.material {
                MaterialKind::Glass => {
                    if first_pane.is_none() {
                        first_pane = Some((ob.pane_id, r));
                    }
                    let rr = r + bias;
                    let vis = ph.visibility_deg(r);
                    // θ ≤ θ_vis needs cos θ ≥ 1 − θ_vis²/2 (cos x ≥ 1 − x²/2): most pulses fail
                    // that and need no angle
                    let vis_rad = vis.to_radians();
                    let theta_deg = if cos_t >= 1.0 - 0.5 * vis_rad * vis_rad {
                        cos_t.acos().to_degrees()
                    } else {
                        f64::INFINITY
                    };
                    if theta_deg <= vis {
                        // specular return from the sheet, peaked at the normal
                        let x = theta_deg / vis.max(1e-9);
                        let strength = ph.glass_peak_gain * (1.0 - ph.glass_peak_falloff * x * x) * t2;
                        let q = sm.ref_range_m / r.max(1e-3);
                        push(
                            &mut raws,
                            Raw {
                                range: rr,
                                amp: strength * q * q,
                                strength,
                                sigma: Some(ph.glass_sigma(r, theta_deg)),
                                label: Label::Glass,
                                pane_id: ob.pane_id,
                            },
                        );
                    } else if ph.glass_diffuse_reflectivity > 0.0 {
                        let s = ph.glass_diffuse_reflectivity * cos_t * t2;
                        let a = sm.lambert_amplitude(ph.glass_diffuse_reflectivity, cos_t, t2, r);
                        push(
                            &mut raws,
                            Raw {
                                range: rr,
                                amp: a,
                                strength: s,
                                sigma: None,
                                label: Label::Glass,
                                pane_id: ob.pane_id,
                            },
                        );
                    }
                    let hit_p = [p[0] + dir[0] * dt, p[1] + dir[1] * dt, p[2] + dir[2] * dt];
                    if ph.ghosts {
                        // the part mirrored by the sheet (two faces), returning along the same path
                        let rf = 1.0 - (1.0 - ph.face_reflectance_cos(cos_t)).powi(2);
                        let k = 2.0 * dot(dir, normal);
                        let md = [dir[0] - k * normal[0], dir[1] - k * normal[1], dir[2] - k * normal[2]];
                        if let Some(g) =
                            self.tracer.nearest(hit_p, md, max_t - r, self.tracer.all(), Some(object))
                        {
                            let go = &self.tracer.objects[g.object];
                            if go.material != MaterialKind::Glass {
                                let gc = (-dot(md, g.normal)).clamp(0.0, 1.0);
                                let gr = r + g.t;
                                let s = go.reflectivity * gc * t2 * rf * rf;
                                let a = sm.lambert_amplitude(go.reflectivity, gc, t2 * rf * rf, gr);
                                push(
                                    &mut raws,
                                    Raw {
                                        range: gr + bias,
                                        amp: a,
                                        strength: s,
                                        sigma: None,
                                        label: Label::Reflection,
                                        pane_id: -1,
                                    },
                                );
                            }
                        }
                    }
                    let (tr, b) = ph.sheet_crossing_cos(cos_t, ob.thickness);
                    t2 *= tr * tr;
                    bias += b;
                    t = r;
                    p = hit_p;
                    skip = Some(object);
                    if dev > 0.0 {
                        dir = deviate(dir, dev, rng);
                    }
                }
                MaterialKind::Opaque | MaterialKind::Metal => {
                    true_range = r;
                    let mut s = ob.reflectivity * cos_t * t2;
                    if ob.material == MaterialKind::Metal && ph.metal_peak_gain > 0.0 {
                        let z = cos_t.acos().to_degrees() / ph.metal_lobe_deg;
                        s += ph.metal_peak_gain * exp(-0.5 * z * z) * t2;
                    }
                    let q = sm.ref_range_m / r.max(1e-3);
                    let a = s * q * q;
                    push(
                        &mut raws,
                        Raw {
                            range: r + bias,
                            amp: a,
                            strength: s,
                            sigma: None,
                            label: if first_pane.is_some() { Label::BehindGlass } else { Label::Opaque },
                            pane_id: -1,
                        },
                    );
                    break;
                }
            }
        }
        let (pane_id, glass_range) = match first_pane {
            Some((id, r)) if r <= sm.max_range_m => (id, r),
            _ => (-1, f64::NAN),
        };
        if true_range > sm.max_range_m {
            true_range = f64::NAN;
        }
        // the receiver: speckle, detection, noise, merging of close echoes
        let mut echoes: [Echo; MAX_ECHOES] =
            [Echo { range: 0.0, intensity: 0.0, amplitude: 0.0, label: Label::None, pane_id: -1 };
                MAX_ECHOES];
        let mut ne = 0usize;
        // insertion sort by range (a handful of echoes)
        for i in 1..nraw {
            let mut j = i;
            while j > 0 && raws[j - 1].range > raws[j].range {
                raws.swap(j - 1, j);
                j -= 1;
            }
        }
        let speckle_mean = -0.5 * sm.speckle_sigma * sm.speckle_sigma;
        for raw in &raws[..nraw] {
            // log-normal, unit mean
            let sp = exp(sm.speckle_sigma * rng.normal() + speckle_mean);
            let noise = rng.normal();
            let a = raw.amp * sp;
            if a < sm.detect_threshold {
                continue;
            }
            let sigma = raw.sigma.unwrap_or_else(|| self.range_sigma(raw.amp));
            let range = raw.range + sigma * noise;
            let inten = sm.intensity(raw.strength * sp, raw.range);
            let e = Echo { range, intensity: inten, amplitude: a, label: raw.label, pane_id: raw.pane_id };
            if ne > 0 && (range - echoes[ne - 1].range).abs() < sm.echo_merge_m {
                // one pulse: amplitude-weighted range, the label of the dominant part
                let prev = echoes[ne - 1];
                let w = prev.amplitude + a;
                let merged = Echo {
                    range: (prev.range * prev.amplitude + range * a) / w,
                    intensity: (prev.intensity + inten).min(sm.intensity_max),
                    amplitude: w,
                    label: if prev.amplitude >= a { prev.label } else { e.label },
                    pane_id: if prev.amplitude >= a { prev.pane_id } else { e.pane_id },
                };
                echoes[ne - 1] = merged;
            } else {
                echoes[ne] = e;
                ne += 1;
            }
        }
        // range window and quantisation
        let mut nk = 0;
        for j in 0..ne {
            let mut e = echoes[j];
            if e.range >= sm.min_range_m && e.range <= sm.max_range_m {
                if self.inv_resolution > 0.0 {
                    e.range = round(e.range * self.inv_resolution) * sm.range_resolution_m;
                }
                e.intensity = round(e.intensity);
                echoes[nk] = e;
                nk += 1;
            }
        }
        let kept = &echoes[..nk];
        // "strongest" as the sensor reports it: the highest intensity byte (what a dual-return
        // packet's block order encodes), the nearer echo on a tie (VLP-16 convention)
        let stronger =
            |a: &Echo, b: &Echo| a.intensity.total_cmp(&b.intensity).then(b.range.total_cmp(&a.range));
        let strongest_i = (0..nk).max_by(|&a, &b| stronger(&kept[a], &kept[b]));
        let second = strongest_i.and_then(|s| {
            (0..nk).filter(|&i| i != s).max_by(|&a, &b| stronger(&kept[a], &kept[b])).map(|i| kept[i])
        });
        BeamResult {
            strongest: strongest_i.map(|i| kept[i]),
            last: kept.last().copied(),
            second,
            glass_range,
            pane_id,
            true_range,
        }
    }
}
