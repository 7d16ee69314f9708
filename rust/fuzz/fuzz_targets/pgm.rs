//! map_server images: `parse_pgm` (P5 / P2), then the pixel → occupancy conversion with the mode
//! and thresholds of the first four input bytes, and back.
#![no_main]

use glassrs_core::maps::map_server::{
    image_to_occupancy, occupancy_to_image, parse_pgm, MapMode, Thresholds,
};
use glassrs_fuzz::check_error;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, bytes) = data.split_at(4);
    let img = match parse_pgm(bytes, "fuzz.pgm") {
        Ok(img) => img,
        Err(e) => return check_error(&e),
    };
    assert_eq!(img.pixels.len(), img.width * img.height);
    assert!(img.pixels.iter().all(|&p| p <= img.maxval));
    let mode = [MapMode::Trinary, MapMode::Scale, MapMode::Raw][head[0] as usize % 3];
    let t = Thresholds {
        mode,
        negate: head[1] & 1 != 0,
        occupied_thresh: f64::from(head[2]) / 200.0,
        free_thresh: f64::from(head[3]) / 200.0,
    };
    match image_to_occupancy(&img, &t) {
        Ok(cells) => {
            assert_eq!(cells.len(), img.pixels.len());
            assert!(cells.iter().all(|&c| c == -1 || (0..=100).contains(&c)));
            let back = occupancy_to_image(&cells, img.width, img.height, &t).expect("valid cells");
            assert_eq!(back.len(), cells.len());
        }
        Err(e) => check_error(&e),
    }
});
