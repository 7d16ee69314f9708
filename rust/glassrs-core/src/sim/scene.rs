//! The scene model: what stands around the sensor and what it is made of.
//!
//! A scene is a list of objects in the world frame (metres, z up, the floor at z = 0 by
//! convention). Each object is one primitive — a box (walls, floor, ceiling, furniture, doors),
//! a vertical cylinder (pillars, bins) or a glass pane (single or double glazed, framed or
//! frameless, flat or curved) — with a material: `opaque` (Lambertian), `metal` (Lambertian plus a
//! specular lobe) or `glass`. Scenes are built in code ([`Scene::add`]) or read from TOML / JSON
//! ([`crate::sim::file`]); the same [`ObjectSpec`] serves both.
//!
//! Geometry is compiled once for ray casting ([`crate::sim::raycast`], f32).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

macro_rules! checked_f64 {
    ($name:ident, $doc:literal, $ok:expr, $want:literal) => {
        #[doc = $doc]
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize)]
        #[serde(transparent)]
        pub struct $name(pub f64);
        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                // checked by `check` when the object is compiled, where the field is named
                Ok($name(f64::deserialize(d)?))
            }
        }
        impl $name {
            /// The value, checked: an [`Error::Input`] naming `what` when it is out of range.
            pub fn check(self, what: &str) -> Result<f64> {
                let ok: fn(f64) -> bool = $ok;
                if ok(self.0) {
                    Ok(self.0)
                } else {
                    Err(Error::input(what, $want, self.0))
                }
            }
        }
    };
}

checked_f64!(Positive, "A finite length > 0 (metres).", |v| v.is_finite() && v > 0.0, "a finite number > 0");
checked_f64!(Finite, "A finite number.", |v| v.is_finite(), "a finite number");
checked_f64!(Fraction, "A number in [0, 1].", |v| (0.0..=1.0).contains(&v), "a number in [0, 1]");

/// What a surface is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MaterialKind {
    /// Diffuse (Lambertian) surface: walls, floors, furniture.
    #[default]
    Opaque,
    /// Bare or polished metal: Lambertian plus a broad specular lobe (frames, pillars, bins).
    Metal,
    /// Glass or acrylic: specular near the normal, transparent elsewhere.
    Glass,
}

fn default_reflectivity() -> Fraction {
    Fraction(0.5)
}
fn default_metal_reflectivity() -> Fraction {
    Fraction(0.3)
}
fn default_wall_thickness() -> Positive {
    Positive(0.1)
}
fn default_glass_thickness() -> Positive {
    Positive(0.006)
}
fn default_gap() -> Positive {
    Positive(0.016)
}
fn default_frame_depth() -> Positive {
    Positive(0.06)
}
fn default_glazing() -> u8 {
    1
}
fn default_segments() -> u32 {
    24
}
fn zero() -> Finite {
    Finite(0.0)
}

/// One object of a scene, as written in code or in a scene file (`kind = "..."`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectSpec {
    /// An axis-aligned (then yawed) box: furniture, doors, floor and ceiling slabs.
    Box {
        /// Centre (x, y, z), m.
        center: [Finite; 3],
        /// Full size (x, y, z), m, each > 0.
        size: [Positive; 3],
        /// Rotation about +z, degrees counter-clockwise.
        #[serde(default = "zero")]
        yaw_deg: Finite,
        #[serde(default)]
        material: MaterialKind,
        /// Diffuse reflectivity in [0, 1] (0.5 grey, 0.9 white paper).
        #[serde(default = "default_reflectivity")]
        reflectivity: Fraction,
    },
    /// A vertical wall segment from `from` to `to` (x, y), standing on `base`.
    Wall {
        from: [Finite; 2],
        to: [Finite; 2],
        height: Positive,
        #[serde(default = "default_wall_thickness")]
        thickness: Positive,
        #[serde(default = "zero")]
        base: Finite,
        #[serde(default)]
        material: MaterialKind,
        #[serde(default = "default_reflectivity")]
        reflectivity: Fraction,
    },
    /// A vertical cylinder (pillar, bin, pole).
    Cylinder {
        /// Axis position (x, y), m.
        center: [Finite; 2],
        radius: Positive,
        height: Positive,
        #[serde(default = "zero")]
        base: Finite,
        #[serde(default = "metal")]
        material: MaterialKind,
        #[serde(default = "default_metal_reflectivity")]
        reflectivity: Fraction,
    },
    /// A flat vertical glass pane from `from` to `to` (x, y). `glazing` 2 = double glazing: two
    /// sheets `gap` apart (the second one behind, on the left of from → to). `frame` = width of a
    /// metal frame bar around the pane (omit for frameless glass).
    Pane {
        from: [Finite; 2],
        to: [Finite; 2],
        height: Positive,
        #[serde(default = "zero")]
        base: Finite,
        #[serde(default = "default_glass_thickness")]
        thickness: Positive,
        #[serde(default = "default_glazing")]
        glazing: u8,
        #[serde(default = "default_gap")]
        gap: Positive,
        #[serde(default)]
        frame: Option<Positive>,
        #[serde(default = "default_frame_depth")]
        frame_depth: Positive,
        #[serde(default = "default_metal_reflectivity")]
        frame_reflectivity: Fraction,
    },
    /// A curved frameless sheet (glass or acrylic): an arc of a vertical cylinder of `radius`
    /// about `center`, from `start_deg` to `end_deg` (counter-clockwise from +x), built from
    /// `segments` flat facets that share one pane id.
    CurvedPane {
        center: [Finite; 2],
        radius: Positive,
        start_deg: Finite,
        end_deg: Finite,
        height: Positive,
        #[serde(default = "zero")]
        base: Finite,
        #[serde(default = "default_glass_thickness")]
        thickness: Positive,
        #[serde(default = "default_segments")]
        segments: u32,
    },
}

fn metal() -> MaterialKind {
    MaterialKind::Metal
}

/// A primitive of the compiled scene (world frame, f64).
#[derive(Debug, Clone, PartialEq)]
pub enum Primitive {
    /// Box: centre, half extents (along its own axes), yaw about +z (radians).
    Cuboid { center: [f64; 3], half: [f64; 3], yaw: f64 },
    /// Vertical cylinder: axis (x, y), z range, radius.
    Cylinder { center: [f64; 2], z0: f64, z1: f64, radius: f64 },
}

/// A compiled object: one primitive with its material.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub primitive: Primitive,
    pub material: MaterialKind,
    /// Diffuse reflectivity in [0, 1].
    pub reflectivity: f64,
    /// Glass pane id (≥ 0) for glass, −1 otherwise.
    pub pane_id: i16,
}

/// The sensor's default mounting pose in a scene and an optional straight path for trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorMount {
    /// Sensor origin (x, y, z), m.
    pub position: [Finite; 3],
    /// Heading, degrees counter-clockwise from +x.
    #[serde(default = "zero")]
    pub yaw_deg: Finite,
}

impl Default for SensorMount {
    fn default() -> Self {
        SensorMount { position: [Finite(0.0), Finite(0.0), Finite(0.9)], yaw_deg: Finite(0.0) }
    }
}

/// A straight constant-speed path of the sensor (for the default trajectory of a scene).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// End position (x, y, z) of the path; it starts at the sensor mount.
    pub to: [Finite; 3],
    /// Speed, m/s.
    pub speed_mps: Positive,
}

/// A whole scene as written in a scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub sensor: SensorMount,
    #[serde(default)]
    pub path: Option<PathSpec>,
    #[serde(default, rename = "object")]
    pub objects: Vec<ObjectSpec>,
}

/// A compiled scene: objects ready for ray casting, the sensor mount and the pane count.
#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub objects: Vec<Object>,
    pub sensor: SensorMount,
    pub path: Option<PathSpec>,
    /// The specs the scene was built from (kept so a scene can be written back to a file).
    pub specs: Vec<ObjectSpec>,
    panes: i16,
}

impl Scene {
    /// An empty scene with the sensor at (0, 0, 0.9 m) facing +x.
    pub fn new(name: impl Into<String>) -> Scene {
        Scene {
            name: name.into(),
            objects: Vec::new(),
            sensor: SensorMount::default(),
            path: None,
            specs: Vec::new(),
            panes: 0,
        }
    }

    /// Build a scene from its spec; every object is checked (see [`Scene::add`]).
    pub fn from_spec(spec: &SceneSpec) -> Result<Scene> {
        let mut s = Scene::new(spec.name.clone());
        for (i, c) in spec.sensor.position.iter().enumerate() {
            c.check(&format!("sensor.position[{i}]"))?;
        }
        spec.sensor.yaw_deg.check("sensor.yaw_deg")?;
        s.sensor = spec.sensor;
        s.path = spec.path;
        for (i, o) in spec.objects.iter().enumerate() {
            s.add(o.clone()).map_err(|e| match e {
                Error::Input(m) => Error::Input(format!("object[{i}]: {m}")),
                other => other,
            })?;
        }
        Ok(s)
    }

    /// The spec of this scene (objects in insertion order).
    pub fn to_spec(&self) -> SceneSpec {
        SceneSpec {
            name: self.name.clone(),
            sensor: self.sensor,
            path: self.path,
            objects: self.specs.clone(),
        }
    }

    /// Number of glass panes (pane ids run 0..panes).
    pub fn pane_count(&self) -> usize {
        self.panes as usize
    }

    /// Add one object; returns its pane id for glass (−1 otherwise). Checks every value (sizes
    /// positive, reflectivities in [0, 1], glazing 1 or 2, segments 1..=1024, a pane or wall of
    /// non-zero length) and fails with [`Error::Input`] naming the field; the scene is
    /// unchanged on error.
    pub fn add(&mut self, spec: ObjectSpec) -> Result<i16> {
        let mut out = Vec::new();
        let pane = compile(&spec, self.panes, &mut out)?;
        if pane >= 0 {
            self.panes = self
                .panes
                .checked_add(1)
                .ok_or_else(|| Error::input("panes", "at most 32767 glass panes", "more"))?;
        }
        self.objects.extend(out);
        self.specs.push(spec);
        Ok(pane)
    }
}

fn seg(from: &[Finite; 2], to: &[Finite; 2]) -> Result<([f64; 2], [f64; 2], f64, f64)> {
    let a = [from[0].check("from[0]")?, from[1].check("from[1]")?];
    let b = [to[0].check("to[0]")?, to[1].check("to[1]")?];
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    if len.is_nan() || len <= 1e-6 {
        return Err(Error::input(
            "to",
            "a point different from `from` (a segment of non-zero length)",
            format!("{b:?}"),
        ));
    }
    Ok((a, b, len, (b[1] - a[1]).atan2(b[0] - a[0])))
}

fn check_all(v: &[Positive], what: &str) -> Result<Vec<f64>> {
    v.iter().enumerate().map(|(i, p)| p.check(&format!("{what}[{i}]"))).collect()
}

#[allow(clippy::too_many_arguments)]
/// A thin vertical slab along a segment, `offset` to the left of it (m), `depth` thick.
fn slab(
    a: [f64; 2],
    len: f64,
    yaw: f64,
    along0: f64,
    along1: f64,
    offset: f64,
    depth: f64,
    z0: f64,
    z1: f64,
) -> Primitive {
    let (s, c) = yaw.sin_cos();
    let mid = 0.5 * (along0 + along1);
    let cx = a[0] + c * mid - s * offset;
    let cy = a[1] + s * mid + c * offset;
    let _ = len;
    Primitive::Cuboid {
        center: [cx, cy, 0.5 * (z0 + z1)],
        half: [0.5 * (along1 - along0), 0.5 * depth, 0.5 * (z1 - z0)],
        yaw,
    }
}

fn compile(spec: &ObjectSpec, next_pane: i16, out: &mut Vec<Object>) -> Result<i16> {
    let opaque =
        |primitive, material, reflectivity| Object { primitive, material, reflectivity, pane_id: -1 };
    match spec {
        ObjectSpec::Box { center, size, yaw_deg, material, reflectivity } => {
            let c =
                [center[0].check("center[0]")?, center[1].check("center[1]")?, center[2].check("center[2]")?];
            let s = check_all(size, "size")?;
            let r = reflectivity.check("reflectivity")?;
            let pane = if *material == MaterialKind::Glass { next_pane } else { -1 };
            out.push(Object {
                primitive: Primitive::Cuboid {
                    center: c,
                    half: [0.5 * s[0], 0.5 * s[1], 0.5 * s[2]],
                    yaw: yaw_deg.check("yaw_deg")?.to_radians(),
                },
                material: *material,
                reflectivity: r,
                pane_id: pane,
            });
            Ok(pane)
        }
        ObjectSpec::Wall { from, to, height, thickness, base, material, reflectivity } => {
            let (a, _b, len, yaw) = seg(from, to)?;
            let h = height.check("height")?;
            let t = thickness.check("thickness")?;
            let z0 = base.check("base")?;
            let r = reflectivity.check("reflectivity")?;
            if *material == MaterialKind::Glass {
                return Err(Error::input(
                    "material",
                    "opaque or metal for a wall (use kind = \"pane\" for glass)",
                    "glass",
                ));
            }
            out.push(opaque(slab(a, len, yaw, 0.0, len, 0.0, t, z0, z0 + h), *material, r));
            Ok(-1)
        }
        ObjectSpec::Cylinder { center, radius, height, base, material, reflectivity } => {
            let c = [center[0].check("center[0]")?, center[1].check("center[1]")?];
            let rad = radius.check("radius")?;
            let h = height.check("height")?;
            let z0 = base.check("base")?;
            let r = reflectivity.check("reflectivity")?;
            let pane = if *material == MaterialKind::Glass { next_pane } else { -1 };
            out.push(Object {
                primitive: Primitive::Cylinder { center: c, z0, z1: z0 + h, radius: rad },
                material: *material,
                reflectivity: r,
                pane_id: pane,
            });
            Ok(pane)
        }
        ObjectSpec::Pane {
            from,
            to,
            height,
            base,
            thickness,
            glazing,
            gap,
            frame,
            frame_depth,
            frame_reflectivity,
        } => {
            let (a, _b, len, yaw) = seg(from, to)?;
            let h = height.check("height")?;
            let z0 = base.check("base")?;
            let t = thickness.check("thickness")?;
            let g = gap.check("gap")?;
            if !(1..=2).contains(glazing) {
                return Err(Error::input("glazing", "1 (single) or 2 (double glazing)", glazing));
            }
            let fr = frame_reflectivity.check("frame_reflectivity")?;
            let mut parts = Vec::new();
            let (mut l0, mut l1, mut zb, mut zt) = (0.0, len, z0, z0 + h);
            let unit_depth = if *glazing == 2 { 2.0 * t + g } else { t };
            if let Some(w) = frame {
                let w = w.check("frame")?;
                let d = frame_depth.check("frame_depth")?.max(unit_depth + 0.002);
                if 2.0 * w >= len.min(h) {
                    return Err(Error::input(
                        "frame",
                        format!("less than half the pane's width and height ({:.3} m)", 0.5 * len.min(h)),
                        w,
                    ));
                }
                let off = 0.5 * (unit_depth - t);
                // four bars: left, right, bottom, top
                for (s0, s1, b0, b1) in [
                    (0.0, w, z0, z0 + h),
                    (len - w, len, z0, z0 + h),
                    (w, len - w, z0, z0 + w),
                    (w, len - w, z0 + h - w, z0 + h),
                ] {
                    parts.push(opaque(slab(a, len, yaw, s0, s1, off, d, b0, b1), MaterialKind::Metal, fr));
                }
                l0 = w;
                l1 = len - w;
                zb = z0 + w;
                zt = z0 + h - w;
            }
            for k in 0..*glazing {
                let off = k as f64 * (t + g);
                parts.push(Object {
                    primitive: slab(a, len, yaw, l0, l1, off, t, zb, zt),
                    material: MaterialKind::Glass,
                    reflectivity: 0.0,
                    pane_id: next_pane,
                });
            }
            out.extend(parts);
            Ok(next_pane)
        }
        ObjectSpec::CurvedPane { center, radius, start_deg, end_deg, height, base, thickness, segments } => {
            let c = [center[0].check("center[0]")?, center[1].check("center[1]")?];
            let rad = radius.check("radius")?;
            let a0 = start_deg.check("start_deg")?.to_radians();
            let a1 = end_deg.check("end_deg")?.to_radians();
            let h = height.check("height")?;
            let z0 = base.check("base")?;
            let t = thickness.check("thickness")?;
            if !(1..=1024).contains(segments) {
                return Err(Error::input("segments", "1..=1024", segments));
            }
            if !(a1 > a0 && a1 - a0 <= std::f64::consts::TAU) {
                return Err(Error::input("end_deg", "greater than start_deg, by at most 360°", end_deg.0));
            }
            let n = *segments as usize;
            for i in 0..n {
                let t0 = a0 + (a1 - a0) * i as f64 / n as f64;
                let t1 = a0 + (a1 - a0) * (i + 1) as f64 / n as f64;
                let p0 = [c[0] + rad * t0.cos(), c[1] + rad * t0.sin()];
                let p1 = [c[0] + rad * t1.cos(), c[1] + rad * t1.sin()];
                let len = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
                let yaw = (p1[1] - p0[1]).atan2(p1[0] - p0[0]);
                // facets overlap slightly so no beam slips between two of them
                let e = 0.25 * t;
                out.push(Object {
                    primitive: slab(p0, len, yaw, -e, len + e, 0.0, t, z0, z0 + h),
                    material: MaterialKind::Glass,
                    reflectivity: 0.0,
                    pane_id: next_pane,
                });
            }
            Ok(next_pane)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_values_name_the_field() {
        let mut s = Scene::new("t");
        let e = s
            .add(ObjectSpec::Pane {
                from: [Finite(0.0), Finite(0.0)],
                to: [Finite(1.0), Finite(0.0)],
                height: Positive(2.0),
                base: Finite(0.0),
                thickness: Positive(0.006),
                glazing: 3,
                gap: Positive(0.016),
                frame: None,
                frame_depth: Positive(0.06),
                frame_reflectivity: Fraction(0.3),
            })
            .unwrap_err();
        assert!(e.to_string().contains("glazing"), "{e}");
        let e = s
            .add(ObjectSpec::Box {
                center: [Finite(0.0); 3],
                size: [Positive(1.0), Positive(-1.0), Positive(1.0)],
                yaw_deg: Finite(0.0),
                material: MaterialKind::Opaque,
                reflectivity: Fraction(0.5),
            })
            .unwrap_err();
        assert!(e.to_string().contains("size[1]"), "{e}");
        assert!(s.objects.is_empty() && s.pane_count() == 0);
    }
}
