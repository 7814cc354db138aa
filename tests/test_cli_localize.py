"""``tricycle localize`` (:mod:`tricycle_workbench.validation.cli.localize`) end to end on
simulated logs, and its strict log validation."""

import numpy as np
import pytest

from tricycle_workbench.plant.error_model import default_error_model
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.simulate import CommandSeries, simulate, write_logs
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.localizer.logs import read_detections, read_odometry, read_poses

MAP_FILE = str(__import__("pathlib").Path(__file__).parents[1] / "plant" / "data" / "lab_map.json")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    cmds = CommandSeries(
        t=np.array([0.0, 2.0, 3.0, 4.0]),
        v=np.array([0.8, 0.8, 0.8, 0.8]),
        u=np.array([0.0, 0.25, -0.25, 0.0]),
    )
    log = simulate(default_robot(), default_lab_map(), cmds, (6.0, 4.0, 0.3, 0.0),
                   errors=default_error_model(), seed=3)  # fmt: skip
    write_logs(log, out, default_lab_map())
    return out


def _run(logs, tmp_path, *extra, det=None, odo=None):
    out = tmp_path / "poses.csv"
    code = main(
        [
            "localize",
            "--detections", str(det or logs / "detections.csv"),
            "--odometry", str(odo or logs / "odometry.csv"),
            "--map", MAP_FILE,
            "--initial", "6,4,0.3",
            "-o", str(out),
            *extra,
        ]
    )  # fmt: skip
    return code, out


def _errors(logs, poses):
    truth = np.genfromtxt(logs / "truth.csv", delimiter=",", names=True)
    xt = np.interp(poses.t, truth["t_s"], truth["x_m"])
    yt = np.interp(poses.t, truth["t_s"], truth["y_m"])
    return np.hypot(poses.x - xt, poses.y - yt)


@pytest.mark.parametrize("method", ["hybrid", "absolute", "total", "relative", "ekf"])
def test_localize_end_to_end(logs, tmp_path, method, capsys):
    code, out = _run(logs, tmp_path, "--method", method)
    assert code == 0
    assert "detections" in capsys.readouterr().out
    poses = read_poses(out)
    det = read_detections(logs / "detections.csv")
    np.testing.assert_array_equal(poses.t, det.t)
    fix = np.array([s == "fix" for s in poses.status])
    assert fix.mean() > 0.98
    e = _errors(logs, poses)[fix]
    # SPEC §9 error model (1 mm survey error): millimetre level, far below the paper's 23 mm
    assert e.mean() < 3e-3 and e.max() < 15e-3, (e.mean(), e.max())
    assert set(poses.n_reflectors[fix]) <= ({3} if method != "ekf" else {1})


def test_use_ids_and_no_compensation(logs, tmp_path):
    code, out = _run(logs, tmp_path)
    base = read_poses(out)
    code, out = _run(logs, tmp_path, "--use-ids")
    assert code == 0
    ids = read_poses(out)
    np.testing.assert_allclose(ids.x, base.x, atol=1e-12)  # clean data: association = truth
    code, out = _run(logs, tmp_path, "--no-compensation")
    assert code == 0
    nc = read_poses(out)
    assert np.mean(_errors(logs, nc)) > 5 * np.mean(_errors(logs, base))


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("which", "text", "where"),
    [
        ("det", "", "line 1"),
        ("det", "t_s,bearing\n0.1,0.2\n", "line 1, column 2 ('bearing')"),
        ("det", "t_s\n0.1\n", "missing"),
        ("det", "t_s,bearing_rad\n0.1,0.2\n0.05,0.3\n", "line 3, column 1 ('t_s')"),
        ("det", "t_s,bearing_rad\n0.1,abc\n", "line 2, column 2 ('bearing_rad')"),
        ("det", "t_s,bearing_rad\n0.1,nan\n", "line 2, column 2 ('bearing_rad')"),
        ("det", "t_s,bearing_rad\n0.1,0.2,7\n", "line 2"),
        ("det", "t_s,bearing_rad\n0.1,0.2\n\n0.2,0.3\n", "line 3"),
        ("odo", "t_s,v_mps,gamma_rad\n", "line 2"),
        ("odo", "t_s,v_mps,gamma_rad\n0,0,0\n0,1,0\n", "line 3, column 1 ('t_s')"),
        ("odo", "t_s,gamma_rad,v_mps\n0,0,x\n", "line 2, column 3 ('v_mps')"),
    ],
)
def test_bad_logs_exit_2_with_file_line_column(logs, tmp_path, capsys, which, text, where):
    bad = _write(tmp_path / f"bad_{which}.csv", text)
    kw = {"det": bad} if which == "det" else {"odo": bad}
    code, out = _run(logs, tmp_path, **kw)
    err = capsys.readouterr().err
    assert code == 2
    assert str(bad) in err and where in err, err
    assert not out.exists()


def test_use_ids_unknown_id_and_bad_initial(logs, tmp_path, capsys):
    bad = _write(tmp_path / "ids.csv", "t_s,bearing_rad,reflector_id\n0.1,0.2,R99\n")
    code, _ = _run(logs, tmp_path, "--use-ids", det=bad)
    assert code == 2 and "line 2, column 3 ('reflector_id')" in capsys.readouterr().err
    # without --use-ids the column is ignored
    code, _ = _run(logs, tmp_path, det=bad)
    assert code == 0
    code = main(["localize", "--detections", str(bad), "--odometry", str(logs / "odometry.csv"),
                 "--map", MAP_FILE, "--initial", "1,2", "-o", str(tmp_path / "x.csv")])  # fmt: skip
    assert code == 2 and "--initial" in capsys.readouterr().err
    code, _ = _run(logs, tmp_path, "--method", "ekf", "--no-compensation")
    assert code == 2


def test_help_prints_defaults(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["localize", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for word in ("--method", "default: hybrid", "--no-compensation", "--use-ids", "--initial"):
        assert word in out


def test_readers_roundtrip(logs):
    odo = read_odometry(logs / "odometry.csv")
    assert odo.t.size > 10 and np.all(np.diff(odo.t) > 0)
    det = read_detections(logs / "detections.csv", default_lab_map().ids)
    assert det.reflector_id is not None and len(det.reflector_id) == det.t.size


@pytest.mark.parametrize("initial", ["1,2", "1,2,3,4", "1,x,3", "1,2,nan"])
def test_bad_initial_one_message(logs, tmp_path, capsys, initial):
    code = main(["localize", "--detections", str(logs / "detections.csv"),
                 "--odometry", str(logs / "odometry.csv"), "--map", MAP_FILE,
                 "--initial", initial, "-o", str(tmp_path / "x.csv")])  # fmt: skip
    assert code == 2 and not (tmp_path / "x.csv").exists()
    assert capsys.readouterr().err == (
        f"tricycle localize: error: --initial: got {initial!r}, expected X,Y,PSI: three finite "
        "numbers [m, m, rad]\n"
    )
