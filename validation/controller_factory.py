"""The factory of every guidance controller kind: our law and the peers.

Owns :data:`KINDS` and :func:`make_controller`, the one place that knows every kind: our law
(:class:`tricycle_workbench.validation.controllers.LawController`) and the peer baselines
(:func:`tricycle_workbench.validation.peers.make_peer`). It sits above both modules, so that
the peers can share the law's error measurement and saturation without an import cycle.
"""

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.validation import peers
from tricycle_workbench.validation.controllers import LawController, LawParams

__all__ = ["KINDS", "make_controller"]

KINDS = ("law", "pure-pursuit", "stanley")
_SOURCE = "tricycle_workbench.validation.controller_factory"


def make_controller(kind, path, robot, *, gains=None, guide_point=None, params=None):
    """Build a controller of any kind for ``path``.

    Parameters
    ----------
    kind : {"law", "pure-pursuit", "stanley"}
        Controller kind (:data:`KINDS`).
    path : tricycle_workbench.plant.paths.Path
        Reference path.
    robot : tricycle_workbench.plant.robot.Robot
        Robot parameters.
    gains : tricycle_workbench.design.gains.GainTable
        Required for "law"; for the peers, the table whose closed-loop poles their fair
        tuning matches when ``params`` is None (:mod:`tricycle_workbench.validation.peers`).
    guide_point : {"C", "O"}, optional
        "law": must agree with the table. Peers: see :mod:`tricycle_workbench.validation.peers`.
    params : LawParams or peer params, optional
        Parameters of the controller.

    Returns
    -------
    Controller
        A :class:`~tricycle_workbench.validation.controllers.Controller`.

    Raises
    ------
    TricycleInputError
        Unknown kind, missing table, simple law in reverse, inconsistent guide point.
    """
    if kind == "law":
        if gains is None:
            raise input_error(_SOURCE, "gains", None, "a design.gains.GainTable for kind 'law'")
        if guide_point is not None and guide_point != gains.guide_point:
            raise input_error(
                _SOURCE, "guide_point", guide_point, f"{gains.guide_point!r} (the table's)"
            )
        if params is not None and not isinstance(params, LawParams):
            raise input_error(_SOURCE, "params", type(params).__name__, "LawParams")
        return LawController(path, robot, gains, params)
    if kind in peers.PEER_KINDS:
        return peers.make_peer(kind, path, robot, gains=gains, guide_point=guide_point,
                               params=params)  # fmt: skip
    raise TricycleInputError(
        f"{_SOURCE}: field 'kind': got {kind!r}, expected one of {', '.join(KINDS)}",
        source=_SOURCE,
        field="kind",
        value=kind,
    )
