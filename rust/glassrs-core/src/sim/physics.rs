//! How surfaces answer a laser pulse. Every constant is a named, documented
//! parameter; the defaults come from the cited publications or, where none gives a number, from
//! the physics named beside them. Nothing here knows about scenes: each beam is computed from its
//! own geometry (range, incidence angle) and the materials it meets.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Optical behaviour of glass and metal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GlassPhysics {
    /// Visibility cone near the normal: θ_vis(r) = max(`vis_min_deg`, `vis_a_deg` − `vis_b_deg_per_m`·r)
    /// for r ≤ `vis_near_limit_m`, `vis_far_deg` beyond (the Hokuyo glass model of Jiang et al.).
    pub vis_a_deg: f64,
    /// Slope of the visibility cone, degrees per metre (3.05).
    pub vis_b_deg_per_m: f64,
    /// Smallest cone within the near zone, degrees (1.0).
    pub vis_min_deg: f64,
    /// Range up to which the linear law holds, m (3.0).
    pub vis_near_limit_m: f64,
    /// Cone beyond the near zone, degrees (about 1°).
    pub vis_far_deg: f64,
    /// Range noise of a glass (specular) return: σ = a·r + b·θ[°] + c (published model:
    /// 0.00135 m/m, 0.0015 m/°, 0.00105 m).
    pub glass_sigma_per_m: f64,
    pub glass_sigma_per_deg: f64,
    pub glass_sigma_m: f64,
    /// Strength of a specular glass return at exact normal incidence, as a multiple of a white
    /// Lambertian target's (2.5: 250 on the VLP-16 scale, far above white paper ≈ 100, in its
    /// retro-reflector band 101–255).
    pub glass_peak_gain: f64,
    /// Fractional drop of the specular intensity from the normal to the edge of the cone:
    /// I = peak·(1 − falloff·(θ/θ_vis)²).
    pub glass_peak_falloff: f64,
    /// Refractive index of the sheet at the laser wavelength (soda-lime glass ≈ 1.52 at 905 nm).
    /// Fresnel's equations give the reflectance of each face from it.
    pub refractive_index: f64,
    /// One-way internal transmittance of one sheet besides its Fresnel losses (absorption, tint,
    /// coatings, dirt). 0.8 is an assumption for architectural glass at 905 nm.
    pub internal_transmittance: f64,
    /// Diffuse backscatter reflectivity of a glass face (clean float glass: ~0.2 %): the weak
    /// off-normal glass echo that competes with the attenuated echo from behind.
    pub glass_diffuse_reflectivity: f64,
    /// Random deviation of the transmitted beam per sheet (σ of each of two perpendicular angle
    /// components, mrad): local wedge, waviness and inhomogeneity of architectural glass (an
    /// assumption: float-glass transmission distortion is of the order of arc-minutes, 1 mrad ≈
    /// 3.4′). The deviated beam meets the surface behind at a displaced point, so the range varies
    /// between neighbouring pulses, most on surfaces seen at grazing incidence (the floor behind a
    /// glass door in Tibebu et al.'s Fig. 3). The range is the length of the bent path.
    pub transmission_deviation_mrad: f64,
    /// Trace specular ghosts: the beam mirrored about the glass plane returning from elsewhere
    /// (off by default: one more ray cast against every object per glass hit).
    pub ghosts: bool,
    /// Specular lobe of metal (frames, pillars): peak strength added at normal incidence (a
    /// multiple of a white Lambertian target's), and the lobe's angular width (Gaussian σ,
    /// degrees). Metal is bright at many angles because curved or bent metal shows some facet
    /// near the normal.
    pub metal_peak_gain: f64,
    pub metal_lobe_deg: f64,
}

impl Default for GlassPhysics {
    fn default() -> Self {
        GlassPhysics {
            vis_a_deg: 11.6,
            vis_b_deg_per_m: 3.05,
            vis_min_deg: 1.0,
            vis_near_limit_m: 3.0,
            vis_far_deg: 1.0,
            glass_sigma_per_m: 0.00135,
            glass_sigma_per_deg: 0.0015,
            glass_sigma_m: 0.00105,
            glass_peak_gain: 2.5,
            glass_peak_falloff: 0.6,
            refractive_index: 1.52,
            internal_transmittance: 0.8,
            glass_diffuse_reflectivity: 0.002,
            transmission_deviation_mrad: 1.0,
            ghosts: false,
            metal_peak_gain: 1.6,
            metal_lobe_deg: 8.0,
        }
    }
}

impl GlassPhysics {
    /// Half-angle (degrees) of the cone around the normal within which glass at range `r`
    /// returns the pulse.
    pub fn visibility_deg(&self, r: f64) -> f64 {
        if r <= self.vis_near_limit_m {
            (self.vis_a_deg - self.vis_b_deg_per_m * r).max(self.vis_min_deg)
        } else {
            self.vis_far_deg
        }
    }

    /// Range noise σ (m) of a specular glass return at range `r` and incidence `theta_deg`.
    pub fn glass_sigma(&self, r: f64, theta_deg: f64) -> f64 {
        self.glass_sigma_per_m * r + self.glass_sigma_per_deg * theta_deg + self.glass_sigma_m
    }

    /// Reflectance of one air–glass face at incidence `theta` (radians), unpolarised light
    /// (mean of the s and p Fresnel reflectances).
    pub fn face_reflectance(&self, theta: f64) -> f64 {
        self.face_reflectance_cos(theta.cos())
    }

    /// [`GlassPhysics::face_reflectance`] from the cosine of the incidence angle.
    #[inline]
    pub fn face_reflectance_cos(&self, cos_theta: f64) -> f64 {
        let n = self.refractive_index;
        let ci = cos_theta.clamp(0.0, 1.0);
        let si = (1.0 - ci * ci).sqrt();
        let st = si / n;
        let ct = (1.0 - st * st).max(0.0).sqrt();
        let rs = ((ci - n * ct) / (ci + n * ct)).powi(2);
        let rp = ((ct - n * ci) / (ct + n * ci)).powi(2);
        0.5 * (rs + rp)
    }

    /// [`GlassPhysics::sheet_transmittance`] from the cosine of the incidence angle.
    #[inline]
    pub fn sheet_transmittance_cos(&self, cos_theta: f64) -> f64 {
        self.sheet_crossing_cos(cos_theta, 0.0).0
    }

    /// [`GlassPhysics::sheet_range_bias`] from the cosine of the incidence angle.
    #[inline]
    pub fn sheet_range_bias_cos(&self, cos_theta: f64, thickness: f64) -> f64 {
        self.sheet_crossing_cos(cos_theta, thickness).1
    }

    /// One crossing of a sheet of `thickness` at incidence cos θ: its transmittance
    /// ([`GlassPhysics::sheet_transmittance`]) and range bias ([`GlassPhysics::sheet_range_bias`]),
    /// sharing the refraction angle and without trigonometric calls (cos(θi − θt) =
    /// cos θi·cos θt + sin θi·sin θt; the two Fresnel fractions over one common denominator).
    #[inline]
    pub fn sheet_crossing_cos(&self, cos_theta: f64, thickness: f64) -> (f64, f64) {
        let n = self.refractive_index;
        let ci = cos_theta.clamp(0.0, 1.0);
        let si = (1.0 - ci * ci).sqrt();
        let st = si / n;
        let ct = (1.0 - st * st).max(0.0).sqrt();
        // r_s = (a/b)², r_p = (c/d)²
        let (a, b) = (ci - n * ct, ci + n * ct);
        let (c, d) = (ct - n * ci, ct + n * ci);
        let (ab, cd) = (a * d, c * b);
        let bd = b * d;
        let r = 0.5 * (ab * ab + cd * cd) / (bd * bd);
        let t = (1.0 - r) * (1.0 - r) * self.internal_transmittance;
        let l = thickness / ct;
        (t, n * l - l * (ci * ct + si * st))
    }

    /// One-way power transmittance of one sheet at incidence `theta` (two faces, internal loss).
    pub fn sheet_transmittance(&self, theta: f64) -> f64 {
        let r = self.face_reflectance(theta);
        (1.0 - r) * (1.0 - r) * self.internal_transmittance
    }

    /// Extra apparent range (m) a pulse picks up crossing a sheet of `thickness` at incidence
    /// `theta`: optical path n·L inside the glass minus the geometric path L·cos(θi − θt) it
    /// replaces along the beam (L = thickness / cos θt).
    pub fn sheet_range_bias(&self, theta: f64, thickness: f64) -> f64 {
        let n = self.refractive_index;
        let st = theta.sin() / n;
        let tt = st.asin();
        let l = thickness / tt.cos();
        n * l - l * (theta - tt).cos()
    }

    /// Check every parameter (finite, in range); errors name the field.
    pub fn validate(&self) -> Result<()> {
        let nonneg = [
            ("vis_a_deg", self.vis_a_deg),
            ("vis_b_deg_per_m", self.vis_b_deg_per_m),
            ("vis_min_deg", self.vis_min_deg),
            ("vis_near_limit_m", self.vis_near_limit_m),
            ("vis_far_deg", self.vis_far_deg),
            ("glass_sigma_per_m", self.glass_sigma_per_m),
            ("glass_sigma_per_deg", self.glass_sigma_per_deg),
            ("glass_sigma_m", self.glass_sigma_m),
            ("glass_peak_gain", self.glass_peak_gain),
            ("glass_diffuse_reflectivity", self.glass_diffuse_reflectivity),
            ("metal_peak_gain", self.metal_peak_gain),
            ("transmission_deviation_mrad", self.transmission_deviation_mrad),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::input(&format!("physics.{name}"), "a finite number ≥ 0", v));
            }
        }
        if !(self.glass_peak_falloff.is_finite() && (0.0..=1.0).contains(&self.glass_peak_falloff)) {
            return Err(Error::input(
                "physics.glass_peak_falloff",
                "a number in [0, 1]",
                self.glass_peak_falloff,
            ));
        }
        if !(self.internal_transmittance.is_finite() && (0.0..=1.0).contains(&self.internal_transmittance)) {
            return Err(Error::input(
                "physics.internal_transmittance",
                "a number in [0, 1]",
                self.internal_transmittance,
            ));
        }
        if !(self.refractive_index.is_finite() && self.refractive_index >= 1.0) {
            return Err(Error::input(
                "physics.refractive_index",
                "a finite number ≥ 1",
                self.refractive_index,
            ));
        }
        if !(self.metal_lobe_deg.is_finite() && self.metal_lobe_deg > 0.0) {
            return Err(Error::input("physics.metal_lobe_deg", "a finite number > 0", self.metal_lobe_deg));
        }
        Ok(())
    }
}

/// The receiver of a sensor: ranging noise, detection, echo separation and the intensity scale.
///
/// Echo amplitudes are relative: 1 = a white Lambertian target (ρ = 1) at normal incidence at
/// `ref_range_m`; an echo from a surface of reflectivity ρ at incidence θ and range r, seen
/// through panes of round-trip transmittance T², has amplitude ρ·cos θ·T²·(r_ref / r)².
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorModel {
    /// Range of the amplitude reference, m.
    pub ref_range_m: f64,
    /// Range noise floor σ₀ of a strong echo, m (VLP-16 datasheet: ±3 cm accuracy; its precision
    /// on a near wall is a few mm).
    pub range_noise_m: f64,
    /// Timing-jitter term: σ_j = `jitter_m`·A^(−`jitter_exponent`) for an echo of amplitude A
    /// (0.5 = shot-noise-limited detection); total σ = √(σ₀² + σ_j²).
    pub jitter_m: f64,
    pub jitter_exponent: f64,
    /// Smallest amplitude the receiver detects; weaker echoes are lost.
    pub detect_threshold: f64,
    /// Log-normal scintillation / speckle of every echo's amplitude (σ of ln A).
    pub speckle_sigma: f64,
    /// Echoes closer than this (m) merge into one (the pulse length): the sensor reports their
    /// amplitude-weighted range — a partial return mixing two surfaces.
    pub echo_merge_m: f64,
    /// Reported intensity of a white Lambertian target at normal incidence (VLP-16 calibrated
    /// reflectivity: 100 = white diffuse).
    pub intensity_white: f64,
    /// Residual range dependence of the reported intensity: I ∝ (r_ref / r)^k (0 for
    /// range-calibrated reflectivity).
    pub intensity_range_exponent: f64,
    /// Largest reported intensity (8-bit: 255; Hokuyo 16-bit: 65535).
    pub intensity_max: f64,
    /// Shortest and longest reported range, m.
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Range quantum of the packet format, m (VLP-16 0.002, RS-16 0.005); 0 = none.
    pub range_resolution_m: f64,
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel {
            ref_range_m: 10.0,
            range_noise_m: 0.005,
            jitter_m: 0.008,
            jitter_exponent: 0.5,
            detect_threshold: 0.004,
            speckle_sigma: 0.3,
            echo_merge_m: 0.3,
            intensity_white: 100.0,
            intensity_range_exponent: 0.0,
            intensity_max: 255.0,
            min_range_m: 0.4,
            max_range_m: 100.0,
            range_resolution_m: 0.002,
        }
    }
}

impl SensorModel {
    /// Relative amplitude of a Lambertian echo (before speckle).
    #[inline]
    pub fn lambert_amplitude(&self, reflectivity: f64, cos_theta: f64, t2: f64, r: f64) -> f64 {
        let q = self.ref_range_m / r.max(1e-3);
        reflectivity * cos_theta.max(0.0) * t2 * q * q
    }

    /// Range noise σ (m) of an echo of amplitude `a`.
    #[inline]
    pub fn range_sigma(&self, a: f64) -> f64 {
        let a = a.max(1e-12);
        let j2 = if self.jitter_exponent == 0.5 {
            self.jitter_m * self.jitter_m / a
        } else {
            (self.jitter_m * a.powf(-self.jitter_exponent)).powi(2)
        };
        (self.range_noise_m * self.range_noise_m + j2).sqrt()
    }

    /// Reported intensity of an echo whose range-compensated strength is `s` (= A·(r/r_ref)²,
    /// i.e. ρ·cos θ·T² for a Lambertian target) at range `r`.
    #[inline]
    pub fn intensity(&self, s: f64, r: f64) -> f64 {
        let f = if self.intensity_range_exponent == 0.0 {
            1.0
        } else {
            (self.ref_range_m / r.max(1e-3)).powf(self.intensity_range_exponent)
        };
        (self.intensity_white * s * f).clamp(0.0, self.intensity_max)
    }

    /// Check every parameter; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            ("ref_range_m", self.ref_range_m),
            ("max_range_m", self.max_range_m),
            ("intensity_max", self.intensity_max),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(&format!("sensor.{name}"), "a finite number > 0", v));
            }
        }
        let nonneg = [
            ("range_noise_m", self.range_noise_m),
            ("jitter_m", self.jitter_m),
            ("jitter_exponent", self.jitter_exponent),
            ("detect_threshold", self.detect_threshold),
            ("speckle_sigma", self.speckle_sigma),
            ("echo_merge_m", self.echo_merge_m),
            ("intensity_white", self.intensity_white),
            ("intensity_range_exponent", self.intensity_range_exponent),
            ("min_range_m", self.min_range_m),
            ("range_resolution_m", self.range_resolution_m),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::input(&format!("sensor.{name}"), "a finite number ≥ 0", v));
            }
        }
        if self.min_range_m >= self.max_range_m {
            return Err(Error::input(
                "sensor.min_range_m",
                format!("less than max_range_m ({})", self.max_range_m),
                self.min_range_m,
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_at_normal_and_grazing() {
        let p = GlassPhysics::default();
        let r0 = p.face_reflectance(0.0);
        let want = ((1.52f64 - 1.0) / 2.52).powi(2);
        assert!((r0 - want).abs() < 1e-12);
        assert!(p.face_reflectance(89.9f64.to_radians()) > 0.95);
        // normal incidence bias: (n − 1)·t
        assert!((p.sheet_range_bias(0.0, 0.006) - 0.52 * 0.006).abs() < 1e-12);
    }

    #[test]
    fn cosine_forms_match_the_angle_forms() {
        let p = GlassPhysics::default();
        for i in 0..=900 {
            let th = (i as f64 * 0.1).to_radians();
            let c = th.cos();
            assert!((p.face_reflectance_cos(c) - p.face_reflectance(th)).abs() < 1e-12);
            assert!((p.sheet_transmittance_cos(c) - p.sheet_transmittance(th)).abs() < 1e-12);
            assert!((p.sheet_range_bias_cos(c, 0.006) - p.sheet_range_bias(th, 0.006)).abs() < 1e-12);
            let (t, b) = p.sheet_crossing_cos(c, 0.006);
            assert!((t - p.sheet_transmittance(th)).abs() < 1e-12);
            assert!((b - p.sheet_range_bias(th, 0.006)).abs() < 1e-12);
        }
    }

    #[test]
    fn visibility_law() {
        let p = GlassPhysics::default();
        assert!((p.visibility_deg(1.0) - 8.55).abs() < 1e-12);
        assert!((p.visibility_deg(3.5) - 1.0).abs() < 1e-12);
        assert!((p.visibility_deg(3.0) - (11.6 - 9.15)).abs() < 1e-12);
    }
}
