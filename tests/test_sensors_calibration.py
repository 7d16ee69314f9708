"""Calibration files (ROS velodyne_pointcloud YAML, VeloView XML) against the published VLP-16 table."""

from __future__ import annotations

import math
import subprocess
import sys

import glassrs
import numpy as np
import pytest
from conftest import data_path
from glassrs import sensors

CAPTURE = ("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap")


def published_vlp16() -> list[float]:
    """The VLP-16 manual's vertical angles by laser id: -15..15 in 2° steps, interleaved
    (even ids -15, -13, ..., -1; odd ids 1, 3, ..., 15)."""
    return [float(k - 15 if k % 2 == 0 else k) for k in range(16)]


def ros_yaml(elevation_deg, rot_deg=None, extra: str = "", resolution: str = "0.002") -> str:
    """A calibration in the ROS velodyne_pointcloud layout (angles in radians)."""
    rot_deg = rot_deg or [0.0] * len(elevation_deg)
    lines = ["lasers:"]
    for k, (e, r) in enumerate(zip(elevation_deg, rot_deg, strict=True)):
        lines.append(
            f"- {{dist_correction: 0.0, dist_correction_x: 0.0, dist_correction_y: 0.0, "
            f"focal_distance: 0.0, focal_slope: 0.0, horiz_offset_correction: 0.0, laser_id: {k}, "
            f"max_intensity: 255, min_intensity: 0, rot_correction: {math.radians(r)!r}, "
            f"vert_correction: {math.radians(e)!r}, vert_offset_correction: 0.0{extra}}}"
        )
    lines += [f"num_lasers: {len(elevation_deg)}", f"distance_resolution: {resolution}", ""]
    return "\n".join(lines)


def veloview_xml(elevation_deg, rot_deg=None, dist_cm: float = 0.0) -> str:
    """A calibration in VeloView's boost-serialisation layout (angles in degrees)."""
    rot_deg = rot_deg or [0.0] * len(elevation_deg)
    items = []
    for k, (e, r) in enumerate(zip(elevation_deg, rot_deg, strict=True)):
        attrs = ' class_id="7" tracking_level="1" version="1" object_id="_1"' if k == 0 else ""
        items.append(
            f"<item{attrs}><px><id_>{k}</id_><rotCorrection_>{r!r}</rotCorrection_>"
            f"<vertCorrection_>{e!r}</vertCorrection_><distCorrection_>{dist_cm!r}</distCorrection_>"
            "<distCorrectionX_>0</distCorrectionX_><distCorrectionY_>0</distCorrectionY_>"
            "<vertOffsetCorrection_>0</vertOffsetCorrection_><horizOffsetCorrection_>0</horizOffsetCorrection_>"
            "<focalDistance_>0</focalDistance_><focalSlope_>0</focalSlope_>"
            "<minIntensity_>0</minIntensity_><maxIntensity_>255</maxIntensity_></px></item>"
        )
    return (
        '<?xml version="1.0" encoding="UTF-8" standalone="yes" ?>\n'
        "<!DOCTYPE boost_serialization>\n"
        '<boost_serialization signature="serialization::archive" version="4">\n'
        '<DB class_id="0" tracking_level="1" version="0" object_id="_0">\n'
        "<distLSB_>0.2</distLSB_>\n"
        f'<points_ class_id="5" tracking_level="0" version="0"><count>{len(items)}</count>'
        "<item_version>1</item_version>\n"
        + "\n".join(items)
        + "\n</points_>\n</DB>\n</boost_serialization>\n"
    )


def decode(calibration=None) -> list[glassrs.Frame]:
    return list(glassrs.read_pcap(data_path(*CAPTURE), calibration=calibration))


@pytest.mark.parametrize("fmt", ["yaml", "xml"])
def test_published_table_decodes_like_the_built_in_default(tmp_path, fmt):
    path = tmp_path / f"VLP-16.{fmt}"
    path.write_text(ros_yaml(published_vlp16()) if fmt == "yaml" else veloview_xml(published_vlp16()))
    cal = sensors.load_calibration(path)
    assert cal["elevation_deg"] == pytest.approx(published_vlp16(), abs=1e-12)
    assert cal["azimuth_offset_deg"] == [0.0] * 16
    ref, got = decode(), decode(cal)
    assert len(ref) == len(got) > 1
    for a, b in zip(ref, got, strict=True):
        for name in ("range", "x", "y", "z", "intensity", "time_offset", "azimuth_deg"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("fmt", ["yaml", "xml"])
def test_changed_angles_move_the_points_analytically(tmp_path, fmt):
    # laser 0 (lowest ring) tilted from -15° to -14°, laser 1 (ring 8, +1°) turned by 1.5°
    el, rot = published_vlp16(), [0.0] * 16
    el[0], rot[1] = -14.0, 1.5
    path = tmp_path / f"changed.{fmt}"
    path.write_text(ros_yaml(el, rot) if fmt == "yaml" else veloview_xml(el, rot))
    ref, got = decode()[1], decode(sensors.load_calibration(path))[1]
    np.testing.assert_array_equal(ref.range, got.range)
    ok = np.isfinite(ref.range)
    # ring 0: z = r sin(-14°), horizontal distance r cos(-14°), the azimuth unchanged
    r0 = got.range[0][ok[0]]
    np.testing.assert_allclose(got.z[0][ok[0]], r0 * math.sin(math.radians(-14.0)), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        np.hypot(got.x[0], got.y[0])[ok[0]], r0 * math.cos(math.radians(-14.0)), rtol=1e-5, atol=1e-6
    )
    np.testing.assert_allclose(
        np.arctan2(got.y[0], got.x[0])[ok[0]], np.arctan2(ref.y[0], ref.x[0])[ok[0]], atol=1e-5
    )
    # ring 8: the offset is subtracted from the clockwise sensor azimuth, so the ROS azimuth
    # (counter-clockwise) grows by 1.5°; z is unchanged
    turn = np.angle(np.exp(1j * (np.arctan2(got.y[8], got.x[8]) - np.arctan2(ref.y[8], ref.x[8]))))
    np.testing.assert_allclose(np.degrees(turn[ok[8]]), 1.5, atol=1e-3)
    np.testing.assert_array_equal(got.z[8], ref.z[8])
    # every other ring is untouched
    for r in set(range(16)) - {0, 8}:
        np.testing.assert_array_equal(got.x[r], ref.x[r])
        np.testing.assert_array_equal(got.z[r], ref.z[r])


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
]>
<boost_serialization><DB><points_><item><px><id_>&lol3;</id_></px></item></points_></DB></boost_serialization>
"""
EXTERNAL_ENTITY = """<?xml version="1.0"?>
<!DOCTYPE x [<!ENTITY ext SYSTEM "file:///etc/passwd">]>
<boost_serialization><DB><distLSB_>&ext;</distLSB_></DB></boost_serialization>
"""


def _bad_files():
    el = published_vlp16()
    good_yaml = ros_yaml(el)
    return {
        "yaml missing vert_correction": (
            good_yaml.replace("vert_correction", "vert_corr", 1),
            "vert_correction",
        ),
        "yaml 15 lasers": (ros_yaml(el[:15]), "15 lasers"),
        "yaml non-numeric": (
            good_yaml.replace("rot_correction: 0.0", "rot_correction: abc", 1),
            "rot_correction",
        ),
        "yaml degrees for radians": (good_yaml.replace(repr(math.radians(-15.0)), "-15.0", 1), "unit"),
        "yaml distance unit": (ros_yaml(el, resolution="0.2"), "distance_resolution"),
        "yaml distance correction": (
            good_yaml.replace("dist_correction: 0.0", "dist_correction: 0.1", 1),
            "dist_correction",
        ),
        "yaml duplicate id": (good_yaml.replace("laser_id: 1,", "laser_id: 0,", 1), "laser id 0"),
        "yaml not yaml": ("lasers: [\n", "YAML"),
        "xml missing vertCorrection_": (
            veloview_xml(el).replace("vertCorrection_", "vc_", 2),
            "vertCorrection_",
        ),
        "xml 17 lasers": (veloview_xml([*el, 0.0]), "17 lasers"),
        "xml non-numeric": (
            veloview_xml(el).replace("<rotCorrection_>0.0<", "<rotCorrection_>one<", 1),
            "rotCorrection_",
        ),
        "xml angle out of range": (veloview_xml([e * 20 for e in el]), "unit"),
        "xml distance correction": (veloview_xml(el, dist_cm=1.5), "distCorrection_"),
        "xml distance unit": (veloview_xml(el).replace("<distLSB_>0.2<", "<distLSB_>0.4<"), "distLSB_"),
        "xml entity expansion": (BILLION_LAUGHS, "refused"),
        "xml external entity": (EXTERNAL_ENTITY, "refused"),
        "xml broken": ("<boost_serialization><DB>", "XML"),
        "xml other document": ("<html><body/></html>", "<points_>"),
    }


@pytest.mark.parametrize("case", sorted(_bad_files()))
def test_malformed_files_are_format_errors_naming_file_and_field(tmp_path, case):
    text, field = _bad_files()[case]
    path = tmp_path / "bad_calibration"
    path.write_text(text)
    with pytest.raises(glassrs.FormatError) as e:
        sensors.load_calibration(path)
    assert str(path) in str(e.value) and field in str(e.value), str(e.value)


def test_missing_file_is_a_source_error(tmp_path):
    with pytest.raises(glassrs.SourceError, match="absent.yaml"):
        sensors.load_calibration(tmp_path / "absent.yaml")


def test_info_reads_a_calibration_file(tmp_path):
    pcap = data_path(*CAPTURE)
    cal = tmp_path / "VLP16db.yaml"
    cal.write_text(ros_yaml(published_vlp16()))
    run = [sys.executable, "-m", "glassrs", "info", str(pcap), "--no-progress"]
    ref = subprocess.run(run, capture_output=True, text=True, check=True).stdout
    got = subprocess.run(
        [*run, "--sensor-calibration", str(cal)], capture_output=True, text=True, check=True
    ).stdout
    assert got == ref and "frames" in got
    bad = tmp_path / "bad.yaml"
    bad.write_text(ros_yaml(published_vlp16()[:15]))
    out = subprocess.run([*run, "--sensor-calibration", str(bad)], capture_output=True, text=True)
    assert out.returncode != 0 and "15 lasers" in out.stderr
