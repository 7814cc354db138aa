"""The default gain tables pass the project's own gate, and are what their commands produce.

The tables in ``validation/data`` are produced by exactly the ``tricycle tune`` commands of
:data:`COMMANDS` (run from the repository root, default robot L = 1 m, servo lag 0.05 s,
T = 0.02 s). Pole choices and why:

``gains_cruise.json`` — simple law (20), the paper's cruise law (``paper-track`` uses it),
time domain, poles −0.8 and −1.6 1/s (two reals: ζ_eq = 1.06, ω_eq = 1.13 rad/s), plus the
zero-dynamics pole −v/L, speeds 0.1…1.5 m/s. Time domain because in cruise the limits are
temporal (servo lag, rate limit, localizer latency), and the loop margins are then the same
at every speed. Overdamped because the paper's figure of merit counts |ξ_r| right after the
transient (|ε_C| < 10 % of 110 mm): with exact pose feedback on ``paper-track`` this pair
gives max |ξ_r| = 2.45° (−0.9 ± 0.44j: 3.45°; −0.96 ± 0.72j: 6.1°; paper: < 3.8°) and max
|ε_C| = 10.9 mm after the transient.

``gains_cruise_general.json`` — general law (12), DISTANCE domain, poles −1.5 and
−1.2 ± 0.9j 1/m (ζ = 0.8), speeds 0…1.5 m/s (gains vanish at v = 0). Not the time domain:
there a ∝ 1/v², so leaving a stop (and the 110 mm start of ``paper-track`` at 0.2 m/s) the
rate limit saturates the conditionally stable type-3 loop (gain-reduction margin ≈ 0.15) and it
overshoots: time-domain −1.2, −0.96 ± 0.72j gave 79 mm / 54 mm max errors on
``paper-track`` / ``lab-tour`` against 13 mm / 4.6 mm for this table (exact pose feedback).

``gains_manoeuvre.json`` — general law (11), guide O, distance domain, poles −2.5 and
−2 ± 1.5j 1/m (ζ = 0.8, μ_n = 2.5 1/m: 2 % settling in ≈ 1.6 m of the 4.5 m dock), speeds
−0.5 … 0.5 m/s in 0.1 m/s steps including v = 0. Distance domain because manoeuvres stop and
reverse: the gains are ∝ |v| (b ∝ v) and vanish at standstill, so the law holds the steering
at a stop instead of a ∝ 1/v² exploding, the schedule is exact between entries (linear in v),
and the docking geometry (settling distance) is the same at every speed. With exact pose
feedback ``reverse-docking`` ends 0.3 mm / 0.001° off the bay axis.
"""

import json
import shlex
from importlib import resources

import numpy as np
import pytest

from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.plant import paths
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.controller_factory import make_controller

COMMANDS = {
    "gains_cruise.json": (
        "tune --mode cruise --law simple --variant 20 --poles=-0.8,-1.6 --speeds 0.1:1.5:0.1 "
        "--domain time"
    ),
    "gains_cruise_general.json": (
        "tune --mode cruise --law general --variant 12 --poles=-1.5,-1.2+0.9j,-1.2-0.9j "
        "--speeds 0:1.5:0.1 --domain distance"
    ),
    "gains_manoeuvre.json": (
        "tune --mode manoeuvre --law general --variant 11 --poles=-2.5,-2+1.5j,-2-1.5j "
        "--speeds=-0.5:0.5:0.1 --domain distance"
    ),
}

EXPECTED = {  # (law, variant, guide point, domain, design poles)
    "gains_cruise.json": ("simple", "20", "C", "time", [-0.8, -1.6]),
    "gains_cruise_general.json": (
        "general",
        "12",
        "C",
        "distance",
        [-1.5, -1.2 + 0.9j, -1.2 - 0.9j],
    ),
    "gains_manoeuvre.json": ("general", "11", "O", "distance", [-2.5, -2 + 1.5j, -2 - 1.5j]),
}


def _data(name):
    return str(resources.files("tricycle_workbench.validation").joinpath(f"data/{name}"))


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_default_table_passes_tricycle_check(name, capsys):
    code = main(["check", _data(name)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "PASS" in out


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_default_table_is_what_its_command_produces(name, tmp_path):
    out = tmp_path / name
    assert main([*shlex.split(COMMANDS[name]), "-o", str(out)]) == 0
    fresh = json.loads(out.read_text("utf-8"))
    committed = json.loads(open(_data(name), encoding="utf-8").read())
    assert {k: v for k, v in fresh.items() if k != "entries"} == {
        k: v for k, v in committed.items() if k != "entries"
    }
    assert len(fresh["entries"]) == len(committed["entries"])
    for e1, e2 in zip(fresh["entries"], committed["entries"], strict=True):
        for key in ("speed_mps", "a", "b"):
            assert e1[key] == pytest.approx(e2[key], rel=1e-12, abs=1e-12)
        assert (e1["c"] is None) == (e2["c"] is None)


def _poles_from_gains(law, a, b, c, v, L):
    """Closed-loop poles from SPEC (17) / (23)–(24), written independently of design/."""
    if law == "general":
        return np.roots([1.0, c, b * v / L, a * v**2 / L])
    return np.concatenate([np.roots([1.0, b, a * v]), [-v / L]])


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_default_table_places_the_documented_poles(name):
    table = load_gain_table(_data(name))
    law, variant, guide, domain, poles = EXPECTED[name]
    assert (table.law, table.variant, table.guide_point, table.pole_domain) == (
        law,
        variant,
        guide,
        domain,
    )
    robot = default_robot()
    assert table.wheelbase == robot.wheelbase
    for i, v in enumerate(table.speeds):
        if v == 0:
            assert table.a[i] == table.b[i] == 0.0 and table.c[i] == 0.0
            continue
        got = np.sort_complex(
            _poles_from_gains(
                law, table.a[i], table.b[i], None if table.c is None else table.c[i], v, 1.0
            )
        )
        want = np.asarray(poles, dtype=complex) * (abs(v) if domain == "distance" else 1.0)
        if law == "simple":
            want = np.concatenate([want, [-v / robot.wheelbase]])
        np.testing.assert_allclose(got, np.sort_complex(want), atol=1e-9)


def test_default_tables_drive_controllers():
    robot = default_robot()
    fwd = paths.chain((0.0, 0.0), 0.0, [paths.line(5.0)], guide_point="C")
    rev = paths.chain((5.0, 0.0), np.pi, [paths.line(5.0)], reverse=True, guide_point="O")
    for name, path in (
        ("gains_cruise.json", fwd),
        ("gains_cruise_general.json", fwd),
        ("gains_manoeuvre.json", rev),
    ):
        table = load_gain_table(_data(name))
        for kind in ("law", "pure-pursuit", "stanley"):
            ctrl = make_controller(kind, path, robot, gains=table)
            out = ctrl.command(0.0, np.array([1.0]), np.array([0.05]), np.zeros(1), np.zeros(1),
                               np.array([0.3 if path is fwd else -0.3]))  # fmt: skip
            assert out.lateral[0] == pytest.approx(0.05, abs=1e-9)
            assert out.u_cmd[0] < 0  # left of the path: steer right, forward and reverse
