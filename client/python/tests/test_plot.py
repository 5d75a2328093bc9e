"""`python -m jointlimits plot`: the geometry it draws, the pixels of a PNG,
the structure of an SVG, and the command line."""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

# python3-matplotlib comes with scripts/install-deps.sh (and the package's
# `plot` extra): no skipping when it is missing.
import matplotlib.image

from jointlimits import pb
from jointlimits import plot


def _axis_angle(axis, deg):
    a = np.asarray(axis, dtype=float)
    a /= np.linalg.norm(a)
    h = math.radians(deg) / 2
    return np.array([*(a * math.sin(h)), math.cos(h)])


def _set(frames=True) -> pb.LimitSet:
    s = pb.LimitSet(name="test")
    j = s.joints.add(joint="j")
    if frames:
        p = _axis_angle([1, 2, 3], 40)
        c = _axis_angle([-1, 0, 2], 25)
        j.parent_frame.x, j.parent_frame.y, j.parent_frame.z, j.parent_frame.w = p
        j.child_frame.x, j.child_frame.y, j.child_frame.z, j.child_frame.w = c
    for polar, az in [(40, 0), (20, 90), (40, 180), (20, 270)]:
        j.polygon.vertices.add(polar_deg=polar, azimuth_deg=az)
    j.twist.min_deg, j.twist.max_deg = -30, 50
    e = s.joints.add(joint="e")
    e.ellipse.half_angle_x_deg, e.ellipse.half_angle_y_deg = 30, 60
    s.joints.add(joint="free")
    return s


def _pose(limit: plot.JointLimit, psi, alpha, twist):
    """q = P q_c C^-1 with q_c = swing(psi, alpha) twist."""
    a = math.radians(alpha)
    swing = _axis_angle([-math.sin(a), math.cos(a), 0], psi)
    tw = _axis_angle([0, 0, 1], twist)
    qc = plot._mul(swing, tw)
    return plot._mul(plot._mul(limit.parent, qc), plot._conj(limit.child))


def test_boundary_follows_great_arcs():
    limit = plot.joints_of(_set())["j"]
    # At the key orientations, their polar angles.
    np.testing.assert_allclose(limit.boundary_deg(np.array([0, 90, 180, -90])),
                               [40, 20, 40, 20], atol=1e-9)
    # Between them, where the meridian crosses the great circle through the
    # two vertices: found here by bisection on the side test.
    v0 = plot._direction(40, 0)
    v1 = plot._direction(20, 90)
    n = np.cross(v0, v1)
    for alpha in (10.0, 45.0, 80.0):
        lo, hi = 0.0, 179.0
        for _ in range(60):
            mid = (lo + hi) / 2
            if n @ plot._direction(mid, alpha) >= 0:
                lo = mid
            else:
                hi = mid
        assert limit.boundary_deg(np.array([alpha]))[0] == pytest.approx(lo,
                                                                       abs=1e-6)
    # A great arc bends toward the pole between two vertices at equal polar
    # angle: below 40 degrees halfway from 0 to 180 on this side.
    assert limit.boundary_deg(np.array([135.0]))[0] < 40
    e = plot.joints_of(_set())["e"]
    np.testing.assert_allclose(e.boundary_deg(np.array([0, 90, 180])),
                               [30, 60, 30], atol=1e-9)
    free = plot.joints_of(_set())["free"]
    assert free.boundary_deg(np.array([12.0]))[0] == 180.0
    # The drawn edges are on the boundary.
    pts = limit.edges()
    psi, alpha = plot._polar_azimuth(pts)
    np.testing.assert_allclose(psi, limit.boundary_deg(alpha), atol=1e-6)


def test_area_of_a_hemisphere_polygon():
    s = pb.LimitSet(name="h")
    j = s.joints.add(joint="h")
    for az in (0, 90, 180, 270):
        j.polygon.vertices.add(polar_deg=90, azimuth_deg=az)
    assert plot.joints_of(s)["h"].area_sr() == pytest.approx(2 * math.pi,
                                                             rel=1e-6)


def test_analyse_recovers_swing_and_twist_through_the_frames():
    limit = plot.joints_of(_set())["j"]
    q = np.stack([_pose(limit, 15, 40, 10), _pose(limit, 50, 0, 10),
                  _pose(limit, 10, -120, 70)])
    psi, alpha, twist, swing_in, twist_in = limit.analyse(q)
    np.testing.assert_allclose(psi, [15, 50, 10], atol=1e-6)
    np.testing.assert_allclose(alpha, [40, 0, -120], atol=1e-6)
    np.testing.assert_allclose(twist, [10, 10, 70], atol=1e-6)
    assert list(swing_in) == [True, False, True]
    assert list(twist_in) == [True, True, False]
    # q and -q are one rotation.
    np.testing.assert_allclose(limit.analyse(-q)[2], twist, atol=1e-6)


def _rgb_at(png, fig, ax, theta_deg, r):
    """The colour of the saved PNG at a data point of polar axes `ax`."""
    x, y = ax.transData.transform((math.radians(theta_deg), r))
    img = matplotlib.image.imread(png)
    height = img.shape[0]
    return img[int(round(height - y)), int(round(x)), :3]


def test_png_pixels_show_inside_outside_and_the_region(tmp_path):
    s = _set()
    limit = plot.joints_of(s)["j"]
    poses = plot.Poses(np.stack([_pose(limit, 15, 30, 0),
                                 _pose(limit, 45, 160, 0)]), None)
    fig = plot.plot_joint(s, "j", poses)
    png = tmp_path / "j.png"
    fig.savefig(png)
    ax = fig.axes[0]
    inside = _rgb_at(png, fig, ax, 30, 15)
    outside = _rgb_at(png, fig, ax, 160, 45)
    assert inside[1] > inside[0] + 0.2 and inside[1] > inside[2] + 0.1, inside
    assert outside[0] > outside[1] + 0.3 and outside[0] > outside[2] + 0.3, outside
    # The region's fill (light blue) inside the polygon, nothing beyond it.
    region = _rgb_at(png, fig, ax, 200, 25)
    beyond = _rgb_at(png, fig, ax, 225, 42)
    assert region[2] > region[0] + 0.1, region
    assert min(beyond) > 0.95, beyond


def test_svg_parses_and_holds_the_drawn_parts(tmp_path):
    s = _set()
    limit = plot.joints_of(s)["j"]
    poses = plot.Poses(np.stack([_pose(limit, 15, 30, 0),
                                 _pose(limit, 45, 160, 80)]), None)
    svg = tmp_path / "j.svg"
    plot.plot_joint(s, "j", poses).savefig(svg)
    root = ET.parse(svg).getroot()
    assert root.tag.endswith("svg")
    ids = {el.get("id") for el in root.iter()}
    for gid in ("swing-boundary", "swing-region", "key-orientations",
                "swings-inside", "swings-outside", "sphere-boundary",
                "twist-range", "twist-histogram"):
        assert gid in ids, gid


def test_all_joints_on_one_sheet():
    fig = plot.plot_all(_set())
    assert len(fig.axes) == 2 * 3
    assert [a.get_title(loc="left") for a in fig.axes[::2]] == ["j", "e",
                                                                "free"]


def _run(*args):
    return subprocess.run([sys.executable, "-m", "jointlimits", *args],
                          capture_output=True, text=True, timeout=300)


def test_command_line(tmp_path):
    s = _set()
    limits = tmp_path / "set.json"
    from google.protobuf import json_format
    limits.write_text(json_format.MessageToJson(s))
    limit = plot.joints_of(s)["j"]
    q = [_pose(limit, 15, 30, 0), _pose(limit, 45, 160, 0)]
    poses = tmp_path / "poses.csv"
    poses.write_text("frame,joint,x,y,z,w\n" + "".join(
        f"{i},j,{a},{b},{c},{d}\n" for i, (a, b, c, d) in enumerate(q)))
    out = tmp_path / "j.png"
    r = _run("plot", str(limits), "--joint", "j", "--poses", str(poses),
             "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sheet = tmp_path / "all.svg"
    r = _run("plot", str(limits), "--all", "--poses", str(poses), "--out",
             str(sheet))
    assert r.returncode == 0, r.stderr
    ET.parse(sheet)
    # A result CSV's status column is the verdict drawn (here: both out).
    result = tmp_path / "result.csv"
    result.write_text("frame,joint,x,y,z,w,status,swing_excess_deg,"
                      "twist_excess_deg\n" + "".join(
                          f"{i},j,{a},{b},{c},{d},1,1,0\n"
                          for i, (a, b, c, d) in enumerate(q)))
    loaded = plot.load_poses(str(result), ["j", "e", "free"])
    assert list(loaded["j"].status) == [1, 1]
    v = plot._verdicts(limit, loaded["j"])
    assert not v[3].any()
    # Errors.
    r = _run("plot", str(limits), "--joint", "nope", "--out", str(out))
    assert r.returncode == 3 and 'joint "nope" is not in set "test"' in r.stderr
    r = _run("plot", str(limits), "--joint", "j", "--out", str(tmp_path / "x.gif"))
    assert r.returncode == 2 and "must be .png or .svg" in r.stderr
    r = _run("plot", str(tmp_path / "none.json"), "--joint", "j", "--out", str(out))
    assert r.returncode == 3
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,joint,x,y,z,w\n0,j,1,2,three,4\n")
    r = _run("plot", str(limits), "--joint", "j", "--poses", str(bad), "--out",
             str(out))
    assert r.returncode == 3 and "bad.csv:2" in r.stderr
    r = _run()
    assert r.returncode == 2 and "usage" in r.stdout
