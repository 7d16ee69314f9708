//! Analytic and statistical checks of the simulator against independent truth: geometry from
//! closed-form intersections, radiometry and noise from the model's stated formulas (written out
//! again here, not called), statistics over many beams.

use super::beam::{BeamContext, BeamResult};
use super::file::{scene_from_json, scene_from_toml};
use super::lidar::simulate_frame;
use super::raycast::Tracer;
use super::rng::BeamRng;
use super::scene::{Finite, Fraction, MaterialKind, ObjectSpec, Positive};
use super::*;
use crate::error::Error;
use crate::frame::Pose;
use crate::labels::Label;

fn boxed(center: [f64; 3], size: [f64; 3], yaw_deg: f64, refl: f64) -> ObjectSpec {
    ObjectSpec::Box {
        center: center.map(Finite),
        size: size.map(Positive),
        yaw_deg: Finite(yaw_deg),
        material: MaterialKind::Opaque,
        reflectivity: Fraction(refl),
    }
}

fn pane(from: [f64; 2], to: [f64; 2], glazing: u8) -> ObjectSpec {
    ObjectSpec::Pane {
        from: from.map(Finite),
        to: to.map(Finite),
        height: Positive(40.0),
        base: Finite(-20.0),
        thickness: Positive(0.006),
        glazing,
        gap: Positive(0.016),
        frame: None,
        frame_depth: Positive(0.06),
        frame_reflectivity: Fraction(0.3),
    }
}

/// Wall whose front face is the plane x = d (large), optional vertical pane at x = p.
fn wall_scene(d: f64, refl: f64, pane_at: Option<f64>, glazing: u8) -> Scene {
    let mut s = Scene::new("t");
    s.add(boxed([d + 0.05, 0.0, 0.0], [0.1, 200.0, 200.0], 0.0, refl)).unwrap();
    if let Some(p) = pane_at {
        s.add(pane([p, 50.0], [p, -50.0], glazing)).unwrap();
    }
    s
}

fn dir(az_deg: f64, el_deg: f64) -> [f64; 3] {
    let (sa, ca) = az_deg.to_radians().sin_cos();
    let (se, ce) = el_deg.to_radians().sin_cos();
    [ce * ca, ce * sa, se]
}

struct Rig {
    tracer: Tracer,
    physics: GlassPhysics,
    sensor: SensorModel,
}

impl Rig {
    fn new(s: &Scene, physics: GlassPhysics, sensor: SensorModel) -> Rig {
        let tracer = Tracer::new(s);
        Rig { tracer, physics, sensor }
    }
    fn shoot(&self, d: [f64; 3], beam: u64) -> BeamResult {
        let ctx = BeamContext::new(&self.tracer, &self.physics, &self.sensor);
        ctx.trace([0.0; 3], d, self.tracer.all(), &mut BeamRng::new(99, 0, beam))
    }
}

fn quiet_sensor() -> SensorModel {
    SensorModel {
        speckle_sigma: 0.0,
        range_noise_m: 0.0,
        jitter_m: 0.0,
        range_resolution_m: 0.0,
        ..SensorModel::default()
    }
}

/// Independent Fresnel: unpolarised reflectance of one air–glass face.
fn fresnel_r(theta: f64, n: f64) -> f64 {
    let tt = (theta.sin() / n).asin();
    if theta == 0.0 {
        return ((n - 1.0) / (n + 1.0)).powi(2);
    }
    let rs = ((theta - tt).sin() / (theta + tt).sin()).powi(2);
    let rp = ((theta - tt).tan() / (theta + tt).tan()).powi(2);
    0.5 * (rs + rp)
}

#[test]
fn ranges_to_planes_boxes_and_cylinders() {
    // plane x = 4: r = 4 / (cos el cos az)
    let r = Rig::new(&wall_scene(4.0, 0.5, None, 1), GlassPhysics::default(), quiet_sensor());
    for (az, el) in [(0.0, 0.0), (30.0, 5.0), (-50.0, -15.0), (10.0, 13.0)] {
        let b = r.shoot(dir(az, el), 0);
        let want = 4.0 / (az.to_radians().cos() * el.to_radians().cos());
        assert!((b.true_range - want).abs() < 2e-4, "az {az} el {el}: {} vs {want}", b.true_range);
        assert!((b.strongest.unwrap().range - want).abs() < 2e-4);
        assert_eq!(b.strongest.unwrap().label, Label::Opaque);
    }
    // a box yawed by 45° with its centre at (5, 0): the beam along +x meets the corner at 5 − h√2
    let mut s = Scene::new("b");
    s.add(boxed([5.0, 0.0, 0.0], [1.0, 1.0, 1.0], 45.0, 0.5)).unwrap();
    let r = Rig::new(&s, GlassPhysics::default(), quiet_sensor());
    let b = r.shoot(dir(0.0, 0.0), 0);
    assert!((b.true_range - (5.0 - 0.5 * 2f64.sqrt())).abs() < 2e-4, "{}", b.true_range);
    // beam along +x at height 0.3 meets the top? no: the box spans z ∈ [−0.5, 0.5]; a beam from
    // the origin at elevation e meets the face x' … check one off-axis beam on a face analytically:
    // face x + y = 5 − 0.5√2·√2/… use the face normal n = (1, 1)/√2 through (5 − 0.5/√2·√2, 0)
    let az: f64 = 1.0;
    let b = r.shoot(dir(az, 0.0), 0);
    // the face nearer the sensor at az 10° is the lower-left one: points p with n·p = n·c − 0.5,
    // n = (−1, −1)/√2 rotated … computed generally:
    let c = [5.0, 0.0];
    let mut best = f64::INFINITY;
    for k in 0..4 {
        let a = (45.0 + 90.0 * k as f64).to_radians();
        let n = [a.cos(), a.sin()];
        let off = n[0] * c[0] + n[1] * c[1] + 0.5; // outward face plane n·p = off
        let d = [az.to_radians().cos(), az.to_radians().sin()];
        let den = n[0] * d[0] + n[1] * d[1];
        if den != 0.0 {
            let t = off / den;
            let p = [t * d[0], t * d[1]];
            // on the face: within the box's other half-extent
            let tang = [-n[1], n[0]];
            let u = (p[0] - c[0]) * tang[0] + (p[1] - c[1]) * tang[1];
            if t > 0.0 && u.abs() <= 0.5 + 1e-9 {
                best = best.min(t);
            }
        }
    }
    assert!(best.is_finite() && (b.true_range - best).abs() < 2e-4, "{} vs {best}", b.true_range);
    // a vertical cylinder of radius 0.5 at (6, 0): r = 6 − √(0.25 − (6 sin az)²) / cos el …
    let mut s = Scene::new("c");
    s.add(ObjectSpec::Cylinder {
        center: [Finite(6.0), Finite(0.0)],
        radius: Positive(0.5),
        height: Positive(4.0),
        base: Finite(-2.0),
        material: MaterialKind::Opaque,
        reflectivity: Fraction(0.5),
    })
    .unwrap();
    let r = Rig::new(&s, GlassPhysics::default(), quiet_sensor());
    for (az, el) in [(0.0f64, 0.0f64), (3.0, 4.0), (-4.0, -10.0)] {
        let b = r.shoot(dir(az, el), 0);
        let (sa, ca) = az.to_radians().sin_cos();
        let th = 6.0 * ca - (0.25 - (6.0 * sa).powi(2)).sqrt(); // horizontal distance
        let want = th / el.to_radians().cos();
        assert!((b.true_range - want).abs() < 5e-4, "az {az} el {el}: {} vs {want}", b.true_range);
    }
}

#[test]
fn incidence_angles_from_the_ray_caster() {
    let s = wall_scene(3.0, 0.5, None, 1);
    let t = Tracer::new(&s);
    for (az, el) in [(0.0f64, 0.0f64), (35.0, 0.0), (20.0, -12.0)] {
        let h = t.nearest([0.0; 3], dir(az, el), 100.0, t.all(), None).unwrap();
        let d = dir(az, el);
        let cos_t = -(d[0] * h.normal[0] + d[1] * h.normal[1] + d[2] * h.normal[2]);
        // the wall's normal is −x: cos θ = cos el cos az
        let want = az.to_radians().cos() * el.to_radians().cos();
        assert!((cos_t - want).abs() < 1e-5, "{cos_t} vs {want}");
    }
}

#[test]
fn lambertian_intensity_falls_with_cosine() {
    let refl = 0.8;
    let r = Rig::new(&wall_scene(5.0, refl, None, 1), GlassPhysics::default(), quiet_sensor());
    for az in [0.0f64, 20.0, 40.0, 60.0, 75.0] {
        let e = r.shoot(dir(az, 0.0), 0).strongest.unwrap();
        let want = 100.0 * refl * az.to_radians().cos();
        assert!((e.intensity - want).abs() <= 0.5 + 1e-9, "az {az}: {} vs {want}", e.intensity);
    }
    // with speckle the mean is unchanged (the log-normal factor has mean 1)
    let noisy = SensorModel { speckle_sigma: 0.3, ..SensorModel::default() };
    let r = Rig::new(&wall_scene(5.0, refl, None, 1), GlassPhysics::default(), noisy);
    let n = 4000;
    let m: f64 =
        (0..n).map(|i| r.shoot(dir(30.0, 0.0), i).strongest.unwrap().intensity).sum::<f64>() / n as f64;
    let want = 100.0 * refl * 30f64.to_radians().cos();
    assert!((m / want - 1.0).abs() < 0.02, "{m} vs {want}");
}

#[test]
fn glass_visible_only_inside_the_cone() {
    let ph = GlassPhysics { glass_diffuse_reflectivity: 0.0, ghosts: false, ..GlassPhysics::default() };
    for d in [1.2f64, 2.0, 5.0] {
        let r = Rig::new(&wall_scene(d + 6.0, 0.5, Some(d), 1), ph, quiet_sensor());
        // θ* solves θ = θ_vis(d / cos θ): fixed point of the published law
        let mut th: f64 = 5.0;
        for _ in 0..50 {
            let rr = d / th.to_radians().cos();
            th = if rr <= 3.0 { (11.6 - 3.05 * rr).max(1.0) } else { 1.0 };
        }
        let inside = r.shoot(dir(th * 0.98, 0.0), 1);
        let outside = r.shoot(dir(th * 1.02, 0.0), 1);
        let e = inside.strongest.unwrap();
        assert_eq!(e.label, Label::Glass, "d {d} θ {}", th * 0.98);
        assert!(e.intensity > 100.0, "glass return brighter than white paper: {}", e.intensity);
        // `from`/`to` locate the sheet's mid-plane: the beam meets its face half a thickness nearer
        assert!((inside.glass_range - (d - 0.003) / (th * 0.98).to_radians().cos()).abs() < 2e-4);
        let o = outside.strongest.unwrap();
        assert_eq!(o.label, Label::BehindGlass, "d {d} θ {}", th * 1.02);
        assert!(o.intensity < 50.0);
        // the last echo of the visible beam lies behind the glass, far more than 5 cm away
        let l = inside.last.unwrap();
        assert_eq!(l.label, Label::BehindGlass);
        assert!(l.range - e.range > 0.05);
    }
}

#[test]
fn glass_return_noise_matches_published_sigma() {
    // σ = 0.00135·r + 0.0015·θ + 0.00105 for specular glass returns
    let ph = GlassPhysics { glass_diffuse_reflectivity: 0.0, ghosts: false, ..GlassPhysics::default() };
    let sensor = SensorModel { range_resolution_m: 0.0, speckle_sigma: 0.0, ..SensorModel::default() };
    let d = 2.0;
    let r = Rig::new(&wall_scene(9.0, 0.5, Some(d), 1), ph, sensor);
    let az: f64 = 3.0;
    let rr = (d - 0.003) / az.to_radians().cos(); // the sheet's front face
    let want = 0.00135 * rr + 0.0015 * az + 0.00105;
    let n = 6000;
    let v: Vec<f64> = (0..n).map(|i| r.shoot(dir(az, 0.0), i).strongest.unwrap().range - rr).collect();
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    assert!((sd / want - 1.0).abs() < 0.05, "{sd} vs {want}");
    assert!(mean.abs() < 4.0 * want / (n as f64).sqrt());
}

#[test]
fn pass_through_statistics_follow_the_model() {
    // behind one pane: amplitude ρ·cosθ·T²·(r_ref/r)², T = (1 − R)²·τ per pass; range noise
    // σ = √(σ₀² + (j·A^−γ)²); apparent range + the optical-path bias of the sheet
    let ph = GlassPhysics {
        glass_diffuse_reflectivity: 0.0,
        ghosts: false,
        transmission_deviation_mrad: 0.0,
        ..GlassPhysics::default()
    };
    let sm = SensorModel { range_resolution_m: 0.0, ..SensorModel::default() };
    let (d_glass, d_wall, refl) = (2.0f64, 8.0f64, 0.5);
    let az: f64 = 20.0;
    let th = az.to_radians();
    let r = Rig::new(&wall_scene(d_wall, refl, Some(d_glass), 1), ph, sm);
    let rw = d_wall / th.cos();
    let rf = fresnel_r(th, 1.52);
    let t_one = (1.0 - rf).powi(2) * 0.8;
    let a = refl * th.cos() * t_one * t_one * (10.0 / rw).powi(2);
    let sigma = (0.005f64.powi(2) + (0.008 * a.powf(-0.5)).powi(2)).sqrt();
    let tt = (th.sin() / 1.52).asin();
    let l = 0.006 / tt.cos();
    let bias = 1.52 * l - l * (th - tt).cos();
    let n = 6000;
    let mut v = Vec::new();
    for i in 0..n {
        let e = r.shoot(dir(az, 0.0), i).strongest.unwrap();
        assert_eq!(e.label, Label::BehindGlass);
        v.push(e.range - rw - bias);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    assert!((sd / sigma - 1.0).abs() < 0.05, "σ {sd} vs model {sigma}");
    assert!(mean.abs() < 4.0 * sigma / (n as f64).sqrt(), "mean {mean}");
    // the same wall hit directly scatters less
    let direct = Rig::new(&wall_scene(d_wall, refl, None, 1), ph, sm);
    let v2: Vec<f64> = (0..n).map(|i| direct.shoot(dir(az, 0.0), i).strongest.unwrap().range - rw).collect();
    let m2 = v2.iter().sum::<f64>() / n as f64;
    let sd2 = (v2.iter().map(|x| (x - m2).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let a2 = refl * th.cos() * (10.0 / rw).powi(2);
    let sigma2 = (0.005f64.powi(2) + (0.008 * a2.powf(-0.5)).powi(2)).sqrt();
    assert!((sd2 / sigma2 - 1.0).abs() < 0.05, "direct σ {sd2} vs model {sigma2}");
    assert!(sd2 < sd, "direct σ {sd2} vs through glass {sd}");
}

#[test]
fn lost_beams_follow_the_detection_law_and_rise_with_attenuation() {
    // P(lost) = P(A·S < thr), ln S ~ N(−σ²/2, σ²)  ⇒  Φ((ln(thr/A) + σ²/2)/σ)
    let ph = GlassPhysics { glass_diffuse_reflectivity: 0.0, ghosts: false, ..GlassPhysics::default() };
    let sm = SensorModel { max_range_m: 200.0, ..SensorModel::default() };
    let (d_wall, refl) = (60.0f64, 0.1);
    let phi = |x: f64| 0.5 * (1.0 + erf(x / 2f64.sqrt()));
    let n = 8000u64;
    let mut last = 0.0;
    for glazing in [0u8, 1, 2] {
        let s = wall_scene(d_wall, refl, if glazing > 0 { Some(3.0) } else { None }, glazing.max(1));
        let r = Rig::new(&s, ph, sm);
        let t_one = (1.0 - fresnel_r(0.0, 1.52)).powi(2) * 0.8;
        // exactly normal incidence would be a specular glass return: use az 3° (outside the cone)
        let th = 3f64.to_radians();
        let t_one_th = (1.0 - fresnel_r(th, 1.52)).powi(2) * 0.8;
        let _ = t_one;
        let t2 = t_one_th.powi(2 * glazing as i32);
        let rw = d_wall / th.cos();
        let a = refl * th.cos() * t2 * (10.0 / rw).powi(2);
        let sg = 0.3;
        let p = phi(((0.004 / a).ln() + 0.5 * sg * sg) / sg);
        let lost =
            (0..n).filter(|&i| r.shoot(dir(3.0, 0.0), i).strongest.is_none()).count() as f64 / n as f64;
        let se = (p * (1.0 - p) / n as f64).sqrt().max(1e-3);
        assert!((lost - p).abs() < 4.0 * se, "glazing {glazing}: lost {lost} vs model {p}");
        assert!(lost >= last);
        last = lost;
    }
    assert!(last > 0.2);
}

fn erf(x: f64) -> f64 {
    // Abramowitz–Stegun 7.1.26 (|error| < 1.5e-7)
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592)
            * t
            * (-x * x).exp();
    if x >= 0.0 {
        y
    } else {
        -y
    }
}

#[test]
fn ghosts_are_mirrored_about_the_glass_plane() {
    // pane through (2, 0) at 45° (normal along (−1, 1)/√2): a beam along +x is mirrored to +y and
    // meets a white wall at y = 3 ⇒ ghost at range 2 + 3 along the original beam
    let mut s = Scene::new("g");
    s.add(pane([1.0, -1.0], [3.0, 1.0], 1)).unwrap();
    s.add(boxed([2.0, 3.05, 0.0], [20.0, 0.1, 20.0], 0.0, 1.0)).unwrap();
    let ph = GlassPhysics { glass_diffuse_reflectivity: 0.0, ghosts: true, ..GlassPhysics::default() };
    let r = Rig::new(&s, ph, quiet_sensor());
    let b = r.shoot(dir(0.0, 0.0), 0);
    let e = b.strongest.unwrap();
    assert_eq!(e.label, Label::Reflection);
    // the sheet's front face is half a thickness (along its normal) before the mid-plane
    let front = 2.0 - 0.003 * 2f64.sqrt();
    assert!((e.range - (front + 3.0)).abs() < 2e-4, "{}", e.range);
    assert!((b.glass_range - front).abs() < 2e-4);
    assert!(b.true_range.is_nan());
    let off = Rig::new(&s, GlassPhysics { ghosts: false, ..ph }, quiet_sensor());
    assert!(off.shoot(dir(0.0, 0.0), 0).strongest.is_none());
}

#[test]
fn dual_return_reports_glass_then_behind() {
    let s = wall_scene(6.0, 0.5, Some(2.0), 1);
    let mut m = LidarModel::vlp16();
    m.return_mode = ReturnMode::Dual;
    let (f, t) = simulate(&s, &m, &GlassPhysics::default(), &[Pose::identity()], &[0.0], 3).unwrap();
    let f = &f[0];
    assert_eq!(f.returns, 2);
    let n = f.layer_len();
    let mut pairs = 0;
    for i in 0..n {
        if t.labels[i] == Label::Glass as u8
            && t.labels_second.as_ref().unwrap()[i] == Label::BehindGlass as u8
        {
            assert!(f.range[n + i] - f.range[i] > 0.05);
            assert!(f.intensity[i] > f.intensity[n + i]);
            pairs += 1;
        }
    }
    assert!(pairs >= 3, "{pairs}");
}

#[test]
fn frames_do_not_depend_on_thread_count() {
    let s = scenes::builtin("glass_corridor").unwrap();
    let tracer = Tracer::new(&s);
    let m = LidarModel::vlp16();
    let p = Pose::translation(5.0, 0.2, 0.9);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| simulate_frame(&tracer, &m, &GlassPhysics::default(), &p, 0.0, 0.0, 42, 3).unwrap())
    };
    let (a, b) = (run(1), run(3));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.frame.range), bits(&b.frame.range));
    assert_eq!(bits(&a.frame.intensity), bits(&b.frame.intensity));
    assert_eq!(bits(&a.frame.x), bits(&b.frame.x));
    assert_eq!(a.labels, b.labels);
    assert_eq!(bits(&a.glass_range_m), bits(&b.glass_range_m));
}

#[test]
fn scene_files_report_field_and_line() {
    let ok = "name = \"x\"\n[[object]]\nkind = \"box\"\ncenter = [1, 0, 0.5]\nsize = [1, 1, 1]\n";
    let s = scene_from_toml(ok).unwrap();
    assert_eq!(s.objects.len(), 1);
    let cases = [
        ("[[object]]\nkind = \"box\"\ncenter = [1, 0, 0]\nsize = [1, -2, 1]\n", "line 4", "size[1]"),
        ("[[object]]\nkind = \"teapot\"\n", "line 2", "teapot"),
        ("[[object]]\nkind = \"box\"\ncenter = [1, 0, 0]\n", "line 1", "size"),
        ("[[object]]\nkind = \"pane\"\nfrom = [0, 0]\nto = [1, 0]\nheight = 2\nglazing = 3\n", "line 6", "glazing"),
        ("name = \"x\"\n[[object]]\nkind = \"box\"\ncenter = [0, 0, 0]\nsize = [1, 1, 1]\n[[object]]\nkind = \"wall\"\nfrom = [0, 0]\nto = [0, 0]\nheight = 2\n", "line 9", "to"),
        (
            "[[object]]\nkind = \"box\"\ncenter = [1, 0, 0]\nsize = [1, 1, 1]\nmaterial = \"wood\"\n",
            "line",
            "wood",
        ),
        ("[[object]]\nkind = \"box\"\ncentre = [1, 0, 0]\nsize = [1, 1, 1]\n", "line", "centre"),
        ("name = \n", "line 1", ""),
    ];
    for (text, line, word) in cases {
        let e = scene_from_toml(text).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Input(_) | Error::Format(_)));
        assert!(msg.contains(line) && msg.contains(word), "{text:?} → {msg}");
    }
}

/// Malformed JSON scenes: the message names the line, the column and the field.
#[test]
fn json_scene_errors_name_field_line_and_column() {
    let ok = r#"{"object": [{"kind": "box", "center": [1, 0, 0], "size": [1, 1, 1]}]}"#;
    assert_eq!(scene_from_json(ok).unwrap().objects.len(), 1);
    let cases = [
        // a value out of range, found after parsing
        (
            "{\n  \"object\": [\n    {\"kind\": \"box\", \"center\": [1, 0, 0],\n     \"size\": [1, -2, 1]}\n  ]\n}\n",
            "line 4 column 18",
            "size[1]",
        ),
        // the second object, a field on its own line
        (
            "{\"object\": [\n {\"kind\": \"box\", \"center\": [0, 0, 0], \"size\": [1, 1, 1]},\n {\"kind\": \"pane\",\n  \"from\": [0, 0], \"to\": [1, 0], \"height\": 2,\n  \"glazing\": 3}\n]}",
            "line 5 column 14",
            "glazing",
        ),
        // a wall of zero length: the position of `to`
        (
            "{\"object\": [\n  {\"kind\": \"wall\", \"from\": [0, 0], \"to\": [0, 0], \"height\": 2}\n]}",
            "line 2 column 42",
            "to",
        ),
        ("{\n \"sensor\": {\"position\": [0, 0, 1e999]}\n}", "line 2", "sensor.position[2]"),
        // a wrong type: the value is found from the position (an object is read whole for its
        // `kind` tag: the position is its end)
        (
            "{\"object\": [\n  {\"kind\": \"box\", \"center\": [1, 0, 0],\n   \"size\": [1, \"two\", 1]}]}",
            "line 3 column 26: object[0]",
            "\"two\"",
        ),
        ("{\"name\": 5}", "line 1 column 10: name", "integer `5`"),
        ("{\"object\": [{\"kind\": \"teapot\"}]}", "line 1", "teapot"),
        ("{\"object\": [\n{\"kind\": \"box\", \"centre\": [1, 0, 0]}]}", "line 2", "centre"),
        ("{\"object\": [{\"kind\": \"box\",\n \"center\": [1, 0, 0]}]}", "line 2", "size"),
        // syntax
        ("{\"object\": [\n  {\"kind\": \"box\",,}]}", "line 2 column", ""),
        // an array at the top is no scene (serde would read it as one with nothing in it)
        ("[]", "scene file", "JSON object"),
        ("  [\"two_panes\"]", "scene file", "JSON object"),
    ];
    for (text, line, word) in cases {
        let e = scene_from_json(text).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Input(_) | Error::Format(_)));
        assert!(msg.contains(line) && msg.contains(word), "{text:?} → {msg}");
        assert!(!msg.contains(" at line "), "position given twice: {msg}");
    }
}

#[test]
#[ignore]
fn print_candidate_counts() {
    let s = scenes::random_scene(1, &scenes::RandomSceneParams::default()).unwrap();
    let t = Tracer::new(&s);
    let m = LidarModel::vlp16();
    let cols = m.columns();
    let spans = t.spans([0.0, 0.0, 0.9]);
    let mut ids = Vec::new();
    let mut total = 0;
    for c in 0..cols {
        let a = -(c as f64) * m.azimuth_step_deg();
        super::lidar::sector_candidates(&spans, &[dir(a, -15.0), dir(a, 15.0)], 0.01, &mut ids);
        total += ids.len();
    }
    eprintln!("objects {} mean candidates {}", t.objects.len(), total as f64 / cols as f64);
}

/// CPU cost of one VLP-16 frame of the 20-object random room (run with `--release --ignored`
/// under `perf stat` to read CPU time; wall time here is only indicative on a shared machine).
#[test]
#[ignore]
fn timing_random20() {
    let s = scenes::random_scene(1, &scenes::RandomSceneParams::default()).unwrap();
    let t = Tracer::new(&s);
    let m = LidarModel::vlp16();
    let p = Pose::translation(0.0, 0.0, 0.9);
    let n = 40;
    let t0 = std::time::Instant::now();
    for i in 0..n {
        let o = simulate_frame(&t, &m, &GlassPhysics::default(), &p, 0.0, 0.0, 7, i).unwrap();
        std::hint::black_box(o);
    }
    eprintln!("wall per frame {:.2} ms", t0.elapsed().as_secs_f64() * 1e3 / n as f64);
}

#[test]
fn deviation_through_glass_spreads_ranges_on_an_inclined_surface() {
    // a wall behind the glass, turned by φ from the beam's normal: a beam deviated by δ after the
    // pane (L before the wall) meets it displaced by ≈ L·δ, which changes the range by
    // ≈ L·δ·tan φ (to first order). With σ_δ per component the extra range σ ≈ L·σ_δ·tan φ. The
    // beam is normal to the pane (a specular glass echo comes first): take the last echo.
    let phi: f64 = 60.0;
    let mut s = Scene::new("incl");
    // wall through (8, 0) with its normal at φ from −x
    let (sp, cp) = phi.to_radians().sin_cos();
    let len = 30.0;
    s.add(ObjectSpec::Wall {
        from: [Finite(8.0 - 0.5 * len * sp), Finite(-0.5 * len * cp)],
        to: [Finite(8.0 + 0.5 * len * sp), Finite(0.5 * len * cp)],
        height: Positive(20.0),
        thickness: Positive(0.1),
        base: Finite(-10.0),
        material: MaterialKind::Opaque,
        reflectivity: Fraction(0.9),
    })
    .unwrap();
    s.add(pane([2.0, 50.0], [2.0, -50.0], 1)).unwrap();
    let quiet =
        SensorModel { range_resolution_m: 0.0, range_noise_m: 0.0, jitter_m: 0.0, ..SensorModel::default() };
    let base = GlassPhysics { glass_diffuse_reflectivity: 0.0, ..GlassPhysics::default() };
    let n = 4000;
    let spread = |ph: GlassPhysics| {
        let r = Rig::new(&s, ph, quiet);
        let v: Vec<f64> = (0..n).filter_map(|i| r.shoot(dir(0.0, 0.0), i).last.map(|e| e.range)).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    let none = spread(GlassPhysics { transmission_deviation_mrad: 0.0, ..base });
    assert!(none < 1e-6, "{none}");
    let sd = spread(GlassPhysics { transmission_deviation_mrad: 1.0, ..base });
    // the wall is ≈ 6 m behind the pane along the beam (the wall's thickness shifts its face a little)
    let l = 8.0 - 0.05 / cp - 2.0;
    let want = l * 1e-3 * phi.to_radians().tan();
    assert!((sd / want - 1.0).abs() < 0.1, "σ {sd} vs {want}");
}
