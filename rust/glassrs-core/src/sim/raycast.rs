//! Ray casting against a compiled scene. Every primitive is yawed about +z only, so the world →
//! local transform is a translation and a 2-D rotation. Boxes, and the bounding boxes of vertical
//! cylinders, are cast by an exact slab test in their own frame, [`LANES`] objects at a time on a
//! structure-of-arrays copy ([`Candidates`]: a loop the compiler turns into vector instructions);
//! a cylinder whose box the ray meets is then solved in closed form. f32 inside this module;
//! callers pass and get plain arrays. parry3d's cuboid and cylinder casts are the reference in
//! the tests below.

use super::scene::{MaterialKind, Primitive, Scene};

/// Objects per group of the structure-of-arrays slab test.
pub const LANES: usize = 8;

/// One object ready for ray casting.
#[derive(Debug, Clone)]
pub struct RtObject {
    /// Local frame: centre and (cos, sin) of the yaw.
    center: [f32; 3],
    cs: [f32; 2],
    /// Half extents of the box (of the bounding box for a cylinder), along its own axes.
    half: [f32; 3],
    /// Radius of a vertical cylinder (its half height is `half[2]`); None for a box.
    radius: Option<f32>,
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

/// Up to [`LANES`] objects, structure of arrays. Unused lanes have NaN extents: their slab test
/// gives an infinite distance.
#[derive(Debug, Clone, Copy)]
struct Group {
    center: [[f32; LANES]; 3],
    cs: [[f32; LANES]; 2],
    half: [[f32; LANES]; 3],
    id: [u32; LANES],
    /// 1 for a cylinder (its slab test only bounds it), 0 for a box.
    cylinder: [u32; LANES],
    /// Any cylinder among the lanes?
    any_cylinder: bool,
    /// Smallest distance bound of the group's objects.
    dmin: f32,
}

impl Group {
    const EMPTY: Group = Group {
        center: [[0.0; LANES]; 3],
        cs: [[1.0; LANES], [0.0; LANES]],
        half: [[f32::NAN; LANES]; 3],
        id: [u32::MAX; LANES],
        cylinder: [0; LANES],
        any_cylinder: false,
        dmin: 0.0,
    };

    /// Per lane: the distance to a box's surface (its entry point, or its exit point from inside;
    /// ∞ for a miss, a cylinder or the `skip` object), and the distance to a cylinder's bounding
    /// box (∞ for a miss or a box).
    #[inline(always)]
    fn slab(&self, o: [f32; 3], d: [f32; 3], inv_z: f32, skip: u32) -> ([f32; LANES], [f32; LANES]) {
        let mut boxes = [0.0f32; LANES];
        let mut cylinders = [0.0f32; LANES];
        for l in 0..LANES {
            let c = [self.center[0][l], self.center[1][l], self.center[2][l]];
            let h = [self.half[0][l], self.half[1][l], self.half[2][l]];
            let (a, b) = local_slab(o, d, inv_z, c, [self.cs[0][l], self.cs[1][l]], h);
            // `&`, not `&&`: no branches, so the loop runs on vector lanes
            let met = (a <= b) & (b > 0.0) & (self.id[l] != skip);
            let t = if a > 0.0 { a } else { b };
            let cyl = self.cylinder[l] != 0;
            boxes[l] = if met & !cyl & (t > 1e-5) { t } else { f32::INFINITY };
            cylinders[l] = if met & cyl { a } else { f32::INFINITY };
        }
        (boxes, cylinders)
    }
}

/// The slab test of the ray o + t·d against a box (centre `c`, yaw (cos, sin) `cs`, half
/// extents `h`) in the box's frame: entry and exit distances. A ray parallel to a slab leaves
/// the bounds unchanged inside it (±∞ from the division) and misses outside it.
#[inline(always)]
fn local_slab(o: [f32; 3], d: [f32; 3], inv_z: f32, c: [f32; 3], cs: [f32; 2], h: [f32; 3]) -> (f32, f32) {
    let (co, sn) = (cs[0], cs[1]);
    let (px, py) = (o[0] - c[0], o[1] - c[1]);
    let lo = [co * px + sn * py, -sn * px + co * py, o[2] - c[2]];
    let inv = [1.0 / (co * d[0] + sn * d[1]), 1.0 / (-sn * d[0] + co * d[1]), inv_z];
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    for k in 0..3 {
        let a = (-h[k] - lo[k]) * inv[k];
        let b = (h[k] - lo[k]) * inv[k];
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        // a NaN (a ray in a face's plane) keeps the bounds unchanged
        t0 = if near > t0 { near } else { t0 };
        t1 = if far < t1 { far } else { t1 };
    }
    (t0, t1)
}

/// Objects to cast rays against, grouped for the slab test; built by
/// [`Tracer::fill_candidates`].
#[derive(Debug, Clone, Default)]
pub struct Candidates {
    groups: Vec<Group>,
}

/// The scene compiled for ray casting.
#[derive(Debug, Clone)]
pub struct Tracer {
    pub objects: Vec<RtObject>,
    /// Every object (for rays that leave a beam's sector).
    all: Candidates,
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
        // angular distance in [0, π] without fmod: both angles are within a few turns of 0
        let mut d = (mid - cm).abs();
        let mut k = 0;
        while d > std::f64::consts::PI && k < 8 {
            d = (d - std::f64::consts::TAU).abs();
            k += 1;
        }
        if d > std::f64::consts::PI {
            d = (mid - cm).rem_euclid(std::f64::consts::TAU);
            if d > std::f64::consts::PI {
                d = std::f64::consts::TAU - d;
            }
        }
        d <= self.half + w
    }
}

impl Tracer {
    /// Compile the scene's objects.
    pub fn new(scene: &Scene) -> Tracer {
        let objects: Vec<RtObject> = scene
            .objects
            .iter()
            .map(|o| {
                let (center, yaw, half, radius, thickness) = match o.primitive {
                    Primitive::Cuboid { center, half, yaw } => (center, yaw, half, None, 2.0 * half[1]),
                    Primitive::Cylinder { center, z0, z1, radius } => (
                        [center[0], center[1], 0.5 * (z0 + z1)],
                        0.0,
                        [radius, radius, 0.5 * (z1 - z0)],
                        Some(radius as f32),
                        2.0 * radius,
                    ),
                };
                let (s, c) = yaw.sin_cos();
                let ex = (c * half[0]).abs() + (s * half[1]).abs();
                let ey = (s * half[0]).abs() + (c * half[1]).abs();
                let ext = [ex, ey, half[2]];
                let pad = 1e-4;
                RtObject {
                    center: center.map(|v| v as f32),
                    cs: [c as f32, s as f32],
                    half: half.map(|v| v as f32),
                    radius,
                    min: [0, 1, 2].map(|k| (center[k] - ext[k] - pad) as f32),
                    max: [0, 1, 2].map(|k| (center[k] + ext[k] + pad) as f32),
                    material: o.material,
                    reflectivity: o.reflectivity,
                    pane_id: o.pane_id,
                    thickness,
                }
            })
            .collect();
        let mut t = Tracer { objects, all: Candidates::default() };
        let mut ids: Vec<u32> = (0..t.objects.len() as u32).collect();
        let mut all = Candidates::default();
        t.fill_candidates(&mut ids, None, &mut all);
        t.all = all;
        t
    }

    /// Every object as candidates.
    pub fn all(&self) -> &Candidates {
        &self.all
    }

    /// Group the objects `ids` into `out` (its buffer reused). With `dmin` (from
    /// [`Tracer::min_distances`] of a point P) the ids are first sorted nearest first, so a
    /// cast from near P stops at the first group that cannot hold a nearer hit.
    pub fn fill_candidates(&self, ids: &mut [u32], dmin: Option<&[f32]>, out: &mut Candidates) {
        if let Some(dm) = dmin {
            ids.sort_by(|&a, &b| dm[a as usize].total_cmp(&dm[b as usize]));
        }
        out.groups.clear();
        for chunk in ids.chunks(LANES) {
            let mut g = Group::EMPTY;
            for (l, &id) in chunk.iter().enumerate() {
                let o = &self.objects[id as usize];
                for k in 0..3 {
                    g.center[k][l] = o.center[k];
                    g.half[k][l] = o.half[k];
                }
                g.cs[0][l] = o.cs[0];
                g.cs[1][l] = o.cs[1];
                g.id[l] = id;
                g.cylinder[l] = u32::from(o.radius.is_some());
                g.any_cylinder |= o.radius.is_some();
            }
            g.dmin = dmin.map_or(0.0, |dm| dm[chunk[0] as usize]);
            out.groups.push(g);
        }
    }

    /// The candidates `ids`, grouped (see [`Tracer::fill_candidates`]).
    pub fn candidates(&self, ids: &mut [u32], dmin: Option<&[f32]>) -> Candidates {
        let mut c = Candidates::default();
        self.fill_candidates(ids, dmin, &mut c);
        c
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
        candidates: &Candidates,
        skip: Option<usize>,
    ) -> Option<Hit> {
        self.nearest_in(origin, dir, max_t, candidates, skip, 0.0)
    }

    /// Distance from `origin` to every object's AABB, less a small slack: a lower bound of the
    /// distance along any ray from `origin` to the object.
    pub fn min_distances(&self, origin: [f64; 3]) -> Vec<f32> {
        self.objects
            .iter()
            .map(|o| {
                let mut d2 = 0.0f64;
                for (k, &ok) in origin.iter().enumerate() {
                    let e = (o.min[k] as f64 - ok).max(ok - o.max[k] as f64).max(0.0);
                    d2 += e * e;
                }
                (d2.sqrt() - 1e-3).max(0.0) as f32
            })
            .collect()
    }

    /// [`Tracer::nearest`] from a point no farther than `travelled` from the point P the
    /// candidates' distance bounds were measured from (0 for a cast from P itself).
    pub fn nearest_in(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        max_t: f64,
        candidates: &Candidates,
        skip: Option<usize>,
        travelled: f64,
    ) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { self.nearest_avx2(origin, dir, max_t, candidates, skip, travelled) };
        }
        self.nearest_body(origin, dir, max_t, candidates, skip, travelled)
    }

    /// [`Tracer::nearest_in`] compiled for AVX2: a group's eight lanes in one register.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn nearest_avx2(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        max_t: f64,
        candidates: &Candidates,
        skip: Option<usize>,
        travelled: f64,
    ) -> Option<Hit> {
        self.nearest_body(origin, dir, max_t, candidates, skip, travelled)
    }

    #[inline(always)]
    fn nearest_body(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        max_t: f64,
        candidates: &Candidates,
        skip: Option<usize>,
        travelled: f64,
    ) -> Option<Hit> {
        let o = [origin[0] as f32, origin[1] as f32, origin[2] as f32];
        let d = [dir[0] as f32, dir[1] as f32, dir[2] as f32];
        let inv_z = 1.0 / d[2];
        // finite, so that no unused lane (at ∞) is ever taken
        let mut best = (max_t as f32).min(f32::MAX);
        let skip = match skip {
            Some(s) => s as u32,
            None => u32::MAX,
        };
        // the object hit and, for a cylinder, its local normal
        let mut hit: Option<(usize, Option<[f32; 3]>)> = None;
        for g in &candidates.groups {
            if g.dmin as f64 - travelled > best as f64 {
                break;
            }
            let (boxes, cylinders) = g.slab(o, d, inv_z, skip);
            // the nearest box of the group by a tree of vector minima, then its lane (the last
            // of equal ones): one branch per group instead of one per lane
            let m = min_lane(boxes);
            if m <= best {
                best = m;
                let mut l = LANES - 1;
                while boxes[l] != m {
                    l -= 1;
                }
                hit = Some((g.id[l] as usize, None));
            }
            if !g.any_cylinder || min_lane(cylinders) > best {
                continue;
            }
            for (l, &t) in cylinders.iter().enumerate() {
                if t <= best {
                    let i = g.id[l] as usize;
                    let ob = &self.objects[i];
                    let lo = [o[0] - ob.center[0], o[1] - ob.center[1], o[2] - ob.center[2]];
                    let r = ob.radius.unwrap_or(0.0);
                    if let Some((t, n)) = cylinder_hit(lo, d, r, ob.half[2], best) {
                        if t > 1e-5 {
                            best = t;
                            hit = Some((i, Some(n)));
                        }
                    }
                }
            }
        }
        // (no closures here: they would not be compiled for the caller's instruction set)
        let (i, n) = hit?;
        // unit to f32 precision: a face normal turned by the yaw, or a cylinder's (x, y)/r
        let n = match n {
            Some(n) => n,
            None => self.objects[i].face_normal(o, d, best),
        };
        let nn = [n[0] as f64, n[1] as f64, n[2] as f64];
        let s = if nn[0] * dir[0] + nn[1] * dir[1] + nn[2] * dir[2] > 0.0 { -1.0 } else { 1.0 };
        Some(Hit { object: i, t: best as f64, normal: [s * nn[0], s * nn[1], s * nn[2]] })
    }
}

/// The smallest of `v` (no NaN among them), pairwise so that it runs on vector lanes.
#[inline(always)]
fn min_lane(v: [f32; LANES]) -> f32 {
    let mut w = v;
    let mut n = LANES / 2;
    while n > 0 {
        for l in 0..n {
            w[l] = if w[l + n] < w[l] { w[l + n] } else { w[l] };
        }
        n /= 2;
    }
    w[0]
}

impl RtObject {
    /// World normal, pointing out of the box, of the face at the point o + t·d of its surface:
    /// the local axis along which the point is nearest its face.
    #[inline(always)]
    fn face_normal(&self, o: [f32; 3], d: [f32; 3], t: f32) -> [f32; 3] {
        let (co, sn) = (self.cs[0], self.cs[1]);
        let p = [o[0] + t * d[0] - self.center[0], o[1] + t * d[1] - self.center[1]];
        let lp = [co * p[0] + sn * p[1], -sn * p[0] + co * p[1], o[2] + t * d[2] - self.center[2]];
        let e = [0, 1, 2].map(|k| lp[k].abs() - self.half[k]);
        // the axis of the largest e, the first on a tie; selected without branches (`&`)
        let x = (e[1] <= e[0]) & (e[2] <= e[0]);
        let y = !x & (e[2] <= e[1]);
        let z = !x & !y;
        let n = [(x, lp[0]), (y, lp[1]), (z, lp[2])].map(|(a, v)| if a { v.signum() } else { 0.0 });
        // local → world: rotate by +yaw
        [co * n[0] - sn * n[1], sn * n[0] + co * n[1], n[2]]
    }
}

/// First intersection (t in (0, max_t]) of the ray o + t·d with the surface of a vertical
/// cylinder of radius r spanning z ∈ [−h, h] about the local origin, with the outward normal.
/// Solved in closed form: the side (a quadratic in the xy plane) and the two caps.
fn cylinder_hit(o: [f32; 3], d: [f32; 3], r: f32, h: f32, max_t: f32) -> Option<(f32, [f32; 3])> {
    let mut best: Option<(f32, [f32; 3])> = None;
    let mut take = |t: f32, n: [f32; 3]| {
        if t > 0.0 && t <= max_t && best.is_none_or(|(b, _)| t < b) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::BeamRng;
    use crate::sim::scene::{Finite, Fraction, ObjectSpec, Positive};
    use parry3d::math::Vector;
    use parry3d::query::{Ray, RayCast};
    use parry3d::shape::{Cuboid, Cylinder};

    /// The grouped slab test (boxes) and the closed-form cylinder agree with parry3d's ray casts
    /// (time and normal), for yawed boxes and cylinders hit from outside and from inside.
    #[test]
    fn casts_match_parry() {
        let mut g = BeamRng::new(3, 0, 0);
        let mut hits = 0;
        for case in 0..40_000 {
            let h = [0.05 + g.uniform(), 0.01 + g.uniform(), 0.1 + g.uniform()];
            let c = [g.uniform() - 0.5, g.uniform() - 0.5, g.uniform() - 0.5];
            let yaw = 360.0 * g.uniform();
            let cylinder = case % 2 == 1;
            let mut s = Scene::new("t");
            let spec = if cylinder {
                ObjectSpec::Cylinder {
                    center: [Finite(c[0]), Finite(c[1])],
                    radius: Positive(h[0]),
                    height: Positive(2.0 * h[2]),
                    base: Finite(c[2] - h[2]),
                    material: MaterialKind::Metal,
                    reflectivity: Fraction(0.5),
                }
            } else {
                ObjectSpec::Box {
                    center: c.map(Finite),
                    size: h.map(|v| Positive(2.0 * v)),
                    yaw_deg: Finite(yaw),
                    material: MaterialKind::Opaque,
                    reflectivity: Fraction(0.5),
                }
            };
            s.add(spec).unwrap();
            let tracer = Tracer::new(&s);
            let o = [4.0 * g.uniform() - 2.0, 4.0 * g.uniform() - 2.0, 2.0 * g.uniform() - 1.0];
            let mut d = [g.normal(), g.normal(), g.normal()];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            d = d.map(|v| v / n);
            let ours = tracer.nearest(o, d, 10.0, tracer.all(), None);
            // the ray in the shape's frame (parry's cylinder axis is y: swap y and z)
            let (sy, cy) = if cylinder { (0.0, 1.0) } else { yaw.to_radians().sin_cos() };
            let p = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
            let lo = [cy * p[0] + sy * p[1], -sy * p[0] + cy * p[1], p[2]];
            let ld = [cy * d[0] + sy * d[1], -sy * d[0] + cy * d[1], d[2]];
            let v = |a: [f64; 3]| {
                if cylinder {
                    Vector::new(a[0] as f32, a[2] as f32, a[1] as f32)
                } else {
                    Vector::new(a[0] as f32, a[1] as f32, a[2] as f32)
                }
            };
            let ray = Ray::new(v(lo), v(ld));
            let theirs = if cylinder {
                Cylinder::new(h[2] as f32, h[0] as f32).cast_local_ray_and_get_normal(&ray, 10.0, false)
            } else {
                Cuboid::new(v(h)).cast_local_ray_and_get_normal(&ray, 10.0, false)
            };
            // is the ray's point at t on an edge of the shape (where the face is ambiguous)?
            let on_edge = |t: f32, tol: f32| {
                let q = [0, 1, 2].map(|k| lo[k] as f32 + t * ld[k] as f32);
                if cylinder {
                    let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
                    (r - h[0] as f32).abs() < tol && (q[2].abs() - h[2] as f32).abs() < tol
                } else {
                    (0..3).filter(|&k| (q[k].abs() - h[k] as f32).abs() < tol).count() >= 2
                }
            };
            match (ours, theirs) {
                (Some(hit), Some(ri)) => {
                    hits += 1;
                    let t = hit.t as f32;
                    // parry casts cylinders iteratively (GJK), off by up to a few mm near the rim:
                    // there our point must lie on the surface
                    let tol = if cylinder { 5e-3 } else { 1e-4 };
                    assert!(
                        (t - ri.time_of_impact).abs() < tol,
                        "cylinder {cylinder}: {t} vs {}",
                        ri.time_of_impact
                    );
                    if cylinder {
                        let q = [0, 1, 2].map(|k| lo[k] + t as f64 * ld[k]);
                        let side = (q[0].hypot(q[1]) - h[0]).abs() < 1e-4 && q[2].abs() <= h[2] + 1e-4;
                        let cap = (q[2].abs() - h[2]).abs() < 1e-4 && q[0].hypot(q[1]) <= h[0] + 1e-4;
                        assert!(side || cap, "{q:?} is off the cylinder {h:?}");
                    }
                    // their local normal in the world frame
                    let pn = if cylinder {
                        [ri.normal.x as f64, ri.normal.z as f64, ri.normal.y as f64]
                    } else {
                        [ri.normal.x as f64, ri.normal.y as f64, ri.normal.z as f64]
                    };
                    let wn = [cy * pn[0] - sy * pn[1], sy * pn[0] + cy * pn[1], pn[2]];
                    let n = hit.normal;
                    let dotn = n[0] * wn[0] + n[1] * wn[1] + n[2] * wn[2];
                    // the tracer turns the normal to face the ray: compare the face, not the sign
                    // (parry's normal of a cylinder cast from inside is not the face's)
                    let inside_cylinder = cylinder && lo[0].hypot(lo[1]) < h[0] && lo[2].abs() < h[2];
                    assert!(
                        dotn.abs() > 0.999 || t < 1e-3 || on_edge(t, tol) || inside_cylinder,
                        "cylinder {cylinder}: normal {n:?} vs {wn:?}"
                    );
                }
                (None, None) => {}
                (a, b) => {
                    // only on a grazing touch of an edge or corner, or at the ray's origin
                    let t = a.map(|x| x.t as f32).or(b.map(|x| x.time_of_impact)).unwrap_or(0.0);
                    let tol = if cylinder { 5e-3 } else { 1e-4 };
                    assert!(on_edge(t, tol) || t < 1e-4, "cylinder {cylinder}: {a:?} vs {b:?}");
                }
            }
        }
        assert!(hits > 2000, "{hits}");
    }
}
