//! Scene families: parametric generators of ordinary buildings with glass, for judging detectors
//! on scenes they were never tuned on.
//!
//! [`family`]`(name, seed)` draws one building of a family — every dimension, material and pose
//! from the documented ranges (docs/eval.md) — with a walk of the sensor through it (towards,
//! past and along the glass), its mounting (height, tilt, speed) and the glass physics and
//! receiver noise of this draw, varied inside the published ranges so that no method can key on
//! one constant. The same (name, seed) always gives the same building; every family draws from its
//! own random stream, so two families never share a layout.
//!
//! Seeds 0–99 are for tuning, seeds ≥ 1000 for reporting (a convention of `glassrs eval`; the
//! generator accepts any seed).

mod balustrade;
mod curtain_wall;
mod curved_glass;
mod freestanding_partition;
mod glass_door;
mod glass_room;
mod hard_negatives;
mod mixed_floor;
mod parts;
mod side_panels;
mod storefront;

use nalgebra::{Translation3, UnitQuaternion};

use super::physics::{GlassPhysics, SensorModel};
use super::rng::BeamRng;
use super::scene::{Finite, Fraction, MaterialKind, ObjectSpec, Positive, Scene};
use super::trajectory::Trajectory;
use crate::error::{Error, Result};
use crate::frame::Pose;

/// Names of the families, in their documented order.
pub const NAMES: [&str; 10] = [
    "curtain_wall",
    "storefront",
    "glass_door",
    "side_panels",
    "freestanding_partition",
    "balustrade",
    "curved_glass",
    "glass_room",
    "mixed_floor",
    "hard_negatives",
];

/// The families whose glass is flanked by opaque surfaces (walls, mullions, frames on both sides
/// of each pane along the scan line).
pub const FLANKED: [&str; 5] = ["curtain_wall", "storefront", "glass_door", "glass_room", "mixed_floor"];

/// How the sensor is carried: height above the floor, tilt, walking speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mounting {
    /// Height of the sensor origin above the floor, m.
    pub height_m: f64,
    /// Pitch (nose down positive: rotation about the sensor's +y), degrees.
    pub pitch_deg: f64,
    /// Roll (about the sensor's +x), degrees.
    pub roll_deg: f64,
    /// Walking speed along the path, m/s.
    pub speed_mps: f64,
}

/// Receiver parameters varied per draw (the rest of the sensor's [`SensorModel`] is kept).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReceiverVariation {
    /// [`SensorModel::range_noise_m`].
    pub range_noise_m: f64,
    /// [`SensorModel::jitter_m`].
    pub jitter_m: f64,
    /// [`SensorModel::detect_threshold`]: with the panes' transmission loss it sets the share of
    /// beams through glass that are lost.
    pub detect_threshold: f64,
}

impl ReceiverVariation {
    /// `base` with these values.
    pub fn apply(&self, base: &SensorModel) -> SensorModel {
        SensorModel {
            range_noise_m: self.range_noise_m,
            jitter_m: self.jitter_m,
            detect_threshold: self.detect_threshold,
            ..*base
        }
    }
}

/// One drawn building of a family.
#[derive(Debug, Clone)]
pub struct Family {
    /// Family name (one of [`NAMES`]).
    pub family: &'static str,
    pub seed: u64,
    /// The building (its name is `<family>_<seed>`).
    pub scene: Scene,
    /// The walk: waypoints (x, y) on the floor, walked at `mounting.speed_mps`, back and forth.
    pub waypoints: Vec<[f64; 2]>,
    pub mounting: Mounting,
    /// Glass and metal physics of this draw.
    pub physics: GlassPhysics,
    /// Receiver noise and detection threshold of this draw.
    pub receiver: ReceiverVariation,
}

impl Family {
    /// Whether the family's glass is flanked by opaque surfaces (see [`FLANKED`]).
    pub fn flanked(&self) -> bool {
        FLANKED.contains(&self.family)
    }

    /// Length of the walk (one way), m.
    pub fn path_length_m(&self) -> f64 {
        self.waypoints.windows(2).map(|w| dist(w[0], w[1])).sum()
    }

    /// `frames` poses at `rate_hz` along the walk, starting at its first waypoint, turning back at
    /// either end. The heading follows the direction of travel; the mounting's pitch and roll are
    /// applied in the sensor frame.
    pub fn trajectory(&self, frames: usize, rate_hz: f64) -> Result<Trajectory> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(Error::input("rate_hz", "a finite number > 0", rate_hz));
        }
        let m = &self.mounting;
        let total = self.path_length_m();
        let mut t = Trajectory::default();
        for i in 0..frames {
            let ts = i as f64 / rate_hz;
            let mut s = if total > 0.0 { (m.speed_mps * ts).rem_euclid(2.0 * total) } else { 0.0 };
            let back = s > total;
            if back {
                s = 2.0 * total - s;
            }
            let (p, mut yaw) = point_at(&self.waypoints, s);
            if back {
                yaw += std::f64::consts::PI;
            }
            let rot =
                UnitQuaternion::from_euler_angles(m.roll_deg.to_radians(), m.pitch_deg.to_radians(), yaw);
            t.timestamps.push(ts);
            t.poses.push(Pose::from_parts(Translation3::new(p[0], p[1], m.height_m), rot));
        }
        Ok(t)
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// The point at arc length `s` of a polyline and the heading of its segment there.
fn point_at(wp: &[[f64; 2]], s: f64) -> ([f64; 2], f64) {
    let mut left = s;
    for w in wp.windows(2) {
        let l = dist(w[0], w[1]);
        let yaw = (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]);
        if left <= l || l <= 0.0 {
            let f = if l > 0.0 { (left / l).clamp(0.0, 1.0) } else { 0.0 };
            return ([w[0][0] + f * (w[1][0] - w[0][0]), w[0][1] + f * (w[1][1] - w[0][1])], yaw);
        }
        left -= l;
    }
    match wp {
        [.., a, b] => (*b, (b[1] - a[1]).atan2(b[0] - a[0])),
        [a] => (*a, 0.0),
        [] => ([0.0, 0.0], 0.0),
    }
}

/// The building of family `name` drawn with `seed` (errors: an unknown name, listing them).
pub fn family(name: &str, seed: u64) -> Result<Family> {
    let Some(index) = NAMES.iter().position(|n| *n == name) else {
        return Err(Error::input("family", format!("one of {}", NAMES.join(", ")), format!("{name:?}")));
    };
    let fam = NAMES[index];
    // one stream per family, then separate streams for the physics and the mounting so the
    // layout draws do not shift them
    let mut layout = Draw(BeamRng::new(seed, 0xFA11_0000 + index as u64, 0));
    let mut phys = Draw(BeamRng::new(seed, 0xFA11_0000 + index as u64, 1));
    let mut b = Build::new(&format!("{fam}_{seed}"));
    let waypoints = match fam {
        "curtain_wall" => curtain_wall::build(&mut b, &mut layout),
        "storefront" => storefront::build(&mut b, &mut layout),
        "glass_door" => glass_door::build(&mut b, &mut layout),
        "side_panels" => side_panels::build(&mut b, &mut layout),
        "freestanding_partition" => freestanding_partition::build(&mut b, &mut layout),
        "balustrade" => balustrade::build(&mut b, &mut layout),
        "curved_glass" => curved_glass::build(&mut b, &mut layout),
        "glass_room" => glass_room::build(&mut b, &mut layout),
        "mixed_floor" => mixed_floor::build(&mut b, &mut layout),
        _ => hard_negatives::build(&mut b, &mut layout),
    };
    let mut scene = b.finish()?;
    let (physics, receiver, mounting) = draw_physics(&mut phys);
    let (x, y) = (waypoints[0][0], waypoints[0][1]);
    scene.sensor.position = [Finite(x), Finite(y), Finite(mounting.height_m)];
    physics.validate()?;
    Ok(Family { family: fam, seed, scene, waypoints, mounting, physics, receiver })
}

/// The glass physics, receiver and mounting of one draw (ranges: docs/eval.md).
fn draw_physics(g: &mut Draw) -> (GlassPhysics, ReceiverVariation, Mounting) {
    let d = GlassPhysics::default();
    // visibility cone: the published law (11.6° − 3.05°·r, at least 1°) with its constants
    // varied by ±1° and ±10 %, and the far cone between the two published thresholds 1° and 2°
    let cone = g.u(1.0, 2.0);
    let sigma = g.u(0.8, 1.25);
    let physics = GlassPhysics {
        vis_a_deg: g.u(10.6, 12.6),
        vis_b_deg_per_m: g.u(2.75, 3.35),
        vis_min_deg: cone,
        vis_far_deg: cone,
        glass_sigma_per_m: d.glass_sigma_per_m * sigma,
        glass_sigma_per_deg: d.glass_sigma_per_deg * sigma,
        glass_sigma_m: d.glass_sigma_m * sigma,
        glass_peak_gain: g.u(1.5, 2.55),
        glass_peak_falloff: g.u(0.4, 0.8),
        refractive_index: g.u(1.50, 1.53),
        internal_transmittance: g.u(0.7, 0.95),
        glass_diffuse_reflectivity: g.u(0.001, 0.004),
        transmission_deviation_mrad: g.u(0.5, 2.0),
        metal_peak_gain: g.u(1.0, 2.2),
        metal_lobe_deg: g.u(5.0, 12.0),
        ..d
    };
    let receiver = ReceiverVariation {
        range_noise_m: g.u(0.003, 0.010),
        jitter_m: g.u(0.005, 0.012),
        detect_threshold: g.u(0.002, 0.015),
    };
    let mounting = Mounting {
        height_m: g.u(0.4, 1.2),
        pitch_deg: g.u(-2.0, 2.0),
        roll_deg: g.u(-1.0, 1.0),
        speed_mps: g.u(0.3, 1.5),
    };
    (physics, receiver, mounting)
}

/// Uniform draws from one stream.
pub(crate) struct Draw(BeamRng);

impl Draw {
    /// Uniform in [a, b).
    pub fn u(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.0.uniform()
    }
    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.0.uniform() < p
    }
    /// An integer in [a, b] (inclusive).
    pub fn int(&mut self, a: usize, b: usize) -> usize {
        a + ((self.0.uniform() * (b - a + 1) as f64) as usize).min(b - a)
    }
    /// +1 or −1.
    pub fn sign(&mut self) -> f64 {
        if self.chance(0.5) {
            1.0
        } else {
            -1.0
        }
    }
}

/// A glass pane as the families draw it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Glazing {
    /// Sheet thickness, m.
    pub thickness: f64,
    /// 1 single, 2 double glazing.
    pub glazing: u8,
    /// Gap between the two sheets of double glazing, m.
    pub gap: f64,
    /// Width of a metal frame around the pane, m (None: frameless).
    pub frame: Option<f64>,
    /// Reflectivity of the frame.
    pub frame_reflectivity: f64,
}

impl Glazing {
    /// Single glazing 6–12 mm, frameless.
    pub fn single(g: &mut Draw) -> Glazing {
        Glazing { thickness: g.u(0.006, 0.012), glazing: 1, gap: 0.016, frame: None, frame_reflectivity: 0.3 }
    }
    /// Single or double glazing (sheets 4–8 mm, gap 6–24 mm), frameless.
    pub fn any(g: &mut Draw, p_double: f64) -> Glazing {
        if g.chance(p_double) {
            Glazing {
                thickness: g.u(0.004, 0.008),
                glazing: 2,
                gap: g.u(0.006, 0.024),
                frame: None,
                frame_reflectivity: 0.3,
            }
        } else {
            Glazing::single(g)
        }
    }
    /// With a metal frame of width 3–8 cm (reflectivity 0.2–0.6).
    pub fn framed(mut self, g: &mut Draw) -> Glazing {
        self.frame = Some(g.u(0.03, 0.08));
        self.frame_reflectivity = g.u(0.2, 0.6);
        self
    }
}

/// Writes objects into a scene; the first invalid object is kept as the error of [`Build::finish`].
pub(crate) struct Build {
    scene: Scene,
    err: Option<Error>,
}

fn f(v: f64) -> Finite {
    Finite(v)
}
fn p(v: f64) -> Positive {
    Positive(v)
}

impl Build {
    pub fn new(name: &str) -> Build {
        Build { scene: Scene::new(name), err: None }
    }

    fn add(&mut self, o: ObjectSpec) {
        if self.err.is_none() {
            if let Err(e) = self.scene.add(o) {
                self.err = Some(e);
            }
        }
    }

    pub fn finish(self) -> Result<Scene> {
        match self.err {
            Some(e) => Err(Error::Input(format!("family generator: {e}"))),
            None => Ok(self.scene),
        }
    }

    /// A box with its centre, full size and yaw (degrees).
    pub fn boxed(&mut self, c: [f64; 3], s: [f64; 3], yaw_deg: f64, material: MaterialKind, refl: f64) {
        self.add(ObjectSpec::Box {
            center: [f(c[0]), f(c[1]), f(c[2])],
            size: [p(s[0]), p(s[1]), p(s[2])],
            yaw_deg: f(yaw_deg),
            material,
            reflectivity: Fraction(refl.clamp(0.0, 1.0)),
        });
    }

    /// A box standing on the floor: centre (x, y), footprint (along, across) turned by `yaw_deg`.
    pub fn block(&mut self, c: [f64; 2], s: [f64; 3], yaw_deg: f64, refl: f64) {
        self.boxed([c[0], c[1], 0.5 * s[2]], s, yaw_deg, MaterialKind::Opaque, refl);
    }

    /// A wall from `a` to `b` between heights `z0` and `z1`.
    pub fn wall(&mut self, a: [f64; 2], b: [f64; 2], z0: f64, z1: f64, thickness: f64, refl: f64) {
        self.wall_of(a, b, z0, z1, thickness, MaterialKind::Opaque, refl);
    }

    #[allow(clippy::too_many_arguments)]
    pub fn wall_of(
        &mut self,
        a: [f64; 2],
        b: [f64; 2],
        z0: f64,
        z1: f64,
        thickness: f64,
        material: MaterialKind,
        refl: f64,
    ) {
        if dist(a, b) < 1e-3 || z1 - z0 < 1e-3 {
            return;
        }
        self.add(ObjectSpec::Wall {
            from: [f(a[0]), f(a[1])],
            to: [f(b[0]), f(b[1])],
            height: p(z1 - z0),
            thickness: p(thickness),
            base: f(z0),
            material,
            reflectivity: Fraction(refl.clamp(0.0, 1.0)),
        });
    }

    /// A vertical cylinder.
    pub fn cylinder(&mut self, c: [f64; 2], r: f64, z0: f64, z1: f64, material: MaterialKind, refl: f64) {
        self.add(ObjectSpec::Cylinder {
            center: [f(c[0]), f(c[1])],
            radius: p(r),
            height: p(z1 - z0),
            base: f(z0),
            material,
            reflectivity: Fraction(refl.clamp(0.0, 1.0)),
        });
    }

    /// A flat pane from `a` to `b` between heights `z0` and `z1`.
    pub fn pane(&mut self, a: [f64; 2], b: [f64; 2], z0: f64, z1: f64, gl: &Glazing) {
        // a frame needs room: drop it on a pane too small for it
        let frame = gl.frame.filter(|w| 2.0 * w < 0.8 * dist(a, b).min(z1 - z0));
        self.add(ObjectSpec::Pane {
            from: [f(a[0]), f(a[1])],
            to: [f(b[0]), f(b[1])],
            height: p(z1 - z0),
            base: f(z0),
            thickness: p(gl.thickness),
            glazing: gl.glazing,
            gap: p(gl.gap),
            frame: frame.map(p),
            frame_depth: p(0.06),
            frame_reflectivity: Fraction(gl.frame_reflectivity),
        });
    }

    /// A curved frameless pane: arc of radius `r` about `c` from `a0` to `a1` (degrees), facets
    /// of at most 10 cm.
    #[allow(clippy::too_many_arguments)]
    pub fn curved(&mut self, c: [f64; 2], r: f64, a0: f64, a1: f64, z0: f64, z1: f64, thickness: f64) {
        let arc = r * (a1 - a0).to_radians();
        let segments = ((arc / 0.1).ceil() as u32).clamp(8, 1024);
        self.add(ObjectSpec::CurvedPane {
            center: [f(c[0]), f(c[1])],
            radius: p(r),
            start_deg: f(a0),
            end_deg: f(a1),
            height: p(z1 - z0),
            base: f(z0),
            thickness: p(thickness),
            segments,
        });
    }

    /// Floor slab (top at z = 0) over the rectangle.
    pub fn floor(&mut self, lo: [f64; 2], hi: [f64; 2], refl: f64) {
        self.slab(lo, hi, -0.1, 0.0, refl);
    }

    /// Ceiling slab (bottom at `h`) over the rectangle.
    pub fn ceiling(&mut self, lo: [f64; 2], hi: [f64; 2], h: f64, refl: f64) {
        self.slab(lo, hi, h, h + 0.1, refl);
    }

    /// A horizontal slab between `z0` and `z1` over the rectangle.
    pub fn slab(&mut self, lo: [f64; 2], hi: [f64; 2], z0: f64, z1: f64, refl: f64) {
        let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (z0 + z1)];
        let s = [(hi[0] - lo[0]).abs(), (hi[1] - lo[1]).abs(), z1 - z0];
        if s[0] > 1e-3 && s[1] > 1e-3 {
            self.boxed(c, s, 0.0, MaterialKind::Opaque, refl);
        }
    }

    /// Floor, ceiling and four walls around the rectangle `lo`–`hi`.
    pub fn room(&mut self, lo: [f64; 2], hi: [f64; 2], h: f64, wall_refl: f64, g: &mut Draw) {
        self.floor([lo[0] - 0.5, lo[1] - 0.5], [hi[0] + 0.5, hi[1] + 0.5], g.u(0.15, 0.45));
        self.ceiling([lo[0] - 0.5, lo[1] - 0.5], [hi[0] + 0.5, hi[1] + 0.5], h, g.u(0.5, 0.85));
        let c = [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]];
        for i in 0..4 {
            self.wall(c[i], c[(i + 1) % 4], 0.0, h, 0.1, wall_refl);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_family_builds_and_is_reproducible() {
        for name in NAMES {
            for seed in [0u64, 1, 57, 1000, 1019] {
                let a = family(name, seed).unwrap();
                let b = family(name, seed).unwrap();
                assert_eq!(a.scene.specs, b.scene.specs, "{name} {seed}");
                assert!(a.path_length_m() > 0.5, "{name} {seed}");
                if name == "hard_negatives" {
                    assert_eq!(a.scene.pane_count(), 0);
                } else {
                    assert!(a.scene.pane_count() >= 1, "{name} {seed}");
                }
                let t = a.trajectory(40, 10.0).unwrap();
                assert_eq!(t.poses.len(), 40);
            }
            let a = family(name, 3).unwrap();
            let b = family(name, 1003).unwrap();
            assert_ne!(a.scene.specs, b.scene.specs, "{name}");
        }
        let e = family("igloo", 0).unwrap_err();
        assert!(e.to_string().contains("curtain_wall"), "{e}");
    }

    #[test]
    fn the_walk_turns_back_at_its_end() {
        let mut fam = family("curtain_wall", 1).unwrap();
        fam.waypoints = vec![[0.0, 0.0], [2.0, 0.0]];
        fam.mounting.speed_mps = 1.0;
        let t = fam.trajectory(50, 1.0).unwrap();
        let x: Vec<f64> = t.poses.iter().map(|p| p.translation.x).collect();
        assert!((x[1] - 1.0).abs() < 1e-12 && (x[2] - 2.0).abs() < 1e-12 && (x[3] - 1.0).abs() < 1e-12);
        assert!((x[4]).abs() < 1e-12);
        assert!(t.poses.iter().all(|p| (p.translation.z - fam.mounting.height_m).abs() < 1e-12));
    }
}
