//! Ray casting against a compiled scene with parry3d. parry3d works in f32 with its own
//! glam-based math types; they stay inside this module: callers pass and get plain arrays.

use parry3d::math::Vector;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::Cuboid;

use super::scene::{MaterialKind, Primitive, Scene};

/// Shapes in their local frame. Every primitive is yawed about +z only, so the world → local
/// transform is a translation and a 2-D rotation (cos, sin of −yaw).
#[derive(Debug, Clone)]
enum Shape {
    /// parry3d cuboid, centred at the origin of its local frame.
    Cuboid(Cuboid),
    /// Vertical cylinder: radius, half height (closed form: parry3d casts cylinders by GJK).
    Cylinder { radius: f32, half_h: f32 },
}

/// One object ready for ray casting.
#[derive(Debug, Clone)]
pub struct RtObject {
    shape: Shape,
    /// Local frame: centre and (cos, sin) of the yaw.
    center: [f32; 3],
    cs: [f32; 2],
    /// Exact bounds of an axis-aligned (yaw 0) cuboid: its ray cast is the slab test itself.
    aligned: Option<([f32; 3], [f32; 3])>,
    /// World AABB.
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub material: MaterialKind,
    pub reflectivity: f64,
    pub pane_id: i16,
    /// Sheet thickness (glass), m.
    pub thickness: f64,
}

/// A hit: object index, distance along the (unit) ray, unit normal facing the ray's origin.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub object: usize,
    pub t: f64,
    pub normal: [f64; 3],
}

/// The scene compiled for ray casting.
#[derive(Debug, Clone)]
pub struct Tracer {
    pub objects: Vec<RtObject>,
}

/// Angular extent in the xy plane of an object seen from a point: `all` or a centre direction
/// and the cosine of the half-angle.
#[derive(Debug, Clone, Copy)]
pub struct Span {
    all: bool,
    /// centre azimuth (radians) and half-width
    cm: f64,
    half: f64,
}

impl Span {
    /// Does the xy azimuth interval [lo, hi] (radians, lo ≤ hi, width < π) meet this span?
    pub fn meets(&self, lo: f64, hi: f64) -> bool {
        if self.all {
            return true;
        }
        let mid = 0.5 * (lo + hi);
        let w = 0.5 * (hi - lo);
        let cm = self.cm;
        let mut d = (mid - cm).rem_euclid(std::f64::consts::TAU);
        if d > std::f64::consts::PI {
            d = std::f64::consts::TAU - d;
        }
        d <= self.half + w
    }
}

impl Tracer {
    /// Compile the scene's objects into parry shapes.
    pub fn new(scene: &Scene) -> Tracer {
        let objects = scene
            .objects
            .iter()
            .map(|o| {
                let (shape, center, cs, thickness) = match o.primitive {
                    Primitive::Cuboid { center, half, yaw } => (
                        Shape::Cuboid(Cuboid::new(Vector::new(
                            half[0] as f32,
                            half[1] as f32,
                            half[2] as f32,
                        ))),
                        [center[0] as f32, center[1] as f32, center[2] as f32],
                        [yaw.cos() as f32, yaw.sin() as f32],
                        2.0 * half[1],
                    ),
                    Primitive::Cylinder { center, z0, z1, radius } => (
                        Shape::Cylinder { radius: radius as f32, half_h: (0.5 * (z1 - z0)) as f32 },
                        [center[0] as f32, center[1] as f32, (0.5 * (z0 + z1)) as f32],
                        [1.0, 0.0],
                        2.0 * radius,
                    ),
                };
                let (min, max) = match o.primitive {
                    Primitive::Cuboid { center, half, yaw } => {
                        let (s, c) = yaw.sin_cos();
                        let ex = (c * half[0]).abs() + (s * half[1]).abs();
                        let ey = (s * half[0]).abs() + (c * half[1]).abs();
                        (
                            [(center[0] - ex), (center[1] - ey), (center[2] - half[2])],
                            [(center[0] + ex), (center[1] + ey), (center[2] + half[2])],
                        )
                    }
                    Primitive::Cylinder { center, z0, z1, radius } => (
                        [center[0] - radius, center[1] - radius, z0],
                        [center[0] + radius, center[1] + radius, z1],
                    ),
                };
                let aligned = match o.primitive {
                    Primitive::Cuboid { yaw: 0.0, .. } => Some((
                        [min[0] as f32, min[1] as f32, min[2] as f32],
                        [max[0] as f32, max[1] as f32, max[2] as f32],
                    )),
                    _ => None,
                };
                let pad = 1e-4;
                RtObject {
                    shape,
                    center,
                    cs,
                    aligned,
                    min: [(min[0] - pad) as f32, (min[1] - pad) as f32, (min[2] - pad) as f32],
                    max: [(max[0] + pad) as f32, (max[1] + pad) as f32, (max[2] + pad) as f32],
                    material: o.material,
                    reflectivity: o.reflectivity,
                    pane_id: o.pane_id,
                    thickness,
                }
            })
            .collect();
        Tracer { objects }
    }

    /// The xy angular span of every object as seen from `origin`.
    pub fn spans(&self, origin: [f64; 3]) -> Vec<Span> {
        self.objects
            .iter()
            .map(|o| {
                let (x0, y0) = (o.min[0] as f64 - origin[0], o.min[1] as f64 - origin[1]);
                let (x1, y1) = (o.max[0] as f64 - origin[0], o.max[1] as f64 - origin[1]);
                let inside = x0 <= 1e-3 && x1 >= -1e-3 && y0 <= 1e-3 && y1 >= -1e-3;
                if inside {
                    return Span { all: true, cm: 0.0, half: 0.0 };
                }
                let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
                let cn = (cx * cx + cy * cy).sqrt();
                let c = [cx / cn, cy / cn];
                let mut half: f64 = 0.0;
                for (x, y) in [(x0, y0), (x0, y1), (x1, y0), (x1, y1)] {
                    let n = (x * x + y * y).sqrt();
                    let cosang = ((x * c[0] + y * c[1]) / n).clamp(-1.0, 1.0);
                    half = half.max(cosang.acos());
                }
                Span { all: false, cm: c[1].atan2(c[0]), half: half + 1e-3 }
            })
            .collect()
    }

    /// The nearest hit along the ray `origin + t·dir` (unit `dir`), t in (0, max_t], among
    /// `candidates`, skipping object `skip`.
    pub fn nearest(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        max_t: f64,
        candidates: &[u32],
        skip: Option<usize>,
    ) -> Option<Hit> {
        let o = [origin[0] as f32, origin[1] as f32, origin[2] as f32];
        let d = [dir[0] as f32, dir[1] as f32, dir[2] as f32];
        let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
        let mut best = max_t as f32;
        let mut hit: Option<(usize, f32, Vector)> = None;
        for &ci in candidates {
            let i = ci as usize;
            if Some(i) == skip {
                continue;
            }
            let ob = &self.objects[i];
            if let Some((mn, mx)) = &ob.aligned {
                if let Some((t, n)) = slab_hit(o, d, inv, mn, mx, best) {
                    if t > 1e-5 && t <= best {
                        best = t;
                        hit = Some((i, t, Vector::new(n[0], n[1], n[2])));
                    }
                }
                continue;
            }
            // slab test against the world AABB
            let mut t0 = 0.0f32;
            let mut t1 = best;
            let mut miss = false;
            // z first: it rejects floor and ceiling slabs at once
            for k in [2, 0, 1] {
                let a = (ob.min[k] - o[k]) * inv[k];
                let b = (ob.max[k] - o[k]) * inv[k];
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                // NaN (ray parallel and on a slab face) keeps the bounds unchanged
                if lo > t0 {
                    t0 = lo;
                }
                if hi < t1 {
                    t1 = hi;
                }
                if t0 > t1 {
                    miss = true;
                    break;
                }
            }
            if miss {
                continue;
            }
            // world → local: translate, rotate by −yaw about z
            let (c, sn) = (ob.cs[0], ob.cs[1]);
            let (px, py, pz) = (o[0] - ob.center[0], o[1] - ob.center[1], o[2] - ob.center[2]);
            let lo = [c * px + sn * py, -sn * px + c * py, pz];
            let ld = [c * d[0] + sn * d[1], -sn * d[0] + c * d[1], d[2]];
            let r = match &ob.shape {
                Shape::Cuboid(s) => {
                    let ray = Ray::new(Vector::new(lo[0], lo[1], lo[2]), Vector::new(ld[0], ld[1], ld[2]));
                    s.cast_local_ray_and_get_normal(&ray, best, false)
                        .map(|ri| (ri.time_of_impact, [ri.normal.x, ri.normal.y, ri.normal.z]))
                }
                Shape::Cylinder { radius, half_h } => cylinder_hit(lo, ld, *radius, *half_h, best),
            };
            if let Some((toi, ln)) = r {
                if toi > 1e-5 && toi <= best {
                    best = toi;
                    // local → world normal: rotate by +yaw
                    let wn = Vector::new(c * ln[0] - sn * ln[1], sn * ln[0] + c * ln[1], ln[2]);
                    hit = Some((i, toi, wn));
                }
            }
        }
        hit.map(|(i, t, n)| {
            let mut nn = [n.x as f64, n.y as f64, n.z as f64];
            let len = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
            if len > 0.0 {
                nn = [nn[0] / len, nn[1] / len, nn[2] / len];
            }
            if nn[0] * dir[0] + nn[1] * dir[1] + nn[2] * dir[2] > 0.0 {
                nn = [-nn[0], -nn[1], -nn[2]];
            }
            Hit { object: i, t: t as f64, normal: nn }
        })
    }
}

/// First intersection (t in (0, max_t]) of the ray o + t·d with the surface of a vertical
/// cylinder of radius r spanning z ∈ [−h, h] about the local origin, with the outward normal.
/// Solved in closed form: the side (a quadratic in the xy plane) and the two caps.
fn cylinder_hit(o: [f32; 3], d: [f32; 3], r: f32, h: f32, max_t: f32) -> Option<(f32, [f32; 3])> {
    let mut best: Option<(f32, [f32; 3])> = None;
    let mut take = |t: f32, n: [f32; 3]| {
        if t > 0.0 && t <= max_t && best.map_or(true, |(b, _)| t < b) {
            best = Some((t, n));
        }
    };
    let a = d[0] * d[0] + d[1] * d[1];
    if a > 1e-12 {
        let b = o[0] * d[0] + o[1] * d[1];
        let c = o[0] * o[0] + o[1] * o[1] - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-b - sq) / a, (-b + sq) / a] {
                let z = o[2] + t * d[2];
                if z.abs() <= h {
                    let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
                    take(t, [x / r, y / r, 0.0]);
                }
            }
        }
    }
    if d[2].abs() > 1e-12 {
        for (zc, nz) in [(h, 1.0f32), (-h, -1.0)] {
            let t = (zc - o[2]) / d[2];
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            if x * x + y * y <= r * r {
                take(t, [0.0, 0.0, nz]);
            }
        }
    }
    best
}

/// Exact ray–box intersection of an axis-aligned box (slab test): the entry point, or the exit
/// point when the origin is inside; with the normal of the face crossed (pointing out of the box).
#[inline]
fn slab_hit(
    o: [f32; 3],
    d: [f32; 3],
    inv: [f32; 3],
    mn: &[f32; 3],
    mx: &[f32; 3],
    max_t: f32,
) -> Option<(f32, [f32; 3])> {
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    let (mut k0, mut k1) = (0usize, 0usize);
    for k in [2, 0, 1] {
        if d[k] == 0.0 {
            if o[k] < mn[k] || o[k] > mx[k] {
                return None;
            }
            continue;
        }
        let a = (mn[k] - o[k]) * inv[k];
        let b = (mx[k] - o[k]) * inv[k];
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        if lo > t0 {
            t0 = lo;
            k0 = k;
        }
        if hi < t1 {
            t1 = hi;
            k1 = k;
        }
    }
    if t0 > t1 || t1 <= 0.0 {
        return None;
    }
    let (t, k, sign) = if t0 > 0.0 { (t0, k0, -d[k0].signum()) } else { (t1, k1, d[k1].signum()) };
    if t > max_t {
        return None;
    }
    let mut n = [0.0f32; 3];
    n[k] = sign;
    Some((t, n))
}
