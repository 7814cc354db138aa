import itertools
import json
import math

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.core.fileio import dumps_json
from tricycle_workbench.plant.maps import ReflectorMap, default_lab_map, load_map
from tricycle_workbench.plant.robot import default_robot


def _track_points_c(n=300):
    """The paper's track for C, built here independently: start (8, 4) heading +x."""
    r, s_arc = 1.24, 1.24 * math.pi / 2
    s = np.linspace(0.0, s_arc + 3.0, n)
    a = np.minimum(s, s_arc) / r
    x = np.where(s < s_arc, 8.0 + r * np.sin(a), 9.24)
    y = np.where(s < s_arc, 5.24 - r * np.cos(a), 5.24 + (s - s_arc))
    return np.column_stack([x, y])


def _circumcircle(a, b, c):
    # Perpendicular-bisector intersection, solved as a 2x2 linear system.
    m = np.array([b - a, c - a])
    rhs = 0.5 * np.array([b @ b - a @ a, c @ c - a @ a])
    centre = np.linalg.solve(m, rhs)
    return centre, float(np.linalg.norm(a - centre))


def test_default_lab_layout():
    m = default_lab_map()
    assert len(m) == 8 and len(set(m.ids)) == 8
    x, y = m.xy[:, 0], m.xy[:, 1]
    assert np.all((x >= 0) & (x <= 20) & (y >= 0) & (y <= 12))
    on_wall = (x == 0) | (x == 20) | (y == 0) | (y == 12)
    assert on_wall.sum() >= 6  # walls, the rest on columns


def test_track_sees_enough_reflectors_with_good_geometry():
    m, robot = default_lab_map(), default_robot()
    sigma = robot.encoder_resolution / math.sqrt(12)
    triples = list(itertools.combinations(range(len(m)), 3))
    circles = [_circumcircle(*m.xy[list(t)]) for t in triples]
    for p in _track_points_c():
        d = np.linalg.norm(m.xy - p, axis=1)
        visible = np.flatnonzero((d >= robot.laser_min_range) & (d <= robot.laser_range))
        assert visible.size >= 3
        # linearised covariance of SPEC §7.5 for the best visible triple: sub-mm
        best = math.inf
        for t in itertools.combinations(visible, 3):
            dd = m.xy[list(t)] - p
            d2 = np.sum(dd**2, axis=1)
            h = np.column_stack([dd[:, 1] / d2, -dd[:, 0] / d2, -np.ones(3)])
            cov = sigma**2 * np.linalg.inv(h.T @ h)
            best = min(best, math.sqrt(cov[0, 0] + cov[1, 1]))
        assert best < 0.5e-3
        near_critical = sum(abs(np.linalg.norm(p - c) - r) < 0.3 for c, r in circles)
        assert near_critical <= 4  # of 56 triples


def test_round_trip_and_lookup(tmp_path):
    m = default_lab_map()
    p = tmp_path / "m.json"
    p.write_text(dumps_json(m.to_file_dict()))
    m2 = load_map(p)
    assert m2.ids == m.ids and np.array_equal(m2.xy, m.xy)
    assert m.index("R3") == 2
    with pytest.raises(TricycleInputError, match="R99"):
        m.index("R99")
    assert load_map(None).ids == m.ids


def _write(tmp_path, refl, **extra):
    p = tmp_path / "map.json"
    p.write_text(json.dumps({"schema": "tricycle-map/1", "reflectors": refl, **extra}))
    return p


@pytest.mark.parametrize(
    ("refl", "needle"),
    [
        (
            [{"id": "A", "x": 0, "y": 0}, {"id": "A", "x": 1, "y": 0}, {"id": "B", "x": 0, "y": 1}],
            "unique id",
        ),
        ([{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 1, "y": 0}], "at least 3"),
        (
            [
                {"id": "A", "x": 0, "y": 0},
                {"id": "B", "x": 1, "y": 1},
                {"id": "C", "x": 2, "y": 2},
                {"id": "D", "x": -3, "y": -3},
            ],
            "collinear",
        ),
        (
            [
                {"id": "A", "x": 0, "y": 0},
                {"id": "B", "x": 1, "y": 0},
                {"id": "C", "x": "2", "y": 2},
            ],
            "reflectors\\[2\\].x",
        ),
        (
            [{"id": "A", "x": 0, "y": 0}, {"id": "B", "x": 1}, {"id": "C", "x": 2, "y": 2}],
            "reflectors\\[1\\].y",
        ),
        (
            [
                {"id": "A", "x": 0, "y": 0, "z": 1},
                {"id": "B", "x": 1, "y": 0},
                {"id": "C", "x": 2, "y": 2},
            ],
            "unknown field",
        ),
        (
            [{"id": "", "x": 0, "y": 0}, {"id": "B", "x": 1, "y": 0}, {"id": "C", "x": 2, "y": 2}],
            "non-empty",
        ),
    ],
)
def test_invalid_maps_are_refused(tmp_path, refl, needle):
    with pytest.raises(TricycleInputError, match=needle):
        load_map(_write(tmp_path, refl))


def test_nan_refused(tmp_path):
    p = tmp_path / "nan.json"
    p.write_text('{"schema": "tricycle-map/1", "reflectors": [{"id": "A", "x": NaN, "y": 0}]}')
    with pytest.raises(TricycleInputError, match="NaN"):
        load_map(p)
    with pytest.raises(TricycleInputError, match="finite"):
        ReflectorMap(("A", "B", "C"), [[0, 0], [1, np.nan], [0, 1]])


def test_wrong_schema(tmp_path):
    p = tmp_path / "m.json"
    p.write_text(json.dumps({"schema": "tricycle-robot/1", "reflectors": []}))
    with pytest.raises(TricycleInputError, match="schema"):
        load_map(p)
