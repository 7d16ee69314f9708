"""Soak of the live path: a VLP-16 stream over UDP at the sensor's own rate, for minutes, through
``glassrs.open("udp://…")`` into the fused pipeline (every cue, the glass map, the grid).

A second process plays the data packets of a simulated walk (encoded by the packet encoder as one
continuous stream) in a loop to 127.0.0.1 at the real packet rate (one packet per 24 firings: 75
packets per 10 Hz rotation of this walk), each lap moved 30 m along x in the poses so the maps keep
changing. Reported: frames,
datagrams received / dropped by the receiver, packets the decoder skipped, frames dropped, latency,
and the resident memory at the start (after 10 s), the end and its maximum.

Run: ``python benches/soak_udp.py --seconds 600``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import socket
import struct
import tempfile
import time

import glassrs
import numpy as np
from glassrs import _core, sim
from glassrs.pipeline import Pipeline, run
from glassrs.sensors import write_pcap
from stream import rss_mib  # the bench beside this one


def stream_packets(frames: list) -> list[bytes]:
    """The data packets of consecutive frames as the sensor sends them (packets straddle the
    frame boundaries): through a capture written by the encoder, read back record by record."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "walk.pcap")
        write_pcap(path, frames, "VLP-16")
        raw = open(path, "rb").read()
    out, o = [], 24  # after the global header
    while o + 16 <= len(raw):
        (incl,) = struct.unpack_from("<I", raw, o + 8)
        rec = raw[o + 16 : o + 16 + incl]
        out.append(rec[42:])  # Ethernet 14 + IPv4 20 + UDP 8
        o += 16 + incl
    return out


def sender(port: int, packets: list[bytes], per_frame: float, seconds: float, start: float) -> None:
    """Send the packets in a loop, each at its due time (10 rotations a second)."""
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dt = 0.1 / per_frame
    total = int(seconds * 10 * per_frame)
    while time.time() < start:
        time.sleep(0.001)
    t0 = time.perf_counter()
    i = 0
    while i < total:
        due = int((time.perf_counter() - t0) / dt) + 1
        while i < min(due, total):
            tx.sendto(packets[i % len(packets)], ("127.0.0.1", port))
            i += 1
        time.sleep(0.0005)
    tx.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="length of the stream (default 60)")
    ap.add_argument("--frames", type=int, default=100, help="rotations of the walk played in a loop")
    args = ap.parse_args()

    frames, truth = sim.scene("office_glass_wall").simulate("VLP-16", frames=args.frames, seed=1000)
    packets = stream_packets(frames)
    per_frame = len(packets) / len(frames)  # 75.34: packets straddle the rotations
    poses = list(truth.poses)

    rx = _core.UdpReceiver("127.0.0.1:0", capacity=1024)
    port = rx.local_addr[1]
    start = time.time() + 1.0
    proc = mp.get_context("spawn").Process(
        target=sender, args=(port, packets, per_frame, args.seconds, start), daemon=True
    )
    proc.start()
    source = glassrs.io.udp.read_udp("127.0.0.1:0", receiver=rx, idle_timeout=2.0)
    counter = iter(range(10**9))

    def pose_of(_frame: object) -> np.ndarray:
        k = next(counter)
        q = np.array(poses[k % len(poses)])
        q[0, 3] += 30.0 * ((k // len(poses)) % 4)  # within the 60 m maps
        return q

    memory: list[tuple[float, float]] = []
    t_start = time.perf_counter()

    def on_result(_r: object, _f: object) -> None:
        now = time.perf_counter() - t_start
        if not memory or now - memory[-1][0] >= 10.0:
            memory.append((now, rss_mib()))

    stats = run(Pipeline(), source, poses=pose_of, on_result=on_result, progress=False)
    proc.join()
    s = stats.summary()
    src = source.stats
    lat = s["latency_ms"]
    rss = [m for t, m in memory if t >= 10.0] or [m for _, m in memory]
    print(f"{platform.processor() or platform.machine()}, {mp.cpu_count()} cores")
    print(
        f"soak {s['wall_s']:.0f} s of 10 Hz VLP-16 over UDP: {s['frames']} frames, "
        f"{src['datagrams']} datagrams received, {src['dropped']} dropped by the receiver, "
        f"{src.get('bad_packets', 0) + src.get('wrong_size', 0)} packets skipped, "
        f"{s['dropped_frames']} frames dropped, {s['bad_frames']} bad; "
        f"latency p50 {lat['p50']:.2f} ms p99 {lat['p99']:.2f} ms max {lat['max']:.2f} ms; "
        f"memory {rss[0]:.0f} MiB at 10 s, {rss[-1]:.0f} MiB at the end, max {max(rss):.0f} MiB"
    )


if __name__ == "__main__":
    main()
