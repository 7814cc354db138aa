"""Command line of ``tricycle simulate``: the plant open loop on a command series (SPEC §10).

Kept light at import time: the simulator is imported inside the handler.
"""

from tricycle_workbench.core.errors import input_error

__all__ = ["register"]


def register(subparsers):
    """Add the ``simulate`` sub-command to ``subparsers``."""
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
    p.add_argument(
        "--initial",
        required=True,
        metavar="X,Y,PSI,GAMMA",
        help="initial pose of O and steering angle [m, m, rad, rad]; write --initial=-1,2,0,0 "
        "when X is negative",
    )
    p.add_argument("--robot", metavar="FILE", default=None, help="tricycle-robot/1 file "
                   "(default: the embedded illustrative robot)")  # fmt: skip
    p.add_argument("--map", metavar="FILE", default=None, help="tricycle-map/1 file, the true "
                   "world (default: the embedded 20 m x 12 m lab)")  # fmt: skip
    p.add_argument(
        "--seed", type=int, default=0, help="random seed of the error draws (default: 0)"
    )
    p.add_argument(
        "--errors",
        metavar="default|FILE",
        default=None,
        help="error model: 'default' (SPEC §9) or a tricycle-errors/1 file (default: ideal "
        "except quantisation)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_handler)


def _parse_initial(text):
    parts = text.split(",")
    if len(parts) != 4:
        raise input_error("--initial", None, text, "four comma-separated numbers X,Y,PSI,GAMMA")
    vals = []
    for name, part in zip(("X", "Y", "PSI", "GAMMA"), parts, strict=True):
        try:
            val = float(part)
        except ValueError:
            val = float("nan")
        if val != val or val in (float("inf"), float("-inf")):
            raise input_error("--initial", name, part, "a finite number")
        vals.append(val)
    return tuple(vals)


def _handler(args):
    import math

    from tricycle_workbench.plant.error_model import load_error_model
    from tricycle_workbench.plant.maps import load_map
    from tricycle_workbench.plant.robot import load_robot
    from tricycle_workbench.plant.simulate import read_inputs_csv, simulate, write_logs

    initial = _parse_initial(args.initial)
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
    try:
        counts = write_logs(log, args.out, world, drawn=args.errors is not None)
    except OSError as exc:
        raise input_error("--out", None, args.out, f"a writable folder ({exc})") from None
    summary = ", ".join(f"{name} ({rows} rows)" for name, rows in counts.items())
    if args.errors is not None:
        summary += ", errors_drawn.json"
    print(f"tricycle simulate: wrote {args.out}: {summary}")
    return 0
