"""Tests of design.gains: tuning rules, the schedule rule, and the strict loader."""

import copy
import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.gains import (
    GAINS_SCHEMA,
    gain_table_from_dict,
    load_gain_table,
    require_matching_wheelbase,
    schedule_arrays,
    tune,
)
from tricycle_workbench.plant.robot import default_robot

POLES3 = [-1, -0.8 + 0.6j, -0.8 - 0.6j]
POLES2 = [-0.8 + 0.6j, -0.8 - 0.6j]


def reference_schedule(speeds, values, q):
    """The SPEC §10 rule, written out scalar by scalar from its words."""
    pts = list(zip(speeds, values, strict=True))
    if math.isnan(q):
        return math.nan
    side = [p for p in pts if (p[0] >= 0 if q >= 0 else p[0] <= 0)]
    if not side:  # no entry in this direction: hold the entry nearest zero
        return min(pts, key=lambda p: abs(p[0]))[1]
    if q <= side[0][0]:
        return side[0][1]
    if q >= side[-1][0]:
        return side[-1][1]
    for (x0, y0), (x1, y1) in itertools.pairwise(side):
        if x0 <= q < x1:
            return y0 + (q - x0) / (x1 - x0) * (y1 - y0)
    raise AssertionError("unreachable")


def test_cruise_defaults_and_fields():
    t = tune("cruise", None, None, POLES3, [0.1, 0.5, 1.0], default_robot())
    assert (t.law, t.variant, t.guide_point, t.guide_offset) == ("general", "12", "C", 1.0)
    t = tune("cruise", "simple", None, POLES2, [0.1, 0.5, 1.0], 1.0)
    assert (t.variant, t.guide_point) == ("20", "C") and t.c is None
    assert t.poles.shape == (3, 3)
    np.testing.assert_allclose(np.sort(t.poles[:, 0].real), [-1.0, -0.5, -0.1])  # −v/L
    t = tune("manoeuvre", None, None, POLES3, [0.5, -0.5, -0.1, 0.1], 1.0)
    assert (t.variant, t.guide_point, t.guide_offset) == ("11", "O", 0.0)
    assert np.all(np.diff(t.speeds) > 0) and np.all(np.sign(t.b) == np.sign(t.speeds))
    d = t.to_dict()
    assert d["schema"] == GAINS_SCHEMA
    assert set(d) == {
        "schema",
        "mode",
        "law",
        "variant",
        "guide_point",
        "guide_offset_m",
        "wheelbase_m",
        "pole_domain",
        "design",
        "entries",
    }
    assert set(d["entries"][0]) == {"speed_mps", "a", "b", "c", "poles"}
    assert d["design"]["unit"] == "1/s"


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("cruise", "general", None, POLES3, [-0.1, 0.5]), "cruise"),
        (("manoeuvre", "simple", None, POLES2, [0.5]), "manoeuvre"),
        (("cruise", "simple", "20", POLES2, [0.0, 0.5]), "time domain"),
        (("cruise", "general", "11", POLES3, [0.5]), "cruise mode"),
        (("manoeuvre", "general", "12", POLES3, [0.5]), "manoeuvre mode"),
        (("cruise", "general", "20", POLES3, [0.5]), "general law"),
        (("cruise", "general", None, POLES3, [0.5, 0.5]), "duplicate"),
        (("cruise", "general", None, POLES3, []), "at least one"),
        (("cruise", "general", None, [-1, -2], [0.5]), "3 poles"),
        (("cruise", "bogus", None, POLES3, [0.5]), "law"),
    ],
)
def test_tune_refuses(args, match):
    with pytest.raises(TricycleInputError, match=match):
        tune(*args, 1.0)


def test_simple_law_reverse_refused_with_reason():
    with pytest.raises(TricycleInputError, match="zero-dynamics"):
        tune("manoeuvre", "simple", "20", POLES2, [-0.5], 1.0)


@settings(max_examples=60, deadline=None)
@given(
    speeds=st.lists(
        st.floats(-2, 2).map(lambda x: round(x, 3)), min_size=1, max_size=8, unique=True
    ),
    queries=st.lists(st.floats(-3, 3), min_size=1, max_size=20),
)
def test_schedule_matches_rule(speeds, queries):
    speeds = np.sort(np.asarray(speeds))
    values = np.cos(7 * speeds) + speeds  # any values
    q = np.asarray([*queries, 0.0, -0.0, 1e-12, -1e-12, *speeds])
    got = schedule_arrays(speeds, values, q)
    want = [reference_schedule(speeds, values, x) for x in q]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_schedule_never_crosses_zero():
    t = tune("manoeuvre", None, None, POLES3, [-0.5, -0.2, 0.2, 0.5], 1.0)
    a, b, c = t.schedule(np.array([-0.1, 0.0, 0.1, 1.0, -1.0, np.nan]))
    assert b[0] == t.b[1] and b[1] == t.b[2] and b[2] == t.b[2]  # held, not interpolated
    assert b[3] == t.b[3] and b[4] == t.b[0]
    assert np.isnan(a[5]) and np.isnan(c[5])


def _table(**over):
    t = tune("manoeuvre", None, None, POLES3, [-0.5, -0.2, 0.2, 0.5], 1.0).to_dict()
    t.update(over)
    return t


def _bad(obj, match, tmp_path=None):
    with pytest.raises(TricycleInputError, match=match) as exc:
        gain_table_from_dict(obj, "g.json")
    assert "g.json" in str(exc.value)
    return exc.value


def test_round_trip(tmp_path):
    t = tune(
        "cruise",
        "simple",
        "21",
        POLES2,
        [0.0, 0.5, 1.0],
        1.2,
        "distance",
        design={"zeta": 0.8, "wn": 1.0},
    )
    p = tmp_path / "g.json"
    p.write_text(json.dumps(t.to_dict()))
    u = load_gain_table(p)
    assert u.c is None and u.variant == "21" and u.pole_domain == "distance"
    for name in ("speeds", "a", "b", "poles"):
        np.testing.assert_array_equal(getattr(u, name), getattr(t, name))
    assert u.design == t.design
    require_matching_wheelbase(u, 1.2, str(p))
    with pytest.raises(TricycleInputError, match="wheelbase_m"):
        require_matching_wheelbase(u, default_robot(), str(p))


def test_loader_rejections():
    base = _table()
    _bad({**base, "schema": "tricycle-gains/2"}, "schema")
    _bad({**base, "extra": 1}, "unknown field 'extra'")
    missing = dict(base)
    del missing["design"]
    _bad(missing, "missing field 'design'")
    _bad({**base, "mode": "parking"}, "mode")
    _bad({**base, "variant": "20"}, "variant")
    _bad({**base, "guide_point": "C"}, "guide_point")
    _bad({**base, "guide_offset_m": 1.0}, "guide_offset_m")
    _bad({**base, "wheelbase_m": -1.0}, "wheelbase_m")
    _bad({**base, "pole_domain": "space"}, "pole_domain")
    _bad({**base, "design": {"unit": "1/m"}}, "design.unit")
    _bad({**base, "design": {"typo": 1}}, "design.typo")
    _bad({**base, "entries": []}, "entries")

    def entry(i, **kw):
        obj = copy.deepcopy(base)
        obj["entries"][i].update(kw)
        return obj

    _bad(entry(1, speed_mps=-0.6), r"entries\[1\].speed_mps.*sorted")
    _bad(entry(1, speed_mps=-0.5), r"entries\[1\].speed_mps.*duplicate")
    _bad(entry(0, a=float("nan")), r"entries\[0\].a")
    _bad(entry(0, a=-1.0), r"entries\[0\].a")
    _bad(entry(0, b=1.0), r"entries\[0\].b.*\(19\)")
    _bad(entry(3, b=-1.0), r"entries\[3\].b.*\(18\)")
    _bad(entry(2, c=0.0), r"entries\[2\].c")
    _bad(entry(2, c=None), r"entries\[2\].c")
    _bad(entry(2, speed_mps=0.0), r"time domain")
    _bad(entry(2, poles=[{"re": -1.0, "im": 0.0}]), r"entries\[2\].poles")
    _bad(entry(2, poles=[{"re": -1.0}] * 3), r"missing field 'entries\[2\].poles\[0\].im'")
    _bad(entry(2, gain=1), "unknown field 'entries\\[2\\].gain'")
    _bad(entry(2, speed_mps=True), r"entries\[2\].speed_mps")


def test_loader_simple_and_distance_rules():
    simple = tune("cruise", "simple", None, POLES2, [0.0, 0.5], 1.0, "distance").to_dict()
    gain_table_from_dict(simple, "ok.json")
    bad = copy.deepcopy(simple)
    bad["entries"][1]["c"] = 1.0
    _bad(bad, r"entries\[1\].c.*null")
    bad = copy.deepcopy(simple)
    bad["entries"][0]["a"] = 0.1
    _bad(bad, r"entries\[0\].a.*v = 0")
    bad = copy.deepcopy(simple)
    bad["entries"][0]["speed_mps"] = -0.1
    _bad(bad, "zero-dynamics")
    bad = copy.deepcopy(simple)
    bad["entries"][1]["b"] = -0.1
    _bad(bad, r"entries\[1\].b")


def test_load_file_errors(tmp_path):
    p = tmp_path / "g.json"
    p.write_text('{"schema": "tricycle-gains/1", "entries": [NaN]}')
    with pytest.raises(TricycleInputError, match=r"g\.json"):
        load_gain_table(p)
    with pytest.raises(TricycleInputError, match="not found"):
        load_gain_table(tmp_path / "missing.json")
    with pytest.raises(TricycleInputError, match=r"\.json"):
        load_gain_table(tmp_path / "g.csv")


def test_to_ss_and_to_tf_are_the_tables_loop():
    """The methods: the default lag is the default robot's (check's), and without it the
    poles at an entry are the table's; to_tf defaults to ε_ref → ε (DC gain 1: tracking)."""
    t = tune("cruise", "general", None, POLES3, [0.2, 0.6, 1.0], 1.0)
    tau = default_robot().steer_lag
    lagged = t.to_ss(0.6)
    assert lagged.nstates == 4 and lagged.state_labels[-1] == "gamma_cmd"
    # the lag's characteristic polynomial: τ s⁴ + s³ + p2 s² + p1 s + p0 (general law (12):
    # p2 = c, p1 = b v/L, p0 = a v²/L), from the entry's gains
    a, b, c, v = t.a[1], t.b[1], t.c[1], 0.6
    want = np.array([1.0, 1.0 / tau, c / tau, b * v / tau, a * v * v / tau])
    np.testing.assert_allclose(np.poly(lagged.A), want, rtol=1e-10)
    np.testing.assert_allclose(np.sort_complex(t.to_ss(0.6, servo_lag=False).poles()),
                               np.sort_complex(t.poles[1]), rtol=1e-9)  # fmt: skip
    tf = t.to_tf(0.6)
    assert (tf.input_labels, tf.output_labels) == (["eps_ref"], ["eps"])
    assert float(np.real(tf.dcgain())) == pytest.approx(1.0, rel=1e-9)
    assert t.to_tf(0.6, input="gamma_dot_dist").dcgain() == pytest.approx(1.0 / a, rel=1e-9)


def test_loading_a_table_does_not_import_python_control():
    """to_ss / to_tf import python-control only when called (it costs ~1 s per process)."""
    code = (
        "import sys; from tricycle_workbench.design.gains import load_gain_table; "
        "import tricycle_workbench.design.check; print('control' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
