"""Checks of make_vectors.py's staleness comparison (--check): it tolerates
what another machine's rounding moves and nothing a consumer could notice.
Each test copies the committed vectors, changes one thing and compares."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import jlref
import make_vectors

VECTORS = Path(__file__).resolve().parents[1] / "vectors"
TOL = make_vectors.REGEN_TOL_DEG


@pytest.fixture
def fresh(tmp_path):
    """A copy of the committed vectors to change."""
    out = tmp_path / "fresh"
    shutil.copytree(VECTORS, out)
    return out


def edit(path, change):
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


def turned(q, angle_deg):
    """q followed by a rotation of angle_deg about an oblique axis."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    return [float(c) for c in jlref.qmul(q, jlref.axis_angle(axis, angle_deg))]


def compare(fresh):
    return make_vectors.compare_dirs(VECTORS, fresh)


def test_a_copy_is_up_to_date(fresh):
    assert compare(fresh) == 0


def test_rewritten_with_other_formatting_is_up_to_date(fresh):
    edit(fresh / "polygon_8_radial.json", lambda d: None)
    assert compare(fresh) == 0


@pytest.mark.parametrize("angle, rc", [(0.3 * TOL, 0), (3 * TOL, 1), (1e-4, 1)])
def test_a_clamped_rotation_moved(fresh, angle, rc):
    def change(d):
        r = d["expected"]["rotations"]
        r[8:12] = turned(r[8:12], angle)
    edit(fresh / "ellipse_elbow_nearest.json", change)
    assert compare(fresh) == rc


@pytest.mark.parametrize("key", ["swing_excess_deg", "twist_excess_deg"])
@pytest.mark.parametrize("delta, rc", [(0.3 * TOL, 0), (3 * TOL, 1)])
def test_an_excess_moved(fresh, key, delta, rc):
    path = fresh / "polygon_triangle_radial.json"
    doc = json.loads(path.read_text())
    i = next(i for i, v in enumerate(doc["expected"][key]) if 0 < v < 10)

    def change(d):
        d["expected"][key][i] += delta
    edit(path, change)
    assert compare(fresh) == rc


def test_a_changed_status_is_stale(fresh):
    def change(d):
        d["expected"]["status"][3] ^= jlref.SWING_OUTSIDE
    edit(fresh / "polygon_8_nearest.json", change)
    assert compare(fresh) == 1


@pytest.mark.parametrize("flag", ["near_boundary", "near_180", "near_tie"])
def test_a_changed_flag_is_stale(fresh, flag):
    def change(d):
        d[flag][0] ^= 1
    edit(fresh / "edge_cases_nearest.json", change)
    assert compare(fresh) == 1


def test_an_input_one_float32_ulp_off_is_stale(fresh):
    def change(d):
        x = np.float32(d["rotations"][0])
        d["rotations"][0] = float(np.nextafter(x, np.float32(2)))
    edit(fresh / "twist_ranges.json", change)
    assert compare(fresh) == 1


def test_changed_options_and_counts_are_stale(fresh):
    edit(fresh / "none_twist.json",
         lambda d: d["options"].update(projection=jlref.NEAREST))
    assert compare(fresh) == 1
    shutil.copy(VECTORS / "none_twist.json", fresh / "none_twist.json")
    edit(fresh / "none_twist.json", lambda d: d["expected"]["status"].pop())
    assert compare(fresh) == 1


def test_loose_tolerances(fresh):
    path = fresh / "edge_cases_radial.json"
    doc = json.loads(path.read_text())
    assert doc["loose_tol_deg"], "the case has loose tolerances to change"
    i, v = next(iter(doc["loose_tol_deg"].items()))
    step = 10.0 ** (math.floor(math.log10(v)) - 1)
    edit(path, lambda d: d["loose_tol_deg"].update({i: v + step}))
    assert compare(fresh) == 0  # one step of the 2-digit rounding up
    edit(path, lambda d: d["loose_tol_deg"].update({i: v + 3 * step}))
    assert compare(fresh) == 1
    edit(path, lambda d: d["loose_tol_deg"].pop(i))
    assert compare(fresh) == 1


def test_missing_and_extra_files_are_stale(fresh):
    (fresh / "none_none.json").unlink()
    assert compare(fresh) == 1
    shutil.copy(VECTORS / "none_none.json", fresh / "none_none.json")
    shutil.copy(VECTORS / "none_none.json", fresh / "none_none_again.json")
    assert compare(fresh) == 1
