"""What the subcommands share, so that an option means the same thing everywhere: the source
options (``--sensor``, ``--topic``, ``--port``, ``--sensor-calibration``, ``--idle``), the frame
limit ``--frames``, the progress switch, and the checks of output paths made before any work."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

from ..errors import InputError, SourceError

T = TypeVar("T")

SENSORS = ("auto", "VLP-16", "RS-16")


# --- argparse value types: a bad value is a one-line usage error naming the option ---


def _value(text: str, convert: Any, ok: Any, expected: str) -> Any:
    try:
        v = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text}")
    return v


def positive_int(text: str) -> int:
    """An integer ≥ 1 (frame counts)."""
    return int(_value(text, int, lambda v: v >= 1, "a whole number ≥ 1"))


def port_number(text: str) -> int:
    """A UDP port, 1–65535."""
    return int(_value(text, int, lambda v: 1 <= v <= 65535, "a UDP port 1–65535"))


def seconds(text: str) -> float:
    """A finite duration > 0 (nan and inf are refused: they would wait forever)."""
    return float(_value(text, float, lambda v: math.isfinite(v) and v > 0, "a finite number of seconds > 0"))


def finite_float(text: str) -> float:
    return float(_value(text, float, math.isfinite, "a finite number"))


# --- options ---


def add_source_options(p: argparse.ArgumentParser, *, sensor_default: str = "auto") -> None:
    """The options of every command that reads a capture, a bag or a live stream."""
    p.add_argument(
        "--sensor",
        choices=SENSORS,
        default=sensor_default,
        help=f"sensor model (default: {sensor_default})",
    )
    p.add_argument("--topic", default=None, help="bag topic to read (needed only when a bag has several)")
    p.add_argument(
        "--port", type=port_number, default=None, help="UDP port of the data packets inside a pcap"
    )
    p.add_argument(
        "--sensor-calibration",
        default=None,
        metavar="FILE",
        help="VLP-16 calibration: ROS velodyne_pointcloud YAML or VeloView XML (default: factory table)",
    )
    p.add_argument(
        "--idle", type=seconds, default=None, metavar="S", help="live UDP: stop after S seconds without data"
    )


def add_pose_offset_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pose-offset",
        type=finite_float,
        default=0.0,
        metavar="S",
        help="seconds added to frame times to look up --poses (for a trajectory on another clock)",
    )


def add_frames_option(p: argparse.ArgumentParser, *, default: int | None = None, what: str = "") -> None:
    p.add_argument(
        "--frames",
        type=positive_int,
        default=default,
        metavar="N",
        help=f"stop after N frames{what}" + (f" (default {default})" if default is not None else ""),
    )


def add_progress_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: only when stderr is a terminal)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary on stderr")


def progress_enabled(args: argparse.Namespace) -> bool | None:
    """True / False as asked, None = decide by the terminal (tqdm's rule)."""
    if getattr(args, "quiet", False):
        return False
    return getattr(args, "progress", None)


def progress(
    items: Iterable[T], args: argparse.Namespace, *, desc: str, total: int | None = None, unit: str = "frame"
) -> Iterator[T]:
    """``items`` with a progress bar on stderr (off when stderr is not a terminal, or with
    ``--no-progress`` / ``--quiet``)."""
    from ..progress import bar

    b = bar(desc, total=total, enabled=progress_enabled(args), unit=unit)
    try:
        for x in items:
            yield x
            b.update(1)
    finally:
        b.close()


# --- sources ---


def open_source(args: argparse.Namespace) -> Any:
    """The frames of ``args.source`` with the source options applied."""
    from ..io import open as open_any
    from ..io import source_kind

    kind = source_kind(args.source)
    kw: dict[str, Any] = {}
    if kind == "udp":
        kw["idle_timeout"] = args.idle
        kw["max_frames"] = getattr(args, "frames", None)
    elif args.idle is not None:
        raise InputError(f"--idle: only for a live udp:// source, not a {kind}")
    if kind not in ("rosbag1", "rosbag2") and args.topic is not None:
        raise InputError(f"--topic: only for a ROS bag, not a {kind}")
    if kind != "pcap" and kind != "pcapng" and args.port is not None:
        raise InputError(f"--port: the port of the data packets inside a pcap, not a {kind} source")
    if args.sensor_calibration is not None:
        from ..sensors import load_calibration

        kw["calibration"] = load_calibration(args.sensor_calibration)
    return open_any(args.source, sensor=args.sensor, topic=args.topic, port=args.port, **kw)


def why_no_frames(source: str, it: Any) -> str:
    """Why a source gave no frame, from its skip counters (pcap, bag and UDP readers keep them)."""
    stats = getattr(it, "stats", None)
    stats = dict(stats) if isinstance(stats, dict) else {}
    causes = []
    sensor = getattr(it, "sensor", None)
    sensor_s = f" {sensor}" if isinstance(sensor, str) else ""
    if stats.get("wrong_size"):
        causes.append(
            f"{stats['wrong_size']} datagrams on the data port have the wrong size for a{sensor_s} data "
            "packet (another sensor? try --sensor auto)"
        )
    if stats.get("bad_packets"):
        causes.append(f"{stats['bad_packets']} data packets are corrupt (bad block flag, azimuth or header)")
    if stats.get("other_port"):
        from ..sensors import PORTS

        where = f"; {sensor} data is expected on port {PORTS[sensor]}" if sensor in PORTS else ""
        causes.append(
            f"{stats['other_port']} UDP datagrams went to other ports or are not sensor data "
            f"(wrong --port or --sensor?{where})"
        )
    if stats.get("non_udp"):
        causes.append(f"{stats['non_udp']} records are not UDP over IPv4/IPv6 (another link type?)")
    if stats.get("truncated"):
        causes.append(f"{stats['truncated']} records are cut short")
    if stats.get("bad_messages"):
        first = getattr(it, "first_error", None)
        causes.append(
            f"{stats['bad_messages']} bag messages could not be read" + (f" ({first})" if first else "")
        )
    if stats.get("datagrams") == 0:
        causes.append("no datagram arrived")
    if stats.get("messages") == 0:
        causes.append("the topic holds no message")
    if not causes:
        causes.append("the source holds no data the decoder recognises")
    return f"{source}: no frame decoded: " + "; ".join(causes)


class ExplainedFrames(Iterator[Any]):
    """The frames of ``it`` (its ``stats`` kept readable); when it ends without any, a SourceError
    that says why."""

    def __init__(self, source: str, it: Any) -> None:
        self.source, self.it, self.n = source, it, 0
        self._iter = iter(it)

    @property
    def stats(self) -> Any:
        return getattr(self.it, "stats", None)

    def __next__(self) -> Any:
        try:
            f = next(self._iter)
        except StopIteration:
            if self.n == 0:
                raise SourceError(why_no_frames(self.source, self.it)) from None
            raise
        self.n += 1
        return f


# --- outputs: checked before the work, so that no work is lost to a bad path ---


def output_file(path: str | Path, suffix: str, what: str = "--out") -> Path:
    """The file a command will write: ``suffix`` appended when missing (as numpy does for .npz,
    so that the path reported is the path written); its folder must exist and be writable, and
    the path must not be a folder."""
    p = Path(path)
    if p.suffix.lower() != suffix:
        p = p.with_name(p.name + suffix)
    if p.is_dir():
        raise InputError(f"{what} {path}: a folder; expected a file name ending in {suffix}")
    _writable_parent(p, path, what)
    return p


def _writable_parent(p: Path, path: str | Path, what: str) -> None:
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{what} {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(f"{what} {path}: the folder {parent} is not writable")


def output_dir(path: str | Path, what: str = "--out") -> Path:
    """A folder a command writes into (made, with its parents, when missing)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{what} {path}: an existing file; expected a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{what} {path}: cannot make the folder: {e.strerror}") from None
    if not os.access(p, os.W_OK):
        raise InputError(f"{what} {path}: the folder is not writable")
    return p


def new_output_dir(path: str | Path, what: str = "--out") -> Path:
    """A folder a command creates (a ROS 2 bag): it must not exist, its parent must."""
    p = Path(path)
    if p.exists():
        raise InputError(f"{what} {path}: exists already (written to a new folder, nothing is overwritten)")
    _writable_parent(p, path, what)
    return p
