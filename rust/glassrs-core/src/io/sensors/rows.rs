//! The row types every decoder shares: the point a decoder hands over ([`Pt`]), the frame buffer
//! slots and the views that write them ([`Slot`], [`Cells`], [`Row`]), the per-laser tables of a
//! calibration ([`LaserTables`]) and the trigonometry of azimuths ([`trig_table`],
//! [`small_cos_sin`], [`ros_azimuth_deg`]). The decoders ([`super::velodyne`],
//! [`super::robosense`]) and the frame assembly ([`super::assemble`]) import them from here.

use std::mem::MaybeUninit;
use std::sync::OnceLock;

use super::Calibration;

/// Rings of every supported sensor.
pub(crate) const RINGS: usize = 16;

/// cos/sin of every azimuth step of 0.01° (36,000 entries), shared by all decoders.
pub(crate) fn trig_table() -> &'static [(f32, f32)] {
    static TABLE: OnceLock<Vec<(f32, f32)>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..36000)
            .map(|i| {
                let (s, c) = (i as f64 * std::f64::consts::PI / 18000.0).sin_cos();
                (c as f32, s as f32)
            })
            .collect()
    })
}

/// cos and sin of a small angle (|d| ≤ 0.05 rad) by their Taylor series (error < 1e-12).
#[inline(always)]
pub(crate) fn small_cos_sin(d: f32) -> (f32, f32) {
    let d2 = d * d;
    let c = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0));
    let s = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0)));
    (c, s)
}

/// ROS azimuth (degrees counter-clockwise from +x, in [0, 360)) of a sensor azimuth in 0.01°
/// units measured clockwise.
#[inline(always)]
pub(crate) fn ros_azimuth_deg(alpha_centideg: f32) -> f32 {
    let mut a = 360.0 - alpha_centideg * 0.01;
    if a >= 360.0 {
        a -= 360.0;
    }
    if a < 0.0 {
        a += 360.0;
    }
    if a >= 360.0 {
        0.0
    } else {
        a
    }
}

/// Per-laser tables derived from a calibration (elevation trig, ring, azimuth offsets).
#[derive(Debug, Clone)]
pub(crate) struct LaserTables {
    pub cos_el: [f32; RINGS],
    pub sin_el: [f32; RINGS],
    pub ring: [usize; RINGS],
    pub laser_of_ring: [usize; RINGS],
    /// The per-laser values again, indexed by ring (for the single-return hot path).
    pub cos_el_r: [f32; RINGS],
    pub sin_el_r: [f32; RINGS],
    pub off_cos_r: [f32; RINGS],
    pub off_sin_r: [f32; RINGS],
    pub off_cos: [f32; RINGS],
    pub off_sin: [f32; RINGS],
    pub has_offsets: bool,
    pub ring_elevation_deg: Vec<f32>,
}

impl LaserTables {
    pub fn new(cal: &Calibration) -> LaserTables {
        let mut t = LaserTables {
            cos_el: [0.0; RINGS],
            sin_el: [0.0; RINGS],
            ring: cal.rings(),
            laser_of_ring: [0; RINGS],
            cos_el_r: [0.0; RINGS],
            sin_el_r: [0.0; RINGS],
            off_cos_r: [1.0; RINGS],
            off_sin_r: [0.0; RINGS],
            off_cos: [1.0; RINGS],
            off_sin: [0.0; RINGS],
            has_offsets: cal.azimuth_offset_deg.iter().any(|&o| o != 0.0),
            ring_elevation_deg: cal.ring_elevations(),
        };
        for k in 0..RINGS {
            t.laser_of_ring[t.ring[k] % RINGS] = k;
        }
        for k in 0..RINGS {
            let (s, c) = (cal.elevation_deg[k] as f64).to_radians().sin_cos();
            t.cos_el[k] = c as f32;
            t.sin_el[k] = s as f32;
            let (s, c) = (cal.azimuth_offset_deg[k] as f64).to_radians().sin_cos();
            t.off_cos[k] = c as f32;
            t.off_sin[k] = s as f32;
        }
        for r in 0..RINGS {
            let k = t.laser_of_ring[r];
            t.cos_el_r[r] = t.cos_el[k];
            t.sin_el_r[r] = t.sin_el[k];
            t.off_cos_r[r] = t.off_cos[k];
            t.off_sin_r[r] = t.off_sin[k];
        }
        t
    }
}

/// A frame buffer slot: written once by a decoder before the frame is handed over.
pub(crate) type Slot<T> = MaybeUninit<T>;

/// One point as the decoders hand it over.
#[derive(Clone, Copy)]
pub(crate) struct Pt {
    pub range: f32,
    pub intensity: f32,
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub time: f32,
    pub rtype: u8,
}

impl Pt {
    #[inline(always)]
    pub fn none(time: f32) -> Pt {
        Pt { range: f32::NAN, intensity: 0.0, x: f32::NAN, y: f32::NAN, z: f32::NAN, time, rtype: 0 }
    }
}

/// Mutable views of the builder's point arrays: all of them ([`Builder::cells`], indexed by
/// point) or one row over a run of columns ([`Builder::row`]).
pub(crate) struct Cells<'a> {
    pub range: &'a mut [Slot<f32>],
    pub intensity: &'a mut [Slot<f32>],
    pub x: &'a mut [Slot<f32>],
    pub y: &'a mut [Slot<f32>],
    pub z: &'a mut [Slot<f32>],
    pub time: &'a mut [Slot<f32>],
    pub rtype: &'a mut [Slot<u8>],
}

/// One row (layer 0, one ring) of the builder over a run of columns.
pub(crate) type Row<'a> = Cells<'a>;

impl Cells<'_> {
    /// Write point `i` (flat index `(layer * 16 + ring) * cap + col`); out-of-range indices are
    /// ignored (they cannot occur: rings < 16, columns < cap).
    #[inline(always)]
    pub fn put(&mut self, i: usize, p: Pt) {
        let n = self.range.len();
        if i < n
            && i < self.intensity.len()
            && i < self.x.len()
            && i < self.y.len()
            && i < self.z.len()
            && i < self.time.len()
            && i < self.rtype.len()
        {
            self.range[i] = Slot::new(p.range);
            self.intensity[i] = Slot::new(p.intensity);
            self.x[i] = Slot::new(p.x);
            self.y[i] = Slot::new(p.y);
            self.z[i] = Slot::new(p.z);
            self.time[i] = Slot::new(p.time);
            self.rtype[i] = Slot::new(p.rtype);
        }
    }
}
