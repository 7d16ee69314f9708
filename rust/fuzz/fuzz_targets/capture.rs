//! pcap / pcapng captures: `CaptureReader` (every UDP datagram) and `CaptureFrames` (the frames,
//! sensor detected or given by the first input byte).
#![no_main]

use std::io::Cursor;

use glassrs_core::io::pcap::{CaptureFrames, CaptureReader};
use glassrs_core::io::sensors::Sensor;
use glassrs_fuzz::{check_error, check_frame};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&flags, bytes)) = data.split_first() else { return };
    // every datagram: its payload lies inside the input
    match CaptureReader::new(Cursor::new(bytes)) {
        Ok(mut r) => loop {
            match r.next_datagram() {
                Ok(Some(d)) => assert!(d.payload.len() <= bytes.len()),
                Ok(None) => break,
                Err(e) => {
                    check_error(&e);
                    break;
                }
            }
        },
        Err(e) => return check_error(&e),
    }
    let sensor = match flags % 3 {
        0 => None,
        1 => Some(Sensor::Vlp16),
        _ => Some(Sensor::Rs16),
    };
    let port = (flags & 4 != 0).then_some(u16::from(flags >> 3) * 1000);
    let reader = CaptureReader::new(Cursor::new(bytes)).expect("read once already");
    let mut frames = CaptureFrames::new(reader, sensor, port, None).expect("no calibration to check");
    loop {
        match frames.next_frame() {
            Ok(Some(f)) => check_frame(&f),
            Ok(None) => break,
            Err(e) => {
                check_error(&e);
                break;
            }
        }
    }
});
