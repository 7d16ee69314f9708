"""glassrs against the independent decoder velodyne-decoder (PyPI) on every VLP-16 capture.

velodyne-decoder's conventions, undone here before comparing: it refuses the product byte 0x21 that
real VLP-16 captures carry (the packets are patched to 0x22 in a temporary copy); it adds the VLP-16
manual's per-laser vertical offsets to z (11.2 mm for laser 0 ... -11.2 mm for laser 15); it rounds
every laser's azimuth to 0.01°; and at a gap
between packets it interpolates the first block with the azimuth step across the gap (those firings,
whose lasers it spreads over more than 1°, are left out). Both use ROS axes. Its azimuth rounding
shows as up to 0.014° here, hence a tolerance of 1 cm + range · 0.02°.
"""

from __future__ import annotations

import glassrs
import numpy as np
import pytest
from conftest import data_path

vd = pytest.importorskip("velodyne_decoder")

CAPTURES = [
    ("veloview_vlp16", "vlp-16-test-90deg-1-50-frames.pcap"),
    ("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap"),
    ("vlp16_pcap_small", "ScanParser_my.pcap"),
    ("vlp16_pcap_small", "gadomski_single.pcap"),
]
VERT_OFFSET_M = (
    np.array([11.2, -0.7, 9.7, -2.2, 8.1, -3.7, 6.6, -5.1, 5.1, -6.6, 3.7, -8.1, 2.2, -9.7, 0.7, -11.2])
    / 1000
)


def patched_copy(src, dst):
    """Copy a classic little-endian pcap, setting the product byte of VLP-16 data packets to 0x22."""
    raw = bytearray(src.read_bytes())
    assert raw[:4] == b"\xd4\xc3\xb2\xa1"
    off = 24
    while off + 16 <= len(raw):
        incl = int.from_bytes(raw[off + 8 : off + 12], "little")
        rec = off + 16
        if incl == 42 + 1206 and raw[rec + 42 + 1205] == 0x21:
            raw[rec + 42 + 1205] = 0x22
        off = rec + incl
    dst.write_bytes(bytes(raw))


@pytest.mark.parametrize("capture", CAPTURES, ids=[c[1] for c in CAPTURES])
def test_matches_velodyne_decoder(capture, tmp_path):
    path = data_path(*capture)
    patched = tmp_path / "patched.pcap"
    patched_copy(path, patched)
    scans = [s[1] for s in vd.read_pcap(str(patched), vd.Config(model=vd.Model.VLP16))]
    el = np.array(glassrs.sensors.default_calibration()["elevation_deg"])
    laser_of_ring = np.argsort(el, kind="stable")
    keep = []
    for s in scans:
        # leave out firings that velodyne-decoder interpolates across a packet gap
        az = np.degrees(np.arctan2(s[:, 1], s[:, 0]))
        col = s[:, 5].astype(int)
        starts = np.concatenate([[0], np.flatnonzero(np.diff(col)) + 1])
        first = np.repeat(az[starts], np.diff(np.concatenate([starts, [len(s)]])))
        rel = (az - first + 180) % 360 - 180
        spread = np.maximum.reduceat(rel, starts) - np.minimum.reduceat(rel, starts)
        keep.append(s[np.repeat(spread, np.diff(np.concatenate([starts, [len(s)]]))) <= 1.0])
    ref = np.concatenate(keep).astype(np.float64)
    ring = ref[:, 6].astype(int)
    ref[:, 2] -= VERT_OFFSET_M[laser_of_ring[ring]]
    ref_range = np.linalg.norm(ref[:, :3], axis=1)

    frames = list(glassrs.read_pcap(path))
    xs, ys, zs, rs, rings, inten = [], [], [], [], [], []
    for f in frames:
        ok = np.isfinite(f.range)
        xs.append(f.x[ok])
        ys.append(f.y[ok])
        zs.append(f.z[ok])
        rs.append(f.range[ok])
        rings.append(np.nonzero(ok)[0])
        inten.append(f.intensity[ok])
    mine = np.stack([np.concatenate(v).astype(np.float64) for v in (xs, ys, zs, rs, rings, inten)], 1)

    # candidates: same ring and intensity, distance within one 2 mm step, azimuth within 0.1°
    def keys(ring, dist_units, inten, az_bin):
        return ((ring * 65536 + dist_units) * 256 + inten) * 3600 + az_bin

    mine_az = np.round((np.degrees(np.arctan2(mine[:, 1], mine[:, 0])) % 360) * 10).astype(np.int64) % 3600
    mkey = keys(
        mine[:, 4].astype(np.int64),
        np.round(mine[:, 3] / 0.002).astype(np.int64),
        mine[:, 5].astype(np.int64),
        mine_az,
    )
    order = np.argsort(mkey, kind="stable")
    skey = mkey[order]
    ref_az = np.round((np.degrees(np.arctan2(ref[:, 1], ref[:, 0])) % 360) * 10).astype(np.int64) % 3600
    ref_units = np.round(ref_range / 0.002).astype(np.int64)
    ref_int = ref[:, 3].astype(np.int64)
    best = np.full(len(ref), np.inf)
    for dd in (-1, 0, 1):
        for da in (-1, 0, 1):
            q = keys(ring.astype(np.int64), ref_units + dd, ref_int, (ref_az + da) % 3600)
            i = np.minimum(np.searchsorted(skey, q), len(skey) - 1)
            for w in range(3):  # a few equal keys at most
                j = np.minimum(i + w, len(skey) - 1)
                hit = skey[j] == q
                d = np.where(hit, np.linalg.norm(mine[order[j], :3] - ref[:, :3], axis=1), np.inf)
                best = np.minimum(best, d)
    tol = 0.01 + ref_range * np.radians(0.02)
    ok = best <= tol
    # every velodyne-decoder point has its glassrs twin, but for a handful per capture
    # all of them, but for one packet of the VeloView capture (its block 5 reads azimuth 36000, which
    # velodyne-decoder places elsewhere): at most one packet's 384 points
    assert (~ok).sum() <= 384, ((~ok).sum(), len(ref))
    assert len(ref) > 0.95 * sum(len(s) for s in scans)
