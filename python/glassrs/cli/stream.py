"""``glassrs stream SOURCE``: fused glass detection at sensor rate with a persistent glass map."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from . import _common

DESCRIPTION = """\
Run the fused glass pipeline over SOURCE, frame by frame: every cue (ring variance, intensity +
structure, dual-return gap, and the glass map of panes seen earlier), their fusion into one glass
probability and label per point, the correction of the cloud (beams through glass moved onto the
pane), a glass-aware occupancy grid and a persistent glass map.

SOURCE is a pcap / pcapng capture, a ROS 1 .bag, a ROS 2 bag folder, udp://HOST:PORT (a live
sensor), or sim:SCENE (a built-in simulated scene, streamed through the real packet path:
simulated, encoded to sensor packets and decoded; see `glassrs sim --list`; with --out the
capture and the truth are kept as capture.pcap and truth.npz).

Poses (sensor -> world) come from --poses (a TUM file), from the simulator for sim: sources, or,
with --odometry, from KISS-ICP LiDAR odometry run on the points not labelled behind glass. Without
poses every frame is labelled by its own cues and no maps are built.
"""


EPILOG = """\
examples:
  glassrs stream sim:office_glass_wall --out run/ --rerun run.rrd      (no data needed)
  glassrs stream capture.pcap --poses capture.tum --out run/ --clouds pcd
  glassrs stream run_2024-05-01/ --topic /velodyne_packets --odometry --bag run_glass/
  glassrs stream udp://0.0.0.0:2368 --odometry --out live/ --rerun spawn   (Ctrl-C stops it)
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "stream",
        help="fused glass detection at sensor rate: labels, corrected clouds, glass-aware maps, rerun",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("source", help="capture, bag, udp://HOST:PORT or sim:SCENE")
    p.add_argument("--poses", metavar="TUM", help="sensor poses as a TUM trajectory (t tx ty tz qx qy qz qw)")
    p.add_argument(
        "--odometry", action="store_true", help="poses from KISS-ICP on the points not behind glass (extra)"
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="write detections, clouds, maps, stats here (made if missing)"
    )
    p.add_argument("--rerun", metavar="FILE.rrd|spawn", help="log every step to rerun (a file, or a viewer)")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="pace files at the sensor's rate and drop frames that come late",
    )
    p.add_argument(
        "--cues", metavar="LIST", help="comma-separated cues (default: every cue); 'map' is the glass map"
    )
    p.add_argument(
        "--config",
        metavar="FILE.json",
        help="pipeline parameters overriding glassrs.pipeline.defaults(): fusion, map, grid "
        '(e.g. {"fusion": {"weights": {"ring": 0.3}}}: see docs/stream.md)',
    )
    _common.add_frames_option(p, what="; a sim: source simulates N frames (default 100)")
    p.add_argument("--seed", type=int, default=1000, help="seed of a sim: source (default 1000)")
    _common.add_source_options(p)
    _common.add_pose_offset_option(p)
    p.add_argument(
        "--clouds",
        nargs="?",
        const="ply",
        choices=("ply", "pcd"),
        help="also write each corrected, labelled cloud to DIR/clouds as PLY (default) or PCD",
    )
    p.add_argument(
        "--bag",
        metavar="DIR",
        help="also write a ROS 2 bag (a new folder, mcap): labelled clouds (sensor_msgs/PointCloud2 "
        "on /glassrs/cloud), poses (/glassrs/pose, /tf) and the final map (nav_msgs/OccupancyGrid on "
        "/glassrs/map)",
    )
    _common.add_progress_option(p)
    p.set_defaults(func=run)


def _cues(arg: str | None) -> tuple[list[str] | None, bool]:
    from ..pipeline import defaults

    if arg is None:
        return None, True
    names = [c.strip() for c in arg.split(",") if c.strip()]
    if not names:
        raise InputError("--cues: expected a comma-separated list of cues, got nothing")
    known = [c["method"] for c in defaults()["cues"]] + ["map"]
    from ..detect import methods

    known = sorted(set(known) | set(methods()))
    bad = [n for n in names if n not in known]
    if bad:
        raise InputError(f"--cues: expected names among {known}, got {bad}")
    return [n for n in names if n != "map"], "map" in names


def _sim_source(name: str, args: argparse.Namespace, scratch: Path) -> tuple[Any, Any, Any]:
    """Frames of a simulated scene through the packet path, their poses, and the truth."""
    import glassrs

    from .. import sim
    from ..sensors import write_pcap

    sensor = "VLP-16" if args.sensor in (None, "auto") else args.sensor
    n = 100 if args.frames is None else args.frames
    frames, truth = sim.scene(name).simulate(sensor, frames=n, seed=args.seed)
    cap = scratch / "capture.pcap"
    write_pcap(cap, frames, sensor)
    truth.save_npz(scratch / "truth.npz")
    decoded = list(glassrs.open(str(cap)))
    if len(decoded) != len(frames):
        raise InputError(f"sim:{name}: expected {len(frames)} decoded frames, got {len(decoded)}")
    return decoded, list(truth.poses), truth


def run(args: argparse.Namespace) -> int:

    from ..pipeline import Pipeline
    from ..pipeline import run as run_pipeline

    cues, use_map = _cues(args.cues)
    out: Path | None = _common.output_dir(args.out) if args.out is not None else None
    bag = _common.new_output_dir(args.bag, "--bag") if args.bag is not None else None
    if args.clouds and out is None:
        raise InputError("--clouds: needs --out DIR (the clouds go to DIR/clouds)")
    scratch = Path(tempfile.mkdtemp(prefix="glassrs-stream-"))
    truth = None
    pose_list: list[Any] | None = None
    max_frames = args.frames
    if args.source.startswith("sim:"):
        frames, pose_list, truth = _sim_source(args.source[4:], args, out if out is not None else scratch)
        max_frames = None
    else:
        frames = _common.ExplainedFrames(args.source, _common.open_source(args))
    config = None
    if args.config:
        try:
            config = json.loads(Path(args.config).read_text())
        except (OSError, ValueError) as e:
            raise InputError(
                f"--config {args.config}: expected a JSON file of pipeline parameters ({e})"
            ) from e
        if not isinstance(config, dict):
            raise InputError(f"--config {args.config}: expected a JSON object, got {type(config).__name__}")
        for k in ("cues", "glass_map"):
            if k in config:
                raise InputError(f"--config {args.config}: {k!r} is set by --cues, not the config file")
    pipe = Pipeline(cues, glass_map=use_map, config=config)

    poses_of: Any = None
    if args.poses:
        from ..trajectory import TumPoses

        lookup = TumPoses(args.poses, offset_s=args.pose_offset)

        def poses_of(frame: Any) -> Any:
            return lookup(float(frame.timestamp))

    elif pose_list is not None:
        it = iter(pose_list)

        def poses_of(frame: Any) -> Any:
            return next(it)

    elif args.odometry:
        from ..odometry import GlassAwareOdometry

        odo = GlassAwareOdometry()

        def poses_of(frame: Any) -> Any:
            return odo.predict(frame)

    sinks = _Sinks(out, bag, args, pipe, truth)
    try:
        stats = run_pipeline(
            pipe,
            frames,
            poses=poses_of,
            realtime=args.realtime,
            on_result=sinks.add,
            progress=_common.progress_enabled(args),
            max_frames=max_frames,
            stop_on_interrupt=True,
        )
    finally:
        summary_extra = sinks.close()
    summary = {**stats.summary(), **summary_extra}
    if out is not None:
        (out / "stats.json").write_text(json.dumps(summary, indent=2) + "\n")
    lat = summary["latency_ms"]
    if stats.interrupted:
        print("stopped by Ctrl-C: the outputs hold every frame processed until then", file=sys.stderr)
    print(
        f"frames {summary['frames']}  dropped {summary['dropped_frames']}  bad {summary['bad_frames']}  "
        f"latency p50 {lat['p50']:.2f} ms  p99 {lat['p99']:.2f} ms  max {lat['max']:.2f} ms"
    )
    for err in stats.errors[:5]:
        print(f"  {err}", file=sys.stderr)
    if "table" in summary_extra:
        print(_table(summary_extra["table"]))
    if out is not None:
        print(f"outputs in {out}/: {', '.join(sorted(p.name for p in out.iterdir()))}")
    if stats.frames == 0:
        raise InputError(f"source {args.source!r}: no frame could be processed")
    return 0


def _table(rows: dict[str, dict[str, float]]) -> str:
    head = f"{'cue':<10} {'through glass':>14} {'on the pane':>12} {'other rejected':>15} {'RMSD m':>8}"
    lines = [head]
    for name, r in rows.items():
        lines.append(
            f"{name:<10} {100 * r['through_glass_detected']:>13.1f}% "
            f"{100 * r['glass_surface_detected']:>11.1f}% "
            f"{100 * r['other_rejected']:>14.2f}% {r['rmsd_m']:>8.4f}"
        )
    return "\n".join(lines)


class _Sinks:
    """Where each result goes: the detection file, clouds, rerun, the score against the truth."""

    def __init__(
        self, out: Path | None, bag: Path | None, args: argparse.Namespace, pipe: Any, truth: Any
    ) -> None:
        from ..outputs import DetectionWriter

        self.out, self.pipe, self.truth = out, pipe, truth
        self.writer = DetectionWriter(out / "detections.npz") if out is not None else None
        self.clouds = out / "clouds" if (out is not None and args.clouds) else None
        self.cloud_format = args.clouds
        if self.clouds is not None:
            self.clouds.mkdir(exist_ok=True)
        self.bag = None
        if bag is not None:
            from ..io.bag_writer import RosbagWriter

            self.bag = RosbagWriter(bag).open()
        self.viz = None
        if args.rerun:
            from ..viz import RerunLogger

            self.viz = RerunLogger(args.rerun)
        self.times: list[float] = []
        self.poses: list[np.ndarray] = []
        self.counts: dict[str, Any] = {}

    def add(self, r: Any, frame: Any) -> None:
        d = r.detection
        if self.writer is not None:
            self.writer.add(d)
        if self.clouds is not None:
            if self.cloud_format == "pcd":
                from ..io.pcd import write_pcd

                write_pcd(self.clouds / f"{r.index:06d}.pcd", d, frame=frame)
            else:
                from ..outputs import write_ply

                write_ply(self.clouds / f"{r.index:06d}.ply", d, np.asarray(frame.intensity))
        if self.bag is not None:
            self.bag.write(d, frame=frame)
        if r.pose is not None:
            self.times.append(d.timestamp_s)
            self.poses.append(np.asarray(r.pose))
        if self.viz is not None:
            self.viz.log(r, self.pipe)
        if self.truth is not None:
            self._score(r)

    def _score(self, r: Any) -> None:
        from ..metrics import Counts, frame_counts

        t = self.truth
        k = r.index
        c = t.labels.shape[2]
        args = (t.labels[k], t.range_m[k], t.glass_range_m[k], t.pane_id[k])
        named = [(n, r.cue_labels[i], r.cue_range[i]) for i, n in enumerate(r.cue_names)]
        named.append(("fused", r.detection.labels, r.detection.range_m))
        for name, lab, rng in named:
            cnt = frame_counts(lab[:, :c], rng[:, :c], *args)
            self.counts[name] = self.counts.get(name, Counts()) + cnt

    def close(self) -> dict[str, Any]:
        from ..metrics import rates

        extra: dict[str, Any] = {}
        if self.viz is not None:
            self.viz.log_maps(self.pipe)
            self.viz.close()
            extra["rerun_s"] = self.viz.seconds
        if self.writer is not None:
            self.writer.close()
        if self.bag is not None:
            occ = self.pipe.occupancy()
            if occ is not None:
                self.bag.write_grid(occ)
            self.bag.close()
        if self.out is not None:
            self._maps()
        if self.counts:
            extra["table"] = {k: rates(v) for k, v in self.counts.items()}
        return extra

    def _maps(self) -> None:
        from ..maps import save_keepout
        from ..outputs import map_picture, write_glass_map
        from ..trajectory import write_tum

        out = self.out
        assert out is not None
        if self.poses:
            write_tum(out / "trajectory.tum", np.asarray(self.times), np.stack(self.poses))
        occ = self.pipe.occupancy()
        gm = self.pipe.glass_map()
        if occ is None:
            return
        occ.save(out / "map.yaml")
        glass = np.zeros(occ.data.shape, bool)
        if gm is not None:
            write_glass_map(out / "glass_map.npz", gm)
            # the glass map's cells on the occupancy grid's cells
            x0, y0, _ = occ.origin
            i, j = np.nonzero(gm.glass_cells())
            gx = gm.origin[0] + (j + 0.5) * gm.resolution
            gy = gm.origin[1] + (i + 0.5) * gm.resolution
            ci = np.floor((gy - y0) / occ.resolution).astype(int)
            cj = np.floor((gx - x0) / occ.resolution).astype(int)
            ok = (ci >= 0) & (cj >= 0) & (ci < glass.shape[0]) & (cj < glass.shape[1])
            r = max(0, int(round(gm.resolution / occ.resolution / 2)))
            for di in range(-r, r + 1):
                for dj in range(-r, r + 1):
                    glass[
                        np.clip(ci[ok] + di, 0, glass.shape[0] - 1),
                        np.clip(cj[ok] + dj, 0, glass.shape[1] - 1),
                    ] = True
        save_keepout(out / "keepout.yaml", occ, glass)
        map_picture(occ.data, glass, out / "map.png")
