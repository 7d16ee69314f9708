//! Streaming pcap / pcapng reading (UDP payloads) and pcap writing.
//!
//! A bounded hand-written parser: one record is read at a time into a reused buffer (memory does
//! not grow with the capture), every length field is checked before it is used, records are
//! capped at 16 MiB. Link types: Ethernet (1, with up to two VLAN tags), BSD null/loopback (0,
//! 108), raw IP (101, 228, 229, 12, 14), Linux cooked SLL (113) and SLL2 (276). Network: IPv4
//! (unfragmented) and IPv6 (hop-by-hop / routing / destination-options headers skipped); UDP.
//! What is not a whole UDP datagram is counted, not an error; a broken file header or an empty
//! file is [`Error::Format`], a read failure [`Error::Io`]. A file cut inside a record ends the
//! stream and counts one truncated record.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufReader, BufWriter, ErrorKind, Read, Write};
use std::path::Path;

use super::sensors::{robosense, velodyne, Calibration, DecodeStats, PacketDecoder, Sensor};
use crate::error::{Error, Result};
use crate::frame::Frame;

/// Largest record or block accepted (bytes).
pub const MAX_RECORD: usize = 16 << 20;

const PCAP_US: u32 = 0xA1B2_C3D4;
const PCAP_NS: u32 = 0xA1B2_3C4D;
const NG_SHB: u32 = 0x0A0D_0D0A;
const NG_BOM: u32 = 0x1A2B_3C4D;

#[derive(Debug, Clone, Copy)]
struct Iface {
    linktype: u32,
    /// seconds per timestamp unit
    unit: f64,
    offset: f64,
}

enum Kind {
    Pcap { le: bool, nanos: bool, linktype: u32 },
    Ng { le: bool, ifaces: Vec<Iface> },
}

/// One UDP datagram of a capture.
#[derive(Debug, Clone, Copy)]
pub struct Datagram<'a> {
    /// Capture time, seconds since 1970 (NaN when the record has none, as pcapng simple packets).
    pub time: f64,
    pub src_port: u16,
    pub dst_port: u16,
    pub payload: &'a [u8],
}

/// Streaming reader of the UDP datagrams of a pcap or pcapng capture.
pub struct CaptureReader<R: Read> {
    r: R,
    kind: Kind,
    buf: Vec<u8>,
    done: bool,
    /// Skips counted while reading: `non_udp`, `truncated` (the other counters stay 0 here).
    pub stats: DecodeStats,
    /// Records read.
    pub records: u64,
}

/// Read exactly `buf.len()` bytes; Ok(false) on a clean EOF before the first byte, Err(UnexpectedEof)
/// inside.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

fn u32_at(b: &[u8], i: usize, le: bool) -> u32 {
    let a = [b[i], b[i + 1], b[i + 2], b[i + 3]];
    if le {
        u32::from_le_bytes(a)
    } else {
        u32::from_be_bytes(a)
    }
}

fn u16_at(b: &[u8], i: usize, le: bool) -> u16 {
    let a = [b[i], b[i + 1]];
    if le {
        u16::from_le_bytes(a)
    } else {
        u16::from_be_bytes(a)
    }
}

impl CaptureReader<BufReader<File>> {
    /// Open a capture file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let p = path.as_ref();
        let f = File::open(p).map_err(|e| Error::io(format!("opening capture {}", p.display()), e))?;
        CaptureReader::new(BufReader::with_capacity(1 << 16, f)).map_err(|e| match e {
            Error::Format(m) => Error::Format(format!("{}: {m}", p.display())),
            other => other,
        })
    }
}

impl<R: Read> CaptureReader<R> {
    /// Read the file header (pcap global header or pcapng section header).
    pub fn new(mut r: R) -> Result<Self> {
        let mut head = [0u8; 24];
        let n = read_full(&mut r, &mut head[..4]).map_err(|e| Error::io("reading capture header", e))?;
        if n == 0 {
            return Err(Error::format("empty capture: no pcap or pcapng header"));
        }
        if n < 4 {
            return Err(Error::format(format!("capture header cut after {n} bytes")));
        }
        let magic_le = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
        let magic_be = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        let mut me = CaptureReader {
            r,
            kind: Kind::Pcap { le: true, nanos: false, linktype: 1 },
            buf: Vec::with_capacity(2048),
            done: false,
            stats: DecodeStats::default(),
            records: 0,
        };
        if magic_le == NG_SHB {
            me.kind = Kind::Ng { le: true, ifaces: Vec::new() };
            me.read_shb_rest()?;
            return Ok(me);
        }
        let (le, nanos) = match (magic_le, magic_be) {
            (PCAP_US, _) => (true, false),
            (PCAP_NS, _) => (true, true),
            (_, PCAP_US) => (false, false),
            (_, PCAP_NS) => (false, true),
            _ => {
                return Err(Error::format(format!(
                    "not a pcap or pcapng file: magic {:02X} {:02X} {:02X} {:02X}",
                    head[0], head[1], head[2], head[3]
                )))
            }
        };
        let n = read_full(&mut me.r, &mut head[4..]).map_err(|e| Error::io("reading pcap header", e))?;
        if n < 20 {
            return Err(Error::format(format!("pcap global header cut: {} of 24 bytes", 4 + n)));
        }
        let major = u16_at(&head, 4, le);
        if major != 2 {
            return Err(Error::format(format!("pcap version {major}, expected 2")));
        }
        let linktype = u32_at(&head, 20, le) & 0x0FFF_FFFF;
        me.kind = Kind::Pcap { le, nanos, linktype };
        Ok(me)
    }

    /// The rest of a pcapng section header block after its 4-byte type.
    fn read_shb_rest(&mut self) -> Result<()> {
        let mut h = [0u8; 8];
        let n = read_full(&mut self.r, &mut h).map_err(|e| Error::io("reading pcapng section header", e))?;
        if n < 8 {
            return Err(Error::format("pcapng section header cut"));
        }
        let le = match (
            u32::from_le_bytes([h[4], h[5], h[6], h[7]]),
            u32::from_be_bytes([h[4], h[5], h[6], h[7]]),
        ) {
            (NG_BOM, _) => true,
            (_, NG_BOM) => false,
            _ => return Err(Error::format("pcapng section header: bad byte-order magic")),
        };
        let len = u32_at(&h, 0, le) as usize;
        if !(28..=MAX_RECORD).contains(&len) || !len.is_multiple_of(4) {
            return Err(Error::format(format!("pcapng section header: block length {len}")));
        }
        let mut rest = vec![0u8; len - 12];
        let n =
            read_full(&mut self.r, &mut rest).map_err(|e| Error::io("reading pcapng section header", e))?;
        if n < rest.len() {
            return Err(Error::format("pcapng section header cut"));
        }
        self.kind = Kind::Ng { le, ifaces: Vec::new() };
        Ok(())
    }

    /// Fill `self.buf` with `n` bytes; false (and one truncated record counted) when the file ends.
    fn fill(&mut self, n: usize) -> Result<bool> {
        self.buf.resize(n, 0);
        let got = read_full(&mut self.r, &mut self.buf[..n]).map_err(|e| Error::io("reading capture", e))?;
        if got < n {
            self.stats.truncated += 1;
            self.done = true;
            return Ok(false);
        }
        Ok(true)
    }

    /// Next record: (time, link type, frame bytes in `self.buf[range]`), None at the end.
    fn next_record(&mut self) -> Result<Option<(f64, u32, std::ops::Range<usize>)>> {
        loop {
            if self.done {
                return Ok(None);
            }
            let mut h = [0u8; 16];
            let first = match &self.kind {
                Kind::Pcap { .. } => 16,
                Kind::Ng { .. } => 8,
            };
            let got = read_full(&mut self.r, &mut h[..first]).map_err(|e| Error::io("reading capture", e))?;
            if got == 0 {
                self.done = true;
                return Ok(None);
            }
            if got < first {
                self.stats.truncated += 1;
                self.done = true;
                return Ok(None);
            }
            match &self.kind {
                Kind::Pcap { le, nanos, linktype } => {
                    let (le, nanos, lt) = (*le, *nanos, *linktype);
                    let secs = u32_at(&h, 0, le) as f64;
                    let frac = u32_at(&h, 4, le) as f64;
                    let incl = u32_at(&h, 8, le) as usize;
                    if incl > MAX_RECORD {
                        return Err(Error::format(format!(
                            "pcap record {}: captured length {incl} exceeds {MAX_RECORD} (corrupt file)",
                            self.records
                        )));
                    }
                    if !self.fill(incl)? {
                        return Ok(None);
                    }
                    self.records += 1;
                    let t = secs + frac * if nanos { 1e-9 } else { 1e-6 };
                    return Ok(Some((t, lt, 0..incl)));
                }
                Kind::Ng { le, .. } => {
                    let le = *le;
                    let btype = u32_at(&h, 0, le);
                    if btype == NG_SHB {
                        // a new section: its byte order may differ
                        self.read_shb_rest()?;
                        continue;
                    }
                    let len = u32_at(&h, 4, le) as usize;
                    if !(12..=MAX_RECORD).contains(&len) || !len.is_multiple_of(4) {
                        return Err(Error::format(format!(
                            "pcapng block {}: length {len} (expected a multiple of 4 in 12..{MAX_RECORD})",
                            self.records
                        )));
                    }
                    if !self.fill(len - 8)? {
                        return Ok(None);
                    }
                    self.records += 1;
                    let body_end = len - 12; // excluding the trailing length
                    let b = &self.buf;
                    let trailing = u32_at(b, body_end, le) as usize;
                    if trailing != len {
                        return Err(Error::format(format!(
                            "pcapng block {}: its leading length {len} and trailing length {trailing} \
                             disagree (corrupt file)",
                            self.records - 1
                        )));
                    }
                    match btype {
                        1 => {
                            // interface description
                            if body_end < 8 {
                                return Err(Error::format("pcapng interface block too short"));
                            }
                            let linktype = u16_at(b, 0, le) as u32;
                            let mut iface = Iface { linktype, unit: 1e-6, offset: 0.0 };
                            let mut o = 8;
                            while o + 4 <= body_end {
                                let code = u16_at(b, o, le);
                                let olen = u16_at(b, o + 2, le) as usize;
                                let v = o + 4;
                                if code == 0 || v + olen > body_end {
                                    break;
                                }
                                if code == 9 && olen >= 1 {
                                    let r = b[v];
                                    iface.unit = if r & 0x80 == 0 {
                                        10f64.powi(-((r & 0x7F) as i32))
                                    } else {
                                        2f64.powi(-((r & 0x7F) as i32))
                                    };
                                }
                                if code == 14 && olen >= 8 {
                                    let hi = u32_at(b, v, le) as u64;
                                    let lo = u32_at(b, v + 4, le) as u64;
                                    iface.offset =
                                        (if le { (lo << 32) | hi } else { (hi << 32) | lo }) as i64 as f64;
                                }
                                o = v + olen.div_ceil(4) * 4;
                            }
                            if let Kind::Ng { ifaces, .. } = &mut self.kind {
                                if ifaces.len() < 4096 {
                                    ifaces.push(iface);
                                }
                            }
                            continue;
                        }
                        6 | 2 => {
                            // enhanced packet / obsolete packet
                            if body_end < 20 {
                                self.stats.truncated += 1;
                                continue;
                            }
                            let iid = if btype == 6 {
                                u32_at(b, 0, le) as usize
                            } else {
                                u16_at(b, 0, le) as usize
                            };
                            let hi = u32_at(b, 4, le) as u64;
                            let lo = u32_at(b, 8, le) as u64;
                            let cap = u32_at(b, 12, le) as usize;
                            if 20 + cap > body_end {
                                self.stats.truncated += 1;
                                continue;
                            }
                            let Kind::Ng { ifaces, .. } = &self.kind else { unreachable!() };
                            let Some(iface) = ifaces.get(iid).copied() else {
                                self.stats.non_udp += 1;
                                continue;
                            };
                            let t = ((hi << 32) | lo) as f64 * iface.unit + iface.offset;
                            return Ok(Some((t, iface.linktype, 20..20 + cap)));
                        }
                        3 => {
                            // simple packet: interface 0, no time
                            if body_end < 4 {
                                self.stats.truncated += 1;
                                continue;
                            }
                            let orig = u32_at(b, 0, le) as usize;
                            let cap = orig.min(body_end - 4);
                            let Kind::Ng { ifaces, .. } = &self.kind else { unreachable!() };
                            let Some(iface) = ifaces.first().copied() else {
                                self.stats.non_udp += 1;
                                continue;
                            };
                            return Ok(Some((f64::NAN, iface.linktype, 4..4 + cap)));
                        }
                        _ => continue, // statistics, name resolution, custom blocks, ...
                    }
                }
            }
        }
    }

    /// The next UDP datagram, None at the end of the capture. Records that are not UDP are
    /// counted in `stats` and skipped.
    pub fn next_datagram(&mut self) -> Result<Option<Datagram<'_>>> {
        loop {
            let Some((time, linktype, range)) = self.next_record()? else {
                return Ok(None);
            };
            match udp_of(&self.buf[range.clone()], linktype) {
                Parsed::Udp { src, dst, start, end } => {
                    let payload = &self.buf[range.start + start..range.start + end];
                    return Ok(Some(Datagram { time, src_port: src, dst_port: dst, payload }));
                }
                Parsed::NotUdp => self.stats.non_udp += 1,
                Parsed::Truncated => self.stats.truncated += 1,
            }
        }
    }
}

enum Parsed {
    Udp { src: u16, dst: u16, start: usize, end: usize },
    NotUdp,
    Truncated,
}

fn be16_opt(b: &[u8], i: usize) -> Option<u16> {
    Some(u16::from_be_bytes([*b.get(i)?, *b.get(i + 1)?]))
}

/// Locate the UDP payload of a link-layer frame.
fn udp_of(f: &[u8], linktype: u32) -> Parsed {
    // (offset of the IP header, ethertype or 0 = look at the version nibble)
    let (ip, ethertype) = match linktype {
        1 => {
            let mut o = 12;
            let mut et = match be16_opt(f, o) {
                Some(v) => v,
                None => return Parsed::Truncated,
            };
            let mut tags = 0;
            while (et == 0x8100 || et == 0x88A8) && tags < 2 {
                o += 4;
                tags += 1;
                et = match be16_opt(f, o) {
                    Some(v) => v,
                    None => return Parsed::Truncated,
                };
            }
            (o + 2, et)
        }
        113 => match be16_opt(f, 14) {
            Some(et) => (16, et),
            None => return Parsed::Truncated,
        },
        276 => match be16_opt(f, 0) {
            Some(et) => (20, et),
            None => return Parsed::Truncated,
        },
        0 | 108 => {
            if f.len() < 4 {
                return Parsed::Truncated;
            }
            let le = u32::from_le_bytes([f[0], f[1], f[2], f[3]]);
            let be = u32::from_be_bytes([f[0], f[1], f[2], f[3]]);
            let fam = if le < 256 { le } else { be };
            match fam {
                2 => (4, 0x0800),
                24 | 28 | 30 => (4, 0x86DD),
                _ => return Parsed::NotUdp,
            }
        }
        101 | 228 | 229 | 12 | 14 => (0, 0),
        _ => return Parsed::NotUdp,
    };
    let Some(ipb) = f.get(ip..) else {
        return Parsed::Truncated;
    };
    let Some(&first) = ipb.first() else {
        return Parsed::Truncated;
    };
    let version = first >> 4;
    let v4 = match ethertype {
        0x0800 => true,
        0x86DD => false,
        0 if version == 4 => true,
        0 if version == 6 => false,
        _ => return Parsed::NotUdp,
    };
    let (udp, udp_avail_end) = if v4 {
        if version != 4 {
            return Parsed::NotUdp;
        }
        let ihl = (first & 0x0F) as usize * 4;
        if ihl < 20 {
            return Parsed::NotUdp;
        }
        if ipb.len() < ihl {
            return Parsed::Truncated;
        }
        let total = u16::from_be_bytes([ipb[2], ipb[3]]) as usize;
        let frag = u16::from_be_bytes([ipb[6], ipb[7]]);
        if ipb[9] != 17 || frag & 0x3FFF != 0 || total < ihl {
            return Parsed::NotUdp;
        }
        (ip + ihl, ip + total)
    } else {
        if version != 6 {
            return Parsed::NotUdp;
        }
        if ipb.len() < 40 {
            return Parsed::Truncated;
        }
        let plen = u16::from_be_bytes([ipb[4], ipb[5]]) as usize;
        let mut next = ipb[6];
        let mut o = 40;
        let mut hops = 0;
        while matches!(next, 0 | 43 | 60) && hops < 8 {
            if ipb.len() < o + 2 {
                return Parsed::Truncated;
            }
            next = ipb[o];
            o += (ipb[o + 1] as usize + 1) * 8;
            hops += 1;
        }
        if next != 17 {
            return Parsed::NotUdp;
        }
        (ip + o, ip + 40 + plen)
    };
    let Some(uh) = f.get(udp..udp + 8) else {
        return Parsed::Truncated;
    };
    let src = u16::from_be_bytes([uh[0], uh[1]]);
    let dst = u16::from_be_bytes([uh[2], uh[3]]);
    let ulen = u16::from_be_bytes([uh[4], uh[5]]) as usize;
    if ulen < 8 || udp + ulen > udp_avail_end {
        return Parsed::NotUdp;
    }
    let end = udp + ulen;
    if end > f.len() {
        return Parsed::Truncated;
    }
    Parsed::Udp { src, dst, start: udp + 8, end }
}

/// Frames of a capture, decoded lazily: the sensor is given or detected from the first data
/// packet (1206 bytes to port 2368 → VLP-16; 1248 bytes to 6699 or 7788 → RS-16; with `port`
/// given, the payload size alone decides). Only datagrams to the data port (and, for RS-16, the
/// DIFOP port 7788) are decoded; everything else is counted.
pub struct CaptureFrames<R: Read> {
    reader: CaptureReader<R>,
    sensor: Option<Sensor>,
    calibration: Option<Calibration>,
    port: Option<u16>,
    decoder: Option<PacketDecoder>,
    pending: VecDeque<Frame>,
    finished: bool,
    own: DecodeStats,
}

impl CaptureFrames<BufReader<File>> {
    /// Open a capture; `sensor` None = detect.
    pub fn open(
        path: impl AsRef<Path>,
        sensor: Option<Sensor>,
        port: Option<u16>,
        calibration: Option<Calibration>,
    ) -> Result<Self> {
        CaptureFrames::new(CaptureReader::open(path)?, sensor, port, calibration)
    }
}

impl<R: Read> CaptureFrames<R> {
    pub fn new(
        reader: CaptureReader<R>,
        sensor: Option<Sensor>,
        port: Option<u16>,
        calibration: Option<Calibration>,
    ) -> Result<Self> {
        if let Some(c) = &calibration {
            c.validate()?;
        }
        let decoder = match sensor {
            Some(s) => Some(PacketDecoder::new(s, calibration.clone())?),
            None => None,
        };
        Ok(CaptureFrames {
            reader,
            sensor,
            calibration,
            port,
            decoder,
            pending: VecDeque::new(),
            finished: false,
            own: DecodeStats::default(),
        })
    }

    /// The sensor (None until detected).
    pub fn sensor(&self) -> Option<Sensor> {
        self.sensor
    }

    /// All counters: the reader's skips plus the decoder's.
    pub fn stats(&self) -> DecodeStats {
        let mut s = self.own.clone();
        let r = &self.reader.stats;
        s.non_udp += r.non_udp;
        s.truncated += r.truncated;
        if let Some(d) = &self.decoder {
            let d = d.stats();
            s.packets += d.packets;
            s.frames += d.frames;
            s.wrong_size += d.wrong_size;
            s.bad_packets += d.bad_packets;
            s.difop += d.difop;
        }
        s
    }

    /// The next frame, None at the end of the capture (the last frame is flagged partial).
    pub fn next_frame(&mut self) -> Result<Option<Frame>> {
        loop {
            if let Some(f) = self.pending.pop_front() {
                return Ok(Some(f));
            }
            if self.finished {
                return Ok(None);
            }
            let dg = self.reader.next_datagram()?;
            let Some(dg) = dg else {
                self.finished = true;
                if let Some(d) = &mut self.decoder {
                    if let Some(f) = d.finish() {
                        self.pending.push_back(f);
                    }
                }
                continue;
            };
            let (dst, len, time) = (dg.dst_port, dg.payload.len(), dg.time);
            let sensor = match self.sensor {
                Some(s) => s,
                None => match detect(self.port, dst, len) {
                    Some(s) => {
                        self.sensor = Some(s);
                        self.decoder = Some(PacketDecoder::new(s, self.calibration.clone())?);
                        s
                    }
                    None => {
                        // on a sensor's data port but of no data packet's size: another sensor
                        // or another protocol, counted apart from the traffic of other ports
                        let data_port = self
                            .port
                            .map_or(dst == velodyne::DATA_PORT || dst == robosense::MSOP_PORT, |p| dst == p);
                        if data_port {
                            self.own.wrong_size += 1;
                        } else {
                            self.own.other_port += 1;
                        }
                        continue;
                    }
                },
            };
            if !wants(self.port, sensor, dst) {
                self.own.other_port += 1;
                continue;
            }
            let Some(dec) = self.decoder.as_mut() else {
                continue;
            };
            let mut out = Vec::new();
            // invalid packets are counted by the decoder and skipped
            let _ = dec.push_into(dg.payload, time, &mut out);
            self.pending.extend(out);
        }
    }
}

impl<R: Read> Iterator for CaptureFrames<R> {
    type Item = Result<Frame>;
    fn next(&mut self) -> Option<Self::Item> {
        match self.next_frame() {
            Ok(Some(f)) => Some(Ok(f)),
            Ok(None) => None,
            Err(e) => {
                self.finished = true;
                self.pending.clear();
                Some(Err(e))
            }
        }
    }
}

fn wants(port: Option<u16>, sensor: Sensor, dst: u16) -> bool {
    match (port, sensor) {
        (Some(p), Sensor::Rs16) => dst == p || dst == robosense::DIFOP_PORT,
        (Some(p), _) => dst == p,
        (None, Sensor::Vlp16) => dst == velodyne::DATA_PORT,
        (None, Sensor::Rs16) => dst == robosense::MSOP_PORT || dst == robosense::DIFOP_PORT,
    }
}

fn detect(port: Option<u16>, dst: u16, len: usize) -> Option<Sensor> {
    let s = Sensor::from_payload_len(len)?;
    wants(port, s, dst).then_some(s)
}

/// Writes a classic pcap (microsecond timestamps, Ethernet) of UDP datagrams.
pub struct PcapWriter<W: Write> {
    w: W,
    ip_id: u16,
}

impl PcapWriter<BufWriter<File>> {
    /// Create (or truncate) a capture file.
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        let p = path.as_ref();
        let f = File::create(p).map_err(|e| Error::io(format!("creating capture {}", p.display()), e))?;
        PcapWriter::new(BufWriter::new(f))
    }
}

impl<W: Write> PcapWriter<W> {
    pub fn new(mut w: W) -> Result<Self> {
        let mut h = Vec::with_capacity(24);
        h.extend_from_slice(&PCAP_US.to_le_bytes());
        h.extend_from_slice(&2u16.to_le_bytes());
        h.extend_from_slice(&4u16.to_le_bytes());
        h.extend_from_slice(&0i32.to_le_bytes());
        h.extend_from_slice(&0u32.to_le_bytes());
        h.extend_from_slice(&65535u32.to_le_bytes());
        h.extend_from_slice(&1u32.to_le_bytes());
        w.write_all(&h).map_err(|e| Error::io("writing pcap header", e))?;
        Ok(PcapWriter { w, ip_id: 0 })
    }

    /// Append one UDP datagram (IPv4 `src_ip` → `dst_ip`) captured at `time` (seconds ≥ 0).
    pub fn write_udp(
        &mut self,
        time: f64,
        src_ip: [u8; 4],
        dst_ip: [u8; 4],
        src_port: u16,
        dst_port: u16,
        payload: &[u8],
    ) -> Result<()> {
        if payload.len() > 65507 {
            return Err(Error::input("payload", "at most 65507 bytes", payload.len()));
        }
        if !(0.0..4.29e9).contains(&time) {
            return Err(Error::input("time", "finite seconds in [0, 2^32)", time));
        }
        let mut secs = time.floor() as u32;
        let mut us = ((time - secs as f64) * 1e6).round() as u32;
        if us >= 1_000_000 {
            secs += 1;
            us -= 1_000_000;
        }
        let n = 42 + payload.len();
        let mut rec = Vec::with_capacity(16 + n);
        rec.extend_from_slice(&secs.to_le_bytes());
        rec.extend_from_slice(&us.to_le_bytes());
        rec.extend_from_slice(&(n as u32).to_le_bytes());
        rec.extend_from_slice(&(n as u32).to_le_bytes());
        // Ethernet: broadcast destination, a locally administered source
        rec.extend_from_slice(&[0xFF; 6]);
        rec.extend_from_slice(&[0x02, 0x00, src_ip[0], src_ip[1], src_ip[2], src_ip[3]]);
        rec.extend_from_slice(&0x0800u16.to_be_bytes());
        // IPv4
        let total = (20 + 8 + payload.len()) as u16;
        let mut ip = [0u8; 20];
        ip[0] = 0x45;
        ip[2..4].copy_from_slice(&total.to_be_bytes());
        ip[4..6].copy_from_slice(&self.ip_id.to_be_bytes());
        self.ip_id = self.ip_id.wrapping_add(1);
        ip[6] = 0x40; // don't fragment
        ip[8] = 64;
        ip[9] = 17;
        ip[12..16].copy_from_slice(&src_ip);
        ip[16..20].copy_from_slice(&dst_ip);
        let mut sum: u32 = ip.chunks(2).map(|c| u16::from_be_bytes([c[0], c[1]]) as u32).sum();
        while sum > 0xFFFF {
            sum = (sum & 0xFFFF) + (sum >> 16);
        }
        ip[10..12].copy_from_slice(&(!(sum as u16)).to_be_bytes());
        rec.extend_from_slice(&ip);
        rec.extend_from_slice(&src_port.to_be_bytes());
        rec.extend_from_slice(&dst_port.to_be_bytes());
        rec.extend_from_slice(&((8 + payload.len()) as u16).to_be_bytes());
        rec.extend_from_slice(&0u16.to_be_bytes()); // no UDP checksum
        rec.extend_from_slice(payload);
        self.w.write_all(&rec).map_err(|e| Error::io("writing pcap record", e))
    }

    /// Flush and hand back the writer.
    pub fn finish(mut self) -> Result<W> {
        self.w.flush().map_err(|e| Error::io("flushing pcap", e))?;
        Ok(self.w)
    }
}
