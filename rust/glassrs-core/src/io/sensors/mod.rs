//! Sensor packet formats: VLP-16 and RS-16 decoding and encoding, pcap/pcapng, frame assembly.
//!
//! - [`velodyne`]: VLP-16 data packets (1206 bytes, little-endian, strongest / last / dual).
//! - [`robosense`]: RS-16 MSOP packets (1248 bytes, big-endian) and DIFOP return mode.
//! - [`assemble`]: [`PacketDecoder`] turns a stream of packets into [`Frame`]s, one column per
//!   firing, split where the azimuth wraps; [`decode_scan`] turns a list of packets (one ROS
//!   `VelodyneScan`) into one frame.
//! - [`pcap`]: streaming pcap / pcapng reader (UDP payloads filtered by port) and a pcap writer.
//! - [`encode`]: the inverse: a [`Frame`] back into data packets.
//! - [`rows`]: the row types the decoders and the assembly share (points, buffer slots, laser
//!   tables, azimuth trigonometry).
//!
//! Coordinates: the sensors measure the azimuth α clockwise (seen from above) from the forward
//! axis. The manual's frame has x = R cos ω sin α, y = R cos ω cos α, z = R sin ω (y forward);
//! glassrs uses ROS axes: x = R cos ω cos α, y = −R cos ω sin α, z = R sin ω, i.e.
//! `x_ros = y_manual`, `y_ros = −x_manual`, and the frame's azimuth (counter-clockwise from +x) is
//! `(360° − α) mod 360°`.

pub mod assemble;
pub mod encode;

pub mod robosense;
pub mod rows;
pub mod velodyne;

#[cfg(test)]
mod tests;

pub use assemble::{decode_scan, PacketDecoder};

use crate::error::{Error, Result};

/// The sensors glassrs decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sensor {
    /// Velodyne VLP-16 (Puck), 1206-byte data packets on UDP 2368.
    Vlp16,
    /// RoboSense RS-LiDAR-16, 1248-byte MSOP packets on UDP 6699 (DIFOP on 7788).
    Rs16,
}

impl Sensor {
    /// Parse a sensor name: "VLP-16" / "vlp16" / "VLP16", "RS-16" / "rs16" / "RS-LiDAR-16".
    pub fn from_name(name: &str) -> Result<Sensor> {
        let n: String = name.chars().filter(|c| c.is_ascii_alphanumeric()).collect::<String>().to_lowercase();
        match n.as_str() {
            "vlp16" | "velodynevlp16" | "puck" => Ok(Sensor::Vlp16),
            "rs16" | "rslidar16" | "robosense16" | "robosensers16" => Ok(Sensor::Rs16),
            _ => Err(Error::input("sensor", "\"VLP-16\" or \"RS-16\"", format!("{name:?}"))),
        }
    }

    /// The canonical name ("VLP-16", "RS-16").
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Vlp16 => "VLP-16",
            Sensor::Rs16 => "RS-16",
        }
    }

    /// Size of a data packet's UDP payload.
    pub fn payload_len(self) -> usize {
        match self {
            Sensor::Vlp16 => velodyne::PACKET_LEN,
            Sensor::Rs16 => robosense::PACKET_LEN,
        }
    }

    /// The sensor whose data packets have this payload size.
    pub fn from_payload_len(len: usize) -> Option<Sensor> {
        match len {
            velodyne::PACKET_LEN => Some(Sensor::Vlp16),
            robosense::PACKET_LEN => Some(Sensor::Rs16),
            _ => None,
        }
    }

    /// Default UDP destination port of the data packets.
    pub fn data_port(self) -> u16 {
        match self {
            Sensor::Vlp16 => velodyne::DATA_PORT,
            Sensor::Rs16 => robosense::MSOP_PORT,
        }
    }

    /// The factory calibration: elevations and no azimuth offsets.
    pub fn default_calibration(self) -> Calibration {
        match self {
            Sensor::Vlp16 => Calibration {
                elevation_deg: velodyne::DEFAULT_ELEVATION_DEG.to_vec(),
                azimuth_offset_deg: vec![0.0; 16],
            },
            Sensor::Rs16 => Calibration {
                elevation_deg: robosense::DEFAULT_ELEVATION_DEG.to_vec(),
                azimuth_offset_deg: vec![0.0; 16],
            },
        }
    }
}

/// Return mode of a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReturnMode {
    Strongest,
    Last,
    Dual,
}

/// Per-laser calibration, indexed by the laser id (channel) as it appears in the packet.
///
/// `elevation_deg[k]` is the elevation of laser k (VLP-16 default: even ids −15…−1°, odd ids
/// +1…+15°; RS-16: channels 0–7 −15…−1°, 8–15 +15…+1°). `azimuth_offset_deg[k]` is subtracted
/// from the sensor's clockwise azimuth (the `rot_correction` of velodyne_pointcloud / nebula
/// calibration files, in degrees); 0 for the VLP-16 and RS-16 factory tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub elevation_deg: Vec<f32>,
    pub azimuth_offset_deg: Vec<f32>,
}

impl Calibration {
    /// A calibration from per-laser arrays (16 values each; offsets default to 0).
    pub fn new(elevation_deg: Vec<f32>, azimuth_offset_deg: Option<Vec<f32>>) -> Result<Calibration> {
        let off = azimuth_offset_deg.unwrap_or_else(|| vec![0.0; elevation_deg.len()]);
        let c = Calibration { elevation_deg, azimuth_offset_deg: off };
        c.validate()?;
        Ok(c)
    }

    /// Check: 16 lasers, finite elevations within ±90°, finite offsets within ±180°.
    pub fn validate(&self) -> Result<()> {
        if self.elevation_deg.len() != 16 {
            return Err(Error::input(
                "calibration elevation_deg",
                "16 values (one per laser id)",
                self.elevation_deg.len(),
            ));
        }
        if self.azimuth_offset_deg.len() != 16 {
            return Err(Error::input(
                "calibration azimuth_offset_deg",
                "16 values (one per laser id)",
                self.azimuth_offset_deg.len(),
            ));
        }
        for (k, &e) in self.elevation_deg.iter().enumerate() {
            if !(e.is_finite() && (-90.0..=90.0).contains(&e)) {
                return Err(Error::input(
                    &format!("calibration elevation_deg[{k}]"),
                    "a finite angle in [-90, 90]",
                    e,
                ));
            }
        }
        for (k, &o) in self.azimuth_offset_deg.iter().enumerate() {
            if !(o.is_finite() && (-180.0..=180.0).contains(&o)) {
                return Err(Error::input(
                    &format!("calibration azimuth_offset_deg[{k}]"),
                    "a finite angle in [-180, 180]",
                    o,
                ));
            }
        }
        Ok(())
    }

    /// Ring of every laser id: lasers sorted by elevation (ties by id), ring 0 lowest.
    pub fn rings(&self) -> [usize; 16] {
        let mut ids: Vec<usize> = (0..16).collect();
        ids.sort_by(|&a, &b| self.elevation_deg[a].total_cmp(&self.elevation_deg[b]).then(a.cmp(&b)));
        let mut ring = [0usize; 16];
        for (r, &k) in ids.iter().enumerate() {
            ring[k] = r;
        }
        ring
    }

    /// Elevations per ring, ascending.
    pub fn ring_elevations(&self) -> Vec<f32> {
        let mut e = self.elevation_deg.clone();
        e.sort_by(|a, b| a.total_cmp(b));
        e
    }
}

/// Counters of a decoder or a capture reader. Every packet or record that was not decoded is
/// counted once, under the first reason that applies.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DecodeStats {
    /// Data packets decoded.
    pub packets: u64,
    /// Frames emitted.
    pub frames: u64,
    /// Payloads whose size is not the sensor's data packet size.
    pub wrong_size: u64,
    /// Payloads of the right size whose content is invalid (block flag, azimuth ≥ 360°, header id).
    pub bad_packets: u64,
    /// RS-16 DIFOP packets read (return mode taken from them).
    pub difop: u64,
    /// Capture records that are not UDP over IPv4/IPv6 (ARP, TCP, other link types, ...).
    pub non_udp: u64,
    /// UDP datagrams to other ports (e.g. VLP-16 position packets on 8308).
    pub other_port: u64,
    /// Records cut short (captured length smaller than the headers, or a truncated file tail).
    pub truncated: u64,
}

impl DecodeStats {
    /// The counters as (name, value) pairs, in a fixed order.
    pub fn items(&self) -> [(&'static str, u64); 8] {
        [
            ("packets", self.packets),
            ("frames", self.frames),
            ("wrong_size", self.wrong_size),
            ("bad_packets", self.bad_packets),
            ("difop", self.difop),
            ("non_udp", self.non_udp),
            ("other_port", self.other_port),
            ("truncated", self.truncated),
        ]
    }
}

/// Check the `blocks` data blocks of a packet (the first at `first`, `block_len` bytes apart): each
/// starts with the flag FF EE followed by an azimuth in 0.01° (read with `azimuth`) of at most 36000.
/// `what` names the packet in the error. The caller has checked the packet's length.
pub(crate) fn check_blocks(
    p: &[u8],
    what: &str,
    first: usize,
    block_len: usize,
    blocks: usize,
    azimuth: impl Fn(&[u8], usize) -> u16,
) -> Result<()> {
    for b in 0..blocks {
        let o = first + b * block_len;
        if p[o] != 0xFF || p[o + 1] != 0xEE {
            return Err(Error::format(format!(
                "{what}: block {b} flag is {:02X} {:02X}, expected FF EE",
                p[o],
                p[o + 1]
            )));
        }
        let az = azimuth(p, o + 2);
        if az > 36000 {
            return Err(Error::format(format!("{what}: block {b} azimuth {az} (0.01°) is above 36000")));
        }
    }
    Ok(())
}

/// Read a little-endian u16 at `i` (callers check the length first).
#[inline(always)]
pub(crate) fn le16(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

/// Read a big-endian u16 at `i` (callers check the length first).
#[inline(always)]
pub(crate) fn be16(b: &[u8], i: usize) -> u16 {
    u16::from_be_bytes([b[i], b[i + 1]])
}
