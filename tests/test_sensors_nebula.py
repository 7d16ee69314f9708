"""Dual return against nebula's reference decoding (tier4/nebula test data, VLP-16 in mode 0x39).

The bag holds ``velodyne_msgs/VelodyneScan`` messages; the ``.pcd`` is nebula's decoding of the last
scan. Every nebula point must have a glassrs point with the same ring, distance, intensity and
return type; positions agree within 1 cm where nebula interpolates the azimuth per laser.

nebula's dual-return loop takes shortcuts that this test models from the raw packet bytes (it does
not trust glassrs for them): the strongest-return block 2p+1 of pairs 0-4 is placed at the azimuth
of the *next* pair without interpolation, and the last pair (blocks 10, 11) gets no interpolation
either. glassrs interpolates every firing (DESIGN §3); for those points the test checks that
nebula's azimuth is the block azimuth it uses, and that glassrs' point lies within that
interpolation step of it.
"""

from __future__ import annotations

from collections import defaultdict

import glassrs
import numpy as np
import pytest
from conftest import data_path

rosbags = pytest.importorskip("rosbags")

NEBULA = "nebula_vlp16"
BAG = "1673400471837873222"
PCD = "1673400472138016708.pcd"
# nebula ReturnType codes -> (glassrs layer, glassrs return type)
NEB_FIRST_WEAK, NEB_LAST_WEAK, NEB_IDENTICAL, NEB_FIRST_STRONGEST, NEB_LAST_STRONGEST = 4, 5, 6, 9, 10
RT = glassrs.ReturnType
EXPECTED_TYPE = {
    NEB_IDENTICAL: (0, RT.STRONGEST_AND_LAST),
    NEB_FIRST_STRONGEST: (0, RT.STRONGEST_AND_LAST),  # nebula's "first" = the farther echo
    NEB_LAST_STRONGEST: (0, RT.STRONGEST),
    NEB_FIRST_WEAK: (1, RT.LAST),
    NEB_LAST_WEAK: (1, RT.SECOND_STRONGEST),
}


def read_scans(folder):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(
        get_types_from_msg(
            "builtin_interfaces/Time stamp\nuint8[1206] data\n", "velodyne_msgs/msg/VelodynePacket"
        )
    )
    ts.register(
        get_types_from_msg(
            "std_msgs/Header header\nvelodyne_msgs/VelodynePacket[] packets\n",
            "velodyne_msgs/msg/VelodyneScan",
        )
    )
    scans = []
    with Reader(folder) as r:
        for conn, _, raw in r.messages():
            m = ts.deserialize_cdr(raw, conn.msgtype)
            scans.append([(bytes(p.data), p.stamp.sec + p.stamp.nanosec * 1e-9) for p in m.packets])
    return scans


def read_pcd(path):
    """A bounded reader of a binary PCD v0.7 (fields as in nebula's files)."""
    raw = path.read_bytes()
    head_end = raw.find(b"DATA binary\n")
    assert 0 < head_end < 4096, "PCD header not found"
    header = dict(
        line.split(" ", 1) for line in raw[:head_end].decode("ascii").splitlines() if line and line[0] != "#"
    )
    names = header["FIELDS"].split()
    sizes = [int(s) for s in header["SIZE"].split()]
    types = header["TYPE"].split()
    n = int(header["POINTS"])
    kind = {"F": "f", "U": "u", "I": "i"}
    dt = np.dtype([(nm, f"<{kind[t]}{s}") for nm, s, t in zip(names, sizes, types, strict=True)])
    body = raw[head_end + len(b"DATA binary\n") :]
    assert len(body) >= n * dt.itemsize, "PCD body shorter than POINTS"
    return np.frombuffer(body[: n * dt.itemsize], dt)


def test_dual_return_matches_nebula():
    scans = read_scans(data_path(NEBULA, BAG))
    pcd = read_pcd(data_path(NEBULA, PCD))
    assert len(pcd) == 14831
    # the last scan plus the one before it (nebula carries points over between scans)
    packets = [p for s in scans[-2:] for p, _ in s]
    stamps = [t for s in scans[-2:] for _, t in s]
    assert all(p[1204] == 0x39 for p in packets)
    f = glassrs.decode_scan(packets, stamps)
    assert f.returns == 2 and f.columns == 12 * len(packets)
    el = np.array(glassrs.sensors.default_calibration()["elevation_deg"])
    laser_of_ring = np.argsort(el, kind="stable")

    # candidate glassrs points by (ring, distance in 2 mm units, intensity)
    cand = defaultdict(list)
    layers = [f.layer(k) for k in range(2)]
    for k, d in enumerate(layers):
        for r, c in zip(*np.nonzero(np.isfinite(d["range"])), strict=True):
            cand[(int(r), round(float(d["range"][r, c]) / 0.002), int(d["intensity"][r, c]))].append(
                (k, r, c)
            )

    def nebula_model(k, r, c):
        """nebula's azimuth (0.01°, clockwise) for glassrs point (layer k, ring r, column c), from
        the raw block azimuths; and whether nebula interpolates it per laser."""
        p = packets[c // 12]
        az = [int.from_bytes(p[b * 100 + 2 : b * 100 + 4], "little") for b in range(12)]
        pair, firing = (c % 12) // 2, c % 2
        # which block of the pair carried this echo: compare with the raw last-echo distance
        laser = int(laser_of_ring[r])
        o = 2 * pair * 100 + 4 + (firing * 16 + laser) * 3
        last_block = int.from_bytes(p[o : o + 2], "little") == round(float(layers[k]["range"][r, c]) / 0.002)
        if last_block and pair < 5:
            step = (az[2 * pair + 2] - az[2 * pair]) % 36000
            frac = (laser * 2.304 + firing * 55.296) / 110.592
            return (az[2 * pair] + step * frac) % 36000, True
        return (az[2 * pair + 2] if pair < 5 else az[10]), False

    def circ(a, b):
        return abs((a - b + 18000) % 36000 - 18000)

    interpolated_err, shortcut_err = [], []
    for p in pcd:
        key = (int(p["channel"]), round(float(p["distance"]) / 0.002), int(p["intensity"]))
        assert key in cand, f"nebula point {p} has no glassrs point of the same ring, distance, intensity"
        neb_az = float(np.degrees(p["azimuth"]) * 100)  # nebula: clockwise sensor azimuth, 0.01°
        k, r, c = min(cand[key], key=lambda t: circ(nebula_model(*t)[0], neb_az))
        model_az, interpolated = nebula_model(k, r, c)
        assert circ(model_az, neb_az) <= 1.0, f"no glassrs point on nebula's azimuth for {p}"
        d = layers[k]
        assert (k, d["return_type"][r, c]) == EXPECTED_TYPE[int(p["return_type"])], f"return type of {p}"
        if p["return_type"] == NEB_IDENTICAL:
            assert np.isnan(layers[1]["range"][r, c])
        assert abs(d["range"][r, c] - p["distance"]) < 1e-3
        err = float(np.linalg.norm([d["x"][r, c] - p["x"], d["y"][r, c] - p["y"], d["z"][r, c] - p["z"]]))
        if interpolated:
            interpolated_err.append(err)
        else:
            # glassrs interpolates where nebula does not: the gap is the interpolation step
            ours = (360 - f.azimuth_deg[c]) % 360 * 100
            shortcut_err.append(err - float(p["distance"]) * np.radians((circ(ours, model_az) + 25) / 100))
    interpolated_err = np.array(interpolated_err)
    assert len(interpolated_err) > 12000
    assert interpolated_err.max() < 0.01, interpolated_err.max()
    assert max(shortcut_err) <= 0.002
