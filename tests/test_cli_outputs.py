"""The CLI's ROS outputs, read back by rosbags (an independent reader): ``glassrs detect --bag``
carries the same labels as the npz it writes beside it, ``glassrs stream --bag`` the clouds, the
poses of the simulator and the final map."""

from pathlib import Path

import glassrs
import numpy as np
import pytest
from glassrs.cli import main

rosbags = pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader  # noqa: E402


def read(bag: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with AnyReader([bag]) as r:
        for conn, _t, raw in r.messages():
            out.setdefault(conn.topic, []).append(r.deserialize(raw, conn.msgtype))
    return out


def cloud_fields(msg) -> np.ndarray:
    dt = {f.name: f.offset for f in msg.fields}
    raw = np.frombuffer(bytes(msg.data), np.uint8).reshape(-1, msg.point_step)
    return {k: raw[:, o : o + (1 if k == "label" else 2 if k == "ring" else 4)].copy() for k, o in dt.items()}


def test_detect_bag_holds_the_npz_labels(tmp_path):
    frames, _ = glassrs.sim.scene("two_panes").simulate("VLP-16", frames=3, seed=2)
    cap = tmp_path / "c.pcap"
    glassrs.sensors.write_pcap(cap, frames, "VLP-16")
    out, bag = tmp_path / "d.npz", tmp_path / "bag"
    assert main(["detect", str(cap), "--out", str(out), "--bag", str(bag), "--quiet"]) == 0
    z = np.load(out)
    msgs = read(bag)["/glassrs/cloud"]
    assert len(msgs) == z["labels"].shape[0]
    for k, m in enumerate(msgs):
        lab = z["labels"][k]
        got = cloud_fields(m)["label"].reshape(-1)
        # the cloud holds the points with a return, column by column (the driver's order)
        want = lab.T[np.isfinite(z["range_m"][k].T)]
        np.testing.assert_array_equal(np.sort(got), np.sort(want))
        assert m.width == int(np.isfinite(z["range_m"][k]).sum())
    # the bag's folder is new: a second run refuses to overwrite it
    assert main(["detect", str(cap), "--bag", str(bag), "--quiet"]) == 1


def test_stream_bag_holds_clouds_poses_and_the_map(tmp_path):
    bag = tmp_path / "run"
    assert (
        main(["stream", "sim:two_panes", "--frames", "4", "--bag", str(bag), "--out", str(tmp_path / "o")])
        == 0
    )
    msgs = read(bag)
    assert len(msgs["/glassrs/cloud"]) == 4 and len(msgs["/glassrs/pose"]) == 4
    truth = np.load(tmp_path / "o" / "truth.npz")
    for m, p in zip(msgs["/glassrs/pose"], truth["poses"], strict=True):
        np.testing.assert_allclose(
            [m.pose.position.x, m.pose.position.y, m.pose.position.z], p[:3, 3], atol=1e-9
        )
    (grid,) = msgs["/glassrs/map"]
    saved = glassrs.maps.load_map(tmp_path / "o" / "map.yaml")
    assert (grid.info.height, grid.info.width) == saved.data.shape
    assert grid.info.resolution == pytest.approx(saved.resolution)
    data = np.asarray(grid.data).reshape(grid.info.height, grid.info.width)
    # the bag carries the grid's occupancy in percent, map.yaml its trinary image (thresholds in
    # its yaml): the same but at the thresholds (the two roundings differ there)
    occ, free = 100 * saved.occupied_thresh, 100 * saved.free_thresh
    trinary = np.where(data < 0, -1, np.where(data >= occ, 100, np.where(data <= free, 0, -1)))
    near = (np.abs(data - occ) <= 1) | (np.abs(data - free) <= 1)
    assert (near | (trinary == saved.data)).all() and (saved.data == 100).sum() > 100
