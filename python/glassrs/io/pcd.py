"""A detection's corrected cloud as a PCL ``.pcd`` file (format version 0.7, ``binary`` or
``ascii``), with the fields of the ROS bag's PointCloud2: x y z intensity (float32), ring (uint16),
label (uint8, :class:`glassrs.Label` ids), time (float32, seconds from the frame's timestamp).

The cloud is unorganised (``HEIGHT 1``): points without a return are left out, the others come in
firing order (column by column, ring 0 first). ``VIEWPOINT`` is the identity: the points are in the
sensor frame. PCL, Open3D, CloudCompare and ``pcl_viewer`` read it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..detect import Detection
from .bag_writer import CLOUD_DTYPE, cloud_points

__all__ = ["write_pcd"]

_PCD_TYPE = {"f": "F", "u": "U", "i": "I"}


def write_pcd(
    path: str | Path,
    detection: Detection,
    intensity: Any = None,
    binary: bool = True,
    *,
    frame: Any = None,
    time_offset: Any = None,
) -> int:
    """Write the detection's points with a return to ``path``; ``intensity`` / ``time_offset``
    ((R, C) like the detection) default to those of ``frame`` (the frame the detection came from),
    else to 0. Returns the number of points written."""
    pts = cloud_points(detection, frame=frame, intensity=intensity, time_offset=time_offset)
    names = list(CLOUD_DTYPE.names or ())
    kinds = [CLOUD_DTYPE[n] for n in names]
    n = len(pts)
    head = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        "# glassrs corrected cloud; label: glassrs.Label ids; time: s from the frame timestamp\n"
        "VERSION 0.7\n"
        f"FIELDS {' '.join(names)}\n"
        f"SIZE {' '.join(str(k.itemsize) for k in kinds)}\n"
        f"TYPE {' '.join(_PCD_TYPE[k.kind] for k in kinds)}\n"
        f"COUNT {' '.join('1' for _ in names)}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
        f"DATA {'binary' if binary else 'ascii'}\n"
    )
    # packed little-endian records in FIELDS order, no padding
    packed = np.empty(n, [(k, CLOUD_DTYPE[k]) for k in names])
    for k in names:
        packed[k] = pts[k]
    with open(path, "wb") as f:
        f.write(head.encode("ascii"))
        if binary:
            f.write(packed.tobytes())
        elif n:
            # floats with 9 significant digits read back as the same float32
            np.savetxt(f, packed, fmt=["%.9g" if k.kind == "f" else "%d" for k in kinds], delimiter=" ")
    return n
