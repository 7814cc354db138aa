"""Tests of design.export: JSON/CSV round trips, the C header compiled with the system cc, and the
text of a table."""

import csv
import shutil
import subprocess

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.export import c_header, csv_text, table_text, write_gain_table
from tricycle_workbench.design.gains import load_gain_table, tune

POLES3 = [-1, -0.8 + 0.6j, -0.8 - 0.6j]
POLES2 = [-0.8 + 0.6j, -0.8 - 0.6j]

PROGRAM = r"""
#include <stdio.h>
#include <stdlib.h>
#include "gains.h"
int main(int argc, char **argv)
{
    double v, a, b, c;
    (void)argc;
    (void)argv;
    if (PFX_N < 1) return 1;
    while (scanf("%lf", &v) == 1) {
        PFX_gains(v, &a, &b, &c);
        printf("%.17g %.17g %.17g\n", a, b, c);
    }
    return 0;
}
"""


def _tables():
    return {
        "manoeuvre": tune("manoeuvre", None, None, POLES3, [-0.5, -0.3, -0.1, 0.1, 0.25, 0.5], 1.0),
        "cruise_simple": tune("cruise", "simple", None, POLES2, np.arange(1, 16) / 10, 1.1),
        "distance": tune("manoeuvre", None, None, POLES3, [-0.5, 0.0, 0.2, 0.5], 1.0, "distance"),
        "reverse_only": tune("manoeuvre", None, None, POLES3, [-0.6, -0.2], 1.0),
        "single": tune("cruise", None, "13", POLES3, [0.7], 1.0),
    }


def _queries(table):
    rng = np.random.default_rng(1)
    s = table.speeds
    q = [0.0, -0.0, 1e-12, -1e-12, 1e-300, -1e-300, *s, *(s + 1e-9), *(s - 1e-9)]
    q += list(rng.uniform(-2.0, 2.0, 400)) + list(rng.uniform(-0.2, 0.2, 100))
    q += list(np.linspace(s.min() - 0.5, s.max() + 0.5, 101))
    return np.asarray(q)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler (cc)")
@pytest.mark.parametrize("name", list(_tables()))
def test_c_header_schedule_matches_python(tmp_path, name):
    table = _tables()[name]
    prefix = f"tb_{name}"
    write_gain_table(table, tmp_path / "gains.h", prefix=prefix)
    (tmp_path / "main.c").write_text(PROGRAM.replace("PFX", prefix))
    exe = tmp_path / "main"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-o",
            str(exe),
            str(tmp_path / "main.c"),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    q = _queries(table)
    out = subprocess.run(
        [str(exe)],
        input="\n".join(f"{x:.17g}" for x in q),
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    got = np.array([[float(x) for x in line.split()] for line in out.splitlines()])
    assert got.shape == (q.size, 3)
    a, b, c = table.schedule(q)
    np.testing.assert_allclose(got[:, 0], a, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(got[:, 1], b, rtol=1e-13, atol=1e-300)
    if c is None:
        assert np.all(got[:, 2] == 0.0)
    else:
        np.testing.assert_allclose(got[:, 2], c, rtol=1e-13, atol=1e-300)


def test_header_names_and_prefix():
    t = _tables()["manoeuvre"]
    h = c_header(t)
    for name in (
        "tricycle_manoeuvre_N",
        "tricycle_manoeuvre_speed_mps[6]",
        "tricycle_manoeuvre_a[6]",
        "tricycle_manoeuvre_b[6]",
        "tricycle_manoeuvre_c[6]",
        "static inline void tricycle_manoeuvre_gains(double speed_mps, double *a, "
        "double *b, double *c)",
    ):
        assert name in h
    with pytest.raises(TricycleInputError):
        c_header(t, "1bad-prefix")


def test_csv_rows(tmp_path):
    t = _tables()["cruise_simple"]
    p = write_gain_table(t, tmp_path / "g.csv")
    rows = list(csv.DictReader(x for x in p.read_text().splitlines() if not x.startswith("#")))
    assert len(rows) == len(t)
    assert [float(r["speed_mps"]) for r in rows] == list(t.speeds)
    assert all(r["c"] == "" for r in rows)
    assert [float(r["b"]) for r in rows] == list(t.b)
    body = [x for x in csv_text(t).splitlines() if not x.startswith("#")]
    assert body[0].startswith("speed_mps,a,b,c,pole1_re,pole1_im")


def test_json_round_trip_and_atomic_refusal(tmp_path):
    t = _tables()["distance"]
    p = write_gain_table(t, tmp_path / "out" / "g.json")
    u = load_gain_table(p)
    np.testing.assert_array_equal(u.a, t.a)
    np.testing.assert_array_equal(u.poles, t.poles)
    with pytest.raises(TricycleInputError, match=r"\.json, \.csv or \.h"):
        write_gain_table(t, tmp_path / "g.txt")
    assert not (tmp_path / "g.txt").exists()
    assert sorted(x.name for x in (tmp_path / "out").iterdir()) == ["g.json"]  # no temp left


def test_table_text_one_line_per_entry():
    t = _tables()["cruise_simple"]
    lines = table_text(t).splitlines()
    assert lines[0] == (
        "# tricycle-gains/1  mode cruise, law simple, variant (20), guide C (offset 1.1 m), "
        "wheelbase 1.1 m"
    )
    assert lines[1] == "# design poles [1/s, time domain]: -0.8+0.6j, -0.8-0.6j"
    assert lines[2].split() == ["#", "speed_mps", "a", "b", "c", "closed-loop", "poles", "[1/s]"]
    rows = [line.split() for line in lines[3:]]
    assert len(rows) == len(t) and all(r[3] == "-" for r in rows)  # the simple law has no c
    np.testing.assert_allclose([float(r[0]) for r in rows], t.speeds)
    np.testing.assert_allclose([float(r[1]) for r in rows], t.a, rtol=1e-5)
    t = _tables()["distance"]
    assert "[1/m, distance domain]: -1, -0.8+0.6j, -0.8-0.6j" in table_text(t)
