"""VLP-16 decoding: one 10 Hz rotation (75 data packets → 28,800 points), glassrs vs velodyne-decoder.

Run: ``python benches/decode.py`` (after ``maturin develop --release``). Prints a Markdown table of
median and minimum times and the ratios, all measured in the same run on the same packets (on a
busy machine the minimum is the steadier figure).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import timeit
from pathlib import Path

import glassrs
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("GLASSRS_DATA", ROOT.parent / "shared" / "data"))
CAPTURE = DATA / "vlp16_pcap_small" / "rust-lidar-utils_velodyne_vlp16.pcap"


def data_packets(path: Path, n: int) -> tuple[list[bytes], list[float]]:
    """The first ``n`` VLP-16 data payloads (UDP 2368) of a classic pcap, with their capture times."""
    raw = path.read_bytes()
    off, out, stamps = 24, [], []
    while off + 16 <= len(raw) and len(out) < n:
        sec, usec, incl, _ = np.frombuffer(raw[off : off + 16], "<u4")
        rec = raw[off + 16 : off + 16 + int(incl)]
        off += 16 + int(incl)
        if len(rec) == 42 + 1206 and int.from_bytes(rec[36:38], "big") == 2368:
            p = bytearray(rec[42:])
            p[1205] = 0x22  # velodyne-decoder insists on the VLP-16 product byte
            out.append(bytes(p))
            stamps.append(float(sec) + float(usec) * 1e-6)
    return out, stamps


def times_us(fn, number: int, repeat: int) -> tuple[float, float]:
    """Median and minimum of ``repeat`` timings of ``number`` calls, µs per call."""
    t = np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6
    return float(np.median(t)), float(t.min())


def machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        name = next(line.split(":", 1)[1].strip() for line in out.splitlines() if "Model name" in line)
    except (OSError, subprocess.CalledProcessError, StopIteration):
        name = platform.processor() or "unknown CPU"
    isa = os.environ.get("GLASSRS_ISA", "the CPU's widest")
    return f"{name}, {os.cpu_count()} cores, Python {platform.python_version()}, GLASSRS_ISA={isa}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--packets", type=int, default=75)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--number", type=int, default=20)
    args = ap.parse_args()
    if not CAPTURE.exists():
        print(f"needs the shared data set: {CAPTURE} is absent", file=sys.stderr)
        return 2
    import velodyne_decoder as vd

    packets, stamps = data_packets(CAPTURE, args.packets)
    frame = glassrs.decode_scan(packets, stamps)

    def glassrs_scan():
        glassrs.decode_scan(packets, stamps)

    def glassrs_stream():
        d = glassrs.PacketDecoder("VLP-16")
        for p, t in zip(packets, stamps, strict=True):
            d.push(p, t)
        d.finish()

    vd_packets = vd.PacketVector([vd.VelodynePacket(t, p) for p, t in zip(packets, stamps, strict=True)])
    vd_decoder = vd.ScanDecoder(vd.Config(model=vd.Model.VLP16))
    _, cloud = vd_decoder.decode(vd_packets)

    def peer():
        vd_decoder.decode(vd_packets)

    shape = (frame.rings, frame.columns)

    def floor():
        # what any decoder into this frame layout pays: 6 float32 + 1 uint8 arrays written once
        for _ in range(6):
            np.full(shape, 1.0, np.float32)
        np.full(shape, 1, np.uint8)

    rows = [
        ("velodyne-decoder `ScanDecoder.decode`", times_us(peer, args.number, args.repeat)),
        ("glassrs `decode_scan`", times_us(glassrs_scan, args.number, args.repeat)),
        (
            "glassrs `PacketDecoder.push` per packet",
            times_us(glassrs_stream, args.number, args.repeat),
        ),
    ]
    rows.append(
        (
            "memory floor: allocate + fill the 7 frame arrays (numpy)",
            times_us(floor, args.number, args.repeat),
        )
    )
    base, base_min = rows[0][1]
    print(
        f"machine: {machine()}; {len(packets)} packets, glassrs {frame.valid_points} points "
        f"({frame.rings}×{frame.columns}), velodyne-decoder {len(cloud)} points"
    )
    print()
    print("| decoder | median (µs) | min (µs) | speed-up vs velodyne-decoder (median / min) |")
    print("|---|---:|---:|---:|")
    for name, (t, t_min) in rows:
        print(f"| {name} | {t:.1f} | {t_min:.1f} | {base / t:.1f}× / {base_min / t_min:.1f}× |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
