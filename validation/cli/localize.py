"""``tricycle localize``: the laser localizer on logged data (SPEC §6, §10).

Reads a detection log (``t_s,bearing_rad[,reflector_id]``) and an odometry log
(``t_s,v_mps,gamma_rad``), runs the dynamic localizer from ``--initial`` (the pose of O at
the first logged instant) and writes one row per detection,
``t_s,x_m,y_m,psi_rad,n_reflectors,status``: the pose of O right after processing that
detection, the number of reflectors of the fix (or of fresh bearings when there was none)
and ``fix``, ``critical-circle``, ``dead-reckoning``, ``rejected`` or ``reacquired`` (the pose
found again from the map after a revolution of rejected detections). Odometry samples outside
the robot's limits are rejected and held; their count is printed. A ``reflector_id``
column is simulation ground truth: it is ignored unless ``--use-ids``. The logs are read and
written by :mod:`tricycle_workbench.validation.localizer.logs`, the localizer is
:func:`~tricycle_workbench.validation.localizer.sequence.localize_sequence`; both are imported
inside the handler.
"""

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_output
from tricycle_workbench.validation.cli._options import add_initial, parse_initial

__all__ = ["register"]

_METHODS = ("hybrid", "absolute", "relative", "total", "ekf")
_INITIAL = ("X", "Y", "PSI")
_INITIAL_EXPECTED = "X,Y,PSI: three finite numbers [m, m, rad]"


def register(subparsers):
    """Add the ``localize`` sub-command to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tricycle`` parser's sub-commands.
    """
    p = subparsers.add_parser(
        "localize",
        help="run the laser localizer on logged detections and odometry",
        description=(
            "Run the dynamic (consistent) laser localizer on a detection log and an odometry "
            "log; write one pose of O per detection with its status (fix, critical-circle, "
            "dead-reckoning, rejected, reacquired). Bad logs exit with code 2 naming file, "
            "line and column."
        ),
    )
    p.add_argument("--detections", required=True, metavar="F", help="detection log CSV")
    p.add_argument("--odometry", required=True, metavar="F", help="odometry log CSV")
    p.add_argument("--map", required=True, metavar="F", help="reflector map (tricycle-map/1)")
    add_initial(p, _INITIAL, "pose of O at the first logged instant", "m, m, rad")
    p.add_argument(
        "--robot",
        metavar="F",
        default=None,
        help="tricycle-robot/1 file (default: the embedded illustrative robot)",
    )
    p.add_argument(
        "--method",
        choices=_METHODS,
        default="hybrid",
        help="triangulation method, or an EKF fusing each bearing (default: hybrid)",
    )
    p.add_argument(
        "--no-compensation",
        action="store_true",
        help="inconsistent baseline: triangulate the raw bearings of the last sweep "
        "(default: off, bearings propagated with odometry)",
    )
    p.add_argument(
        "--use-ids",
        action="store_true",
        help="use the log's reflector_id column instead of data association (default: off)",
    )
    p.add_argument(
        "--solver",
        choices=("triple", "lsq"),
        default="triple",
        help="best triple by predicted error, or least squares over all fresh bearings "
        "(default: triple)",
    )
    p.add_argument(
        "--hold",
        choices=("linear", "zoh"),
        default="linear",
        help="odometry between samples: linear interpolation or zero-order hold (default: linear)",
    )
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv", help="output poses")
    p.set_defaults(func=_handler)


def _handler(args):
    check_output(args.output, "-o")
    import numpy as np

    from tricycle_workbench.plant.maps import load_map
    from tricycle_workbench.plant.robot import load_robot
    from tricycle_workbench.validation.localizer.dynamic import EST_NAMES, LocalizerConfig
    from tricycle_workbench.validation.localizer.logs import (
        read_detections,
        read_odometry,
        write_poses,
    )
    from tricycle_workbench.validation.localizer.sequence import localize_sequence

    initial = parse_initial(args.initial, _INITIAL, expected=_INITIAL_EXPECTED)
    if args.no_compensation and args.method == "ekf":
        raise input_error("--no-compensation", None, True, "a triangulation --method, not ekf")
    robot = load_robot(args.robot)
    rmap = load_map(args.map)
    det = read_detections(args.detections, rmap.ids if args.use_ids else None)
    odo = read_odometry(args.odometry)
    refl = None
    if args.use_ids:
        if det.reflector_id is None:
            raise input_error(args.detections, "reflector_id", None, "a column (--use-ids)")
        refl = np.array([rmap.ids.index(r) if r else -1 for r in det.reflector_id])
    cfg = LocalizerConfig(
        method=args.method, solver=args.solver, compensate=not args.no_compensation
    )
    res = localize_sequence(
        robot, rmap, det.t, det.bearing, odo.t, odo.v, odo.gamma, initial, cfg,
        det_reflector=refl, interpolate=args.hold == "linear",
    )  # fmt: skip
    names = [EST_NAMES[int(s)] for s in res.status]
    write_poses(args.output, res.t, res.x, res.y, res.psi, res.n_reflectors, names)
    counts = {n: names.count(n) for n in EST_NAMES.values()}
    if not counts["reacquired"]:
        del counts["reacquired"]  # the rare recovery event: named only when it happened
    summary = ", ".join(f"{v} {k}" for k, v in counts.items())
    n_bad = int(np.count_nonzero(res.odometry_rejected))
    if n_bad:
        plural = "s" if n_bad > 1 else ""
        summary += f"; {n_bad} odometry sample{plural} rejected (held the last plausible one)"
    print(f"tricycle localize: {len(names)} detections ({summary}) -> {args.output}")
    return 0
