//! Built-in scenes mirroring the experiments of the seed papers, and a random scene generator
//! for large evaluations. World frame: metres, z up, floor at z = 0, sensor at 0.9 m (the VLP-16
//! mounting height of Tibebu et al.) facing +x unless a scene says otherwise.

use super::rng::BeamRng;
use super::scene::{Finite, Fraction, MaterialKind, ObjectSpec, PathSpec, Positive, Scene, SensorMount};
use crate::error::{Error, Result};

/// Names of the built-in scenes.
pub const BUILTIN: [&str; 6] =
    ["office_glass_wall", "double_glazing", "two_panes", "glass_parapet", "curved_acrylic", "glass_corridor"];

fn f2(a: f64, b: f64) -> [Finite; 2] {
    [Finite(a), Finite(b)]
}

/// Small helper to write scenes tersely.
pub struct Builder {
    pub scene: Scene,
}

impl Builder {
    pub fn new(name: &str) -> Builder {
        Builder { scene: Scene::new(name) }
    }
    fn add(&mut self, o: ObjectSpec) -> &mut Self {
        // built-in values are valid by construction; an error here is a bug caught by the tests
        self.scene.add(o).expect("valid built-in object");
        self
    }
    /// Floor slab (top at z = 0) and ceiling slab (bottom at `height`) covering the rectangle.
    pub fn floor_ceiling(&mut self, min: [f64; 2], max: [f64; 2], height: Option<f64>) -> &mut Self {
        let c = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
        let s = [max[0] - min[0], max[1] - min[1]];
        self.boxed([c[0], c[1], -0.05], [s[0], s[1], 0.1], 0.0, 0.3);
        if let Some(h) = height {
            self.boxed([c[0], c[1], h + 0.05], [s[0], s[1], 0.1], 0.0, 0.7);
        }
        self
    }
    pub fn boxed(&mut self, center: [f64; 3], size: [f64; 3], yaw_deg: f64, reflectivity: f64) -> &mut Self {
        self.add(ObjectSpec::Box {
            center: [Finite(center[0]), Finite(center[1]), Finite(center[2])],
            size: [Positive(size[0]), Positive(size[1]), Positive(size[2])],
            yaw_deg: Finite(yaw_deg),
            material: MaterialKind::Opaque,
            reflectivity: Fraction(reflectivity),
        })
    }
    pub fn wall(&mut self, from: [f64; 2], to: [f64; 2], height: f64, reflectivity: f64) -> &mut Self {
        self.add(ObjectSpec::Wall {
            from: f2(from[0], from[1]),
            to: f2(to[0], to[1]),
            height: Positive(height),
            thickness: Positive(0.1),
            base: Finite(0.0),
            material: MaterialKind::Opaque,
            reflectivity: Fraction(reflectivity),
        })
    }
    pub fn cylinder(
        &mut self,
        center: [f64; 2],
        radius: f64,
        height: f64,
        material: MaterialKind,
        reflectivity: f64,
    ) -> &mut Self {
        self.add(ObjectSpec::Cylinder {
            center: f2(center[0], center[1]),
            radius: Positive(radius),
            height: Positive(height),
            base: Finite(0.0),
            material,
            reflectivity: Fraction(reflectivity),
        })
    }
    #[allow(clippy::too_many_arguments)]
    pub fn pane(
        &mut self,
        from: [f64; 2],
        to: [f64; 2],
        base: f64,
        height: f64,
        glazing: u8,
        frame: Option<f64>,
    ) -> &mut Self {
        self.add(ObjectSpec::Pane {
            from: f2(from[0], from[1]),
            to: f2(to[0], to[1]),
            height: Positive(height),
            base: Finite(base),
            thickness: Positive(0.006),
            glazing,
            gap: Positive(0.016),
            frame: frame.map(Positive),
            frame_depth: Positive(0.06),
            frame_reflectivity: Fraction(0.3),
        })
    }
    pub fn sensor(&mut self, p: [f64; 3], yaw_deg: f64) -> &mut Self {
        self.scene.sensor =
            SensorMount { position: [Finite(p[0]), Finite(p[1]), Finite(p[2])], yaw_deg: Finite(yaw_deg) };
        self
    }
    pub fn path(&mut self, to: [f64; 3], speed: f64) -> &mut Self {
        self.scene.path =
            Some(PathSpec { to: [Finite(to[0]), Finite(to[1]), Finite(to[2])], speed_mps: Positive(speed) });
        self
    }
}

/// A built-in scene by name (see [`BUILTIN`]).
pub fn builtin(name: &str) -> Result<Scene> {
    let mut b = Builder::new(name);
    match name {
        // Tibebu et al. exp. 1: office room, single-glazed glass wall 1.5 m wide, 2.5 m high, 3 m
        // from the LiDAR at the left corner; objects beyond it.
        "office_glass_wall" => {
            let h = 2.7;
            b.floor_ceiling([-3.5, -3.5], [12.0, 6.0], Some(h));
            b.wall([3.0, -3.0], [3.0, 0.25], h, 0.6).wall([3.0, 1.75], [3.0, 3.0], h, 0.6);
            b.pane([3.0, 0.25], [3.0, 1.75], 0.0, 2.5, 1, None).boxed(
                [3.0, 1.0, 2.6],
                [0.1, 1.5, 0.2],
                0.0,
                0.6,
            );
            b.wall([-3.0, -3.0], [-3.0, 3.0], h, 0.6).wall([-3.0, 3.0], [3.0, 3.0], h, 0.6).wall(
                [-3.0, -3.0],
                [3.0, -3.0],
                h,
                0.6,
            );
            // the space behind the glass
            b.wall([11.0, -3.0], [11.0, 5.5], h, 0.5).wall([3.0, 5.5], [11.0, 5.5], h, 0.5).wall(
                [3.0, -3.0],
                [11.0, -3.0],
                h,
                0.5,
            );
            b.boxed([6.0, 1.6, 0.4], [0.8, 0.8, 0.8], 20.0, 0.4).boxed(
                [8.5, 0.4, 0.75],
                [0.6, 1.6, 1.5],
                0.0,
                0.3,
            );
            // furniture in the room
            b.boxed([0.5, -2.2, 0.37], [1.6, 0.8, 0.74], 0.0, 0.4).boxed(
                [-2.0, 1.8, 0.9],
                [0.6, 1.2, 1.8],
                0.0,
                0.5,
            );
        }
        // Tibebu et al. exp. 2: empty room, double-glazed wall 1.5 m wide, 2.2 m high, 2 m in
        // front of the LiDAR, a corridor behind it.
        "double_glazing" => {
            let h = 2.6;
            b.floor_ceiling([-3.5, -10.5], [5.0, 10.5], Some(h));
            b.wall([2.0, -2.5], [2.0, -0.75], h, 0.6).wall([2.0, 0.75], [2.0, 2.5], h, 0.6);
            b.pane([2.0, -0.75], [2.0, 0.75], 0.0, 2.2, 2, Some(0.05)).boxed(
                [2.0, 0.0, 2.4],
                [0.1, 1.5, 0.4],
                0.0,
                0.6,
            );
            b.wall([-2.5, -2.5], [-2.5, 2.5], h, 0.6).wall([-2.5, 2.5], [2.0, 2.5], h, 0.6).wall(
                [-2.5, -2.5],
                [2.0, -2.5],
                h,
                0.6,
            );
            // the corridor: 2 m wide, 20 m long
            b.wall([4.1, -10.0], [4.1, 10.0], h, 0.5);
            b.boxed([3.6, 1.5, 0.5], [0.5, 0.5, 1.0], 0.0, 0.3).cylinder(
                [3.7, -2.0],
                0.25,
                0.8,
                MaterialKind::Opaque,
                0.2,
            );
        }
        // Tibebu et al. exp. 3: two single-glazed panes, the first 2 m from the LiDAR (0.75 m wide),
        // the far side of the second at 4 m (2.5 m wide), 1 m of wall between them, 2.2 m high;
        // objects 2.5 m to 12.1 m behind the glass.
        "two_panes" => {
            let h = 2.6;
            b.floor_ceiling([-3.5, -8.0], [17.0, 8.0], Some(h));
            b.wall([2.0, 0.75], [2.0, 3.0], h, 0.6);
            b.pane([2.0, 0.0], [2.0, 0.75], 0.0, 2.2, 1, None).boxed(
                [2.0, 0.375, 2.4],
                [0.1, 0.75, 0.4],
                0.0,
                0.6,
            );
            b.wall([2.0, -1.0], [2.0, 0.0], h, 0.6);
            b.pane([2.0, -3.5], [2.0, -1.0], 0.0, 2.2, 1, None).boxed(
                [2.0, -2.25, 2.4],
                [0.1, 2.5, 0.4],
                0.0,
                0.6,
            );
            b.wall([2.0, -3.5], [2.0, -4.0], h, 0.6);
            b.wall([-3.0, -4.0], [-3.0, 3.0], h, 0.6).wall([-3.0, 3.0], [2.0, 3.0], h, 0.6).wall(
                [-3.0, -4.0],
                [2.0, -4.0],
                h,
                0.6,
            );
            b.wall([16.5, -7.5], [16.5, 7.5], h, 0.5).wall([2.0, 7.5], [16.5, 7.5], h, 0.5).wall(
                [2.0, -7.5],
                [16.5, -7.5],
                h,
                0.5,
            );
            // objects behind the glass, 2.5 m … 12.1 m from it
            b.boxed([4.8, 0.4, 0.5], [0.6, 0.6, 1.0], 0.0, 0.5).boxed(
                [7.0, -2.0, 0.6],
                [0.8, 0.8, 1.2],
                15.0,
                0.4,
            );
            b.boxed([10.0, -1.0, 0.75], [0.5, 1.5, 1.5], 0.0, 0.6).boxed(
                [14.1, -2.5, 0.9],
                [1.0, 1.0, 1.8],
                0.0,
                0.5,
            );
        }
        // Zhang et al. (RS-16): a glass parapet scanned at 0.5–1.5 m; an atrium drops behind it.
        "glass_parapet" => {
            b.boxed([0.0, -0.5, -0.05], [14.0, 3.0, 0.1], 0.0, 0.3); // corridor floor y ∈ [−2, 1]
            b.boxed([0.0, 7.0, -4.05], [14.0, 12.0, 0.1], 0.0, 0.3); // atrium floor 4 m below
            b.wall([-7.0, -2.0], [7.0, -2.0], 3.0, 0.6);
            b.boxed([0.0, 13.0, 0.0], [14.0, 0.2, 8.0], 0.0, 0.5); // far side of the atrium
            b.boxed([0.0, 1.05, 0.0], [14.0, 0.1, 0.1], 0.0, 0.4); // kerb under the glass
            let mut x = -6.0;
            while x < 6.0 - 1e-9 {
                b.pane([x + 0.01, 1.0], [x + 1.19, 1.0], 0.05, 1.05, 1, None);
                b.cylinder([x, 1.0], 0.02, 1.1, MaterialKind::Metal, 0.3);
                x += 1.2;
            }
            b.boxed([0.0, 1.0, 1.12], [12.0, 0.06, 0.04], 0.0, 0.3); // metal handrail (as a box)
            b.sensor([-4.0, -0.5, 0.9], 0.0).path([4.0, 0.5, 0.9], 0.5);
        }
        // Zhang et al.: a curved frameless transparent acrylic sheet at about 1 m.
        "curved_acrylic" => {
            let h = 2.6;
            b.floor_ceiling([-3.5, -4.5], [7.5, 4.5], Some(h));
            b.wall([7.0, -4.0], [7.0, 4.0], h, 0.6).wall([-3.0, -4.0], [-3.0, 4.0], h, 0.6);
            b.wall([-3.0, 4.0], [7.0, 4.0], h, 0.6).wall([-3.0, -4.0], [7.0, -4.0], h, 0.6);
            b.scene
                .add(ObjectSpec::CurvedPane {
                    center: f2(2.5, 0.0),
                    radius: Positive(1.5),
                    start_deg: Finite(130.0),
                    end_deg: Finite(230.0),
                    height: Positive(1.2),
                    base: Finite(0.3),
                    thickness: Positive(0.005),
                    segments: 40,
                })
                .expect("valid built-in object");
            b.boxed([3.0, 0.5, 0.45], [0.6, 0.6, 0.9], 30.0, 0.5).boxed(
                [5.0, -1.0, 0.6],
                [0.8, 0.8, 1.2],
                0.0,
                0.3,
            );
        }
        // Jiang et al.: a corridor with glass walls, bins, doors and thin metal pillars (the
        // confidence-map experiment).
        "glass_corridor" => {
            let h = 2.8;
            b.floor_ceiling([-2.5, -5.0], [28.5, 6.0], Some(h));
            b.wall([-2.0, -1.5], [-2.0, 1.5], h, 0.6).wall([28.0, -1.5], [28.0, 1.5], h, 0.6);
            // right: opaque wall with recessed doors
            b.wall([-2.0, -1.5], [28.0, -1.5], h, 0.7);
            for i in 0..5 {
                let x = 1.0 + 5.0 * i as f64;
                b.boxed([x, -1.47, 1.0], [0.9, 0.04, 2.0], 0.0, 0.25);
            }
            // left: glass offices, framed panes between thin metal pillars
            b.wall([-2.0, 1.5], [2.0, 1.5], h, 0.6).wall([18.0, 1.5], [28.0, 1.5], h, 0.6);
            let mut x = 2.0;
            while x < 18.0 - 1e-9 {
                b.pane([x + 0.05, 1.5], [x + 1.95, 1.5], 0.0, 2.4, 1, Some(0.04));
                b.cylinder([x, 1.5], 0.05, h, MaterialKind::Metal, 0.35);
                x += 2.0;
            }
            b.cylinder([18.0, 1.5], 0.05, h, MaterialKind::Metal, 0.35);
            b.boxed([10.0, 1.5, 2.6], [16.0, 0.1, 0.4], 0.0, 0.6); // transom above the glass
                                                                   // offices behind the glass
            b.wall([2.0, 5.5], [18.0, 5.5], h, 0.5);
            for i in 0..4 {
                let x = 2.0 + 4.0 * i as f64;
                b.wall([x, 1.55], [x, 5.5], h, 0.55);
                b.boxed([x + 2.0, 4.2, 0.37], [1.6, 0.8, 0.74], 0.0, 0.4);
            }
            b.wall([18.0, 1.55], [18.0, 5.5], h, 0.55);
            // bins and a metal pillar in the corridor
            b.cylinder([6.0, -1.2], 0.2, 0.7, MaterialKind::Metal, 0.3).cylinder(
                [14.0, -1.2],
                0.2,
                0.7,
                MaterialKind::Opaque,
                0.2,
            );
            b.cylinder([21.0, 1.2], 0.05, h, MaterialKind::Metal, 0.35);
            b.sensor([0.0, 0.0, 0.9], 0.0).path([24.0, 0.0, 0.9], 0.5);
        }
        _ => {
            return Err(Error::input(
                "scene",
                format!("a built-in scene name ({})", BUILTIN.join(", ")),
                format!("{name:?}"),
            ));
        }
    }
    Ok(b.scene)
}

/// Parameters of [`random_scene`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomSceneParams {
    /// Objects besides the room shell (boxes, pillars, bins, panes).
    pub objects: usize,
    /// Share of objects that are glass panes.
    pub glass_fraction: f64,
    /// Room size range (m), each side drawn in [min, max].
    pub room_min_m: f64,
    pub room_max_m: f64,
}

impl Default for RandomSceneParams {
    fn default() -> Self {
        RandomSceneParams { objects: 20, glass_fraction: 0.3, room_min_m: 8.0, room_max_m: 25.0 }
    }
}

/// A random room with furniture, pillars and glass panes (single/double, framed or not), the
/// same for the same seed. The sensor stands at the room centre.
pub fn random_scene(seed: u64, p: &RandomSceneParams) -> Result<Scene> {
    if !(p.room_min_m.is_finite()
        && p.room_min_m >= 3.0
        && p.room_max_m >= p.room_min_m
        && p.room_max_m <= 1000.0)
    {
        return Err(Error::input(
            "room_min_m, room_max_m",
            "3 ≤ room_min_m ≤ room_max_m ≤ 1000",
            format!("{}, {}", p.room_min_m, p.room_max_m),
        ));
    }
    if !(0.0..=1.0).contains(&p.glass_fraction) {
        return Err(Error::input("glass_fraction", "a number in [0, 1]", p.glass_fraction));
    }
    if p.objects > 10_000 {
        return Err(Error::input("objects", "at most 10000", p.objects));
    }
    let mut g = BeamRng::new(seed, u64::MAX, 0);
    let mut u = |a: f64, b: f64| a + (b - a) * g.uniform();
    let (lx, ly) = (u(p.room_min_m, p.room_max_m), u(p.room_min_m, p.room_max_m));
    let h = u(2.4, 4.0);
    let mut b = Builder::new(&format!("random_{seed}"));
    let (x0, x1, y0, y1) = (-0.5 * lx, 0.5 * lx, -0.5 * ly, 0.5 * ly);
    b.floor_ceiling([x0 - 0.5, y0 - 0.5], [x1 + 0.5, y1 + 0.5], Some(h));
    let rw = u(0.3, 0.8);
    b.wall([x0, y0], [x1, y0], h, rw).wall([x1, y0], [x1, y1], h, rw).wall([x1, y1], [x0, y1], h, rw).wall(
        [x0, y1],
        [x0, y0],
        h,
        rw,
    );
    b.sensor([0.0, 0.0, 0.9], 0.0);
    for _ in 0..p.objects {
        // keep a 1 m clearance around the sensor
        let (mut cx, mut cy);
        loop {
            cx = u(x0 + 0.6, x1 - 0.6);
            cy = u(y0 + 0.6, y1 - 0.6);
            if cx.hypot(cy) > 1.5 {
                break;
            }
        }
        let kind = u(0.0, 1.0);
        if kind < p.glass_fraction {
            let len = u(0.8, 3.0);
            let yaw = u(0.0, std::f64::consts::PI);
            let (s, c) = yaw.sin_cos();
            let glazing = if u(0.0, 1.0) < 0.3 { 2 } else { 1 };
            let frame = if u(0.0, 1.0) < 0.5 { Some(0.05) } else { None };
            b.pane(
                [cx - 0.5 * len * c, cy - 0.5 * len * s],
                [cx + 0.5 * len * c, cy + 0.5 * len * s],
                0.0,
                u(1.0, h - 0.1),
                glazing,
                frame,
            );
        } else if kind < p.glass_fraction + 0.5 * (1.0 - p.glass_fraction) {
            let size = [u(0.3, 2.0), u(0.3, 2.0), u(0.4, 2.0)];
            b.boxed([cx, cy, 0.5 * size[2]], size, u(0.0, 90.0), u(0.1, 0.9));
        } else {
            let metal = u(0.0, 1.0) < 0.5;
            let (r, hh) = if metal { (u(0.03, 0.15), h) } else { (u(0.15, 0.4), u(0.5, 1.2)) };
            b.cylinder(
                [cx, cy],
                r,
                hh,
                if metal { MaterialKind::Metal } else { MaterialKind::Opaque },
                u(0.1, 0.6),
            );
        }
    }
    Ok(b.scene)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_build() {
        for n in BUILTIN {
            let s = builtin(n).unwrap();
            assert!(!s.objects.is_empty());
            assert!(s.pane_count() >= 1, "{n}");
        }
        assert!(builtin("nope").is_err());
        let a = random_scene(3, &RandomSceneParams::default()).unwrap();
        let b = random_scene(3, &RandomSceneParams::default()).unwrap();
        assert_eq!(a.objects, b.objects);
    }
}
