"""``tricycle simulate``: the plant open loop on a command series (SPEC §9, §10).

Reads the commands (:func:`~tricycle_workbench.plant.simulate.read_inputs_csv`), runs
:func:`~tricycle_workbench.plant.simulate.simulate` from ``--initial`` and writes the logs
(:func:`~tricycle_workbench.plant.simulate.write_logs`) into ``--out``. The simulator is
imported inside the handler.
"""

import math

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_output
from tricycle_workbench.validation.cli._options import (
    add_initial,
    add_seed,
    parse_initial,
    writable_output,
)

__all__ = ["register"]

_INITIAL = ("X", "Y", "PSI", "GAMMA")


def register(subparsers):
    """Add the ``simulate`` sub-command to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tricycle`` parser's sub-commands.
    """
    p = subparsers.add_parser(
        "simulate",
        help="run the plant open loop and write truth, odometry and detection logs",
        description=(
            "Run the nonlinear tricycle with its actuator limits, odometry and rotating laser "
            "goniometer open loop on a time series of commands, and write truth.csv "
            "(t_s,x_m,y_m,psi_rad,gamma_rad,v_mps: pose of O at the control rate), "
            "odometry.csv (t_s,v_mps,gamma_rad) and detections.csv "
            "(t_s,bearing_rad,reflector_id) into --out, plus errors_drawn.json when --errors "
            "is given. The commands are held between rows and sampled at the control period; "
            "the first row must be at t_s = 0 and the last row ends the run. The vehicle "
            "starts at rest. Without --errors the simulation is ideal apart from the head "
            "encoder quantisation."
        ),
    )
    p.add_argument(
        "--inputs",
        required=True,
        metavar="CSV",
        help="commands: CSV with header t_s,v_mps,gamma_rate_radps",
    )
    add_initial(p, _INITIAL, "initial pose of O and steering angle", "m, m, rad, rad")
    p.add_argument("--robot", metavar="FILE", default=None, help="tricycle-robot/1 file "
                   "(default: the embedded illustrative robot)")  # fmt: skip
    p.add_argument("--map", metavar="FILE", default=None, help="tricycle-map/1 file, the true "
                   "world (default: the embedded 20 m x 12 m lab)")  # fmt: skip
    add_seed(p, "random seed of the error draws (default: 0)")
    p.add_argument(
        "--errors",
        metavar="default|paper|none|FILE",
        default=None,
        help="error model: 'default' (SPEC §9), 'paper' (calibrated to the paper's localizer "
        "figures), 'none' (ideal except quantisation, the same as leaving it out) or a "
        "tricycle-errors/1 file (default: ideal except quantisation)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_handler)


def _handler(args):
    check_output(args.out, "--out", folder=True)
    if args.errors == "none":  # as in validate: ideal apart from the head-encoder quantisation
        args.errors = None
    from tricycle_workbench.plant.error_model import load_error_model
    from tricycle_workbench.plant.maps import load_map
    from tricycle_workbench.plant.robot import load_robot
    from tricycle_workbench.plant.simulate import read_inputs_csv, simulate, write_logs

    initial = parse_initial(args.initial, _INITIAL)
    robot = load_robot(args.robot)
    if abs(initial[3]) > robot.steer_max:
        raise input_error(
            "--initial",
            "GAMMA",
            initial[3],
            f"|GAMMA| <= steer_max = {robot.steer_max:.6g} rad "
            f"({math.degrees(robot.steer_max):.4g} deg)",
        )
    world = load_map(args.map)
    commands = read_inputs_csv(args.inputs)
    errors = load_error_model(args.errors)
    log = simulate(robot, world, commands, initial, errors=errors, seed=args.seed)
    with writable_output("--out", args.out):
        counts = write_logs(log, args.out, world, drawn=args.errors is not None)
    summary = ", ".join(f"{name} ({rows} rows)" for name, rows in counts.items())
    if args.errors is not None:
        summary += ", errors_drawn.json"
    print(f"tricycle simulate: wrote {args.out}: {summary}")
    return 0
