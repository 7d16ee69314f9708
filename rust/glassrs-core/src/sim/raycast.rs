//! Ray casting against a compiled scene with parry3d. parry3d works in f32 with its own
//! glam-based math types; they stay inside this module: callers pass and get plain arrays.

use parry3d::math::{Pose, Rot3, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{Cuboid, Cylinder};

use super::scene::{MaterialKind, Primitive, Scene};

#[derive(Debug, Clone)]
enum Shape {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
}

/// One object ready for ray casting.
#[derive(Debug, Clone)]
pub struct RtObject {
    shape: Shape,
    pose: Pose,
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
    c: [f64; 2],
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
        let cm = self.c[1].atan2(self.c[0]);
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
                let (shape, pose, thickness) = match o.primitive {
                    Primitive::Cuboid { center, half, yaw } => (
                        Shape::Cuboid(Cuboid::new(Vector::new(
                            half[0] as f32,
                            half[1] as f32,
                            half[2] as f32,
                        ))),
                        Pose::from_parts(
                            Vector::new(center[0] as f32, center[1] as f32, center[2] as f32),
                            Rot3::from_rotation_z(yaw as f32),
                        ),
                        2.0 * half[1],
                    ),
                    Primitive::Cylinder { center, z0, z1, radius } => (
                        Shape::Cylinder(Cylinder::new(0.5 * (z1 - z0) as f32, radius as f32)),
                        // parry's cylinder axis is +y: turn it onto +z
                        Pose::from_parts(
                            Vector::new(center[0] as f32, center[1] as f32, (0.5 * (z0 + z1)) as f32),
                            Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2),
                        ),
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
                let pad = 1e-4;
                RtObject {
                    shape,
                    pose,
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
                    return Span { all: true, c: [1.0, 0.0], half: 0.0 };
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
                Span { all: false, c, half: half + 1e-3 }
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
        let ray = Ray::new(Vector::new(o[0], o[1], o[2]), Vector::new(d[0], d[1], d[2]));
        let mut best = max_t as f32;
        let mut hit: Option<(usize, f32, Vector)> = None;
        for &ci in candidates {
            let i = ci as usize;
            if Some(i) == skip {
                continue;
            }
            let ob = &self.objects[i];
            // slab test against the world AABB
            let mut t0 = 0.0f32;
            let mut t1 = best;
            let mut miss = false;
            for k in 0..3 {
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
            let r = match &ob.shape {
                Shape::Cuboid(s) => s.cast_ray_and_get_normal(&ob.pose, &ray, best, false),
                Shape::Cylinder(s) => s.cast_ray_and_get_normal(&ob.pose, &ray, best, false),
            };
            if let Some(ri) = r {
                if ri.time_of_impact > 1e-5 && ri.time_of_impact <= best {
                    best = ri.time_of_impact;
                    hit = Some((i, ri.time_of_impact, ri.normal));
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
