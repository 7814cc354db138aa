"""Reflector maps: the :class:`ReflectorMap` and the ``tricycle-map/1`` file format.

Owns the map of catadioptric reflectors (ids and world positions), its validation (duplicate
ids, non-finite coordinates, fewer than three reflectors, all reflectors collinear), the
loader and writer of ``tricycle-map/1`` files, and the embedded default lab
(``plant/data/lab_map.json``: an illustrative 20 m × 12 m hall with 8 reflectors on its walls
and columns, SPEC §9; the paper gives no map).

File format::

    {"schema": "tricycle-map/1",
     "reflectors": [{"id": "R1", "x": 0.0, "y": 2.0}, ...]}

An optional top-level ``"_comment"`` and ``"hall"`` (``{"width_m", "depth_m"}``, documentation
only) are accepted.
"""

import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_fields, load_json, require_range

__all__ = [
    "MAP_SCHEMA",
    "MAX_COORDINATE_M",
    "MAX_ID_LENGTH",
    "MAX_REFLECTORS",
    "ReflectorMap",
    "default_lab_map",
    "load_map",
]

MAP_SCHEMA = "tricycle-map/1"
#: Largest |x|, |y| of a reflector and largest hall side [m] (a 10 km site).
MAX_COORDINATE_M = 10_000.0
#: Most reflectors in a map file (a large warehouse has a few hundred).
MAX_REFLECTORS = 10_000
#: Longest reflector id [characters].
MAX_ID_LENGTH = 80


@dataclass(frozen=True, eq=False)
class ReflectorMap:
    """Known world positions of the reflectors.

    Parameters
    ----------
    ids : tuple of str
        Unique reflector names.
    xy : ndarray, shape (M, 2)
        World positions [m].
    source : str
        Where the map came from (for messages).

    Raises
    ------
    TricycleInputError
        Duplicate or empty ids, non-finite coordinates, fewer than three reflectors, or all
        reflectors on one line (no triangulation is possible).
    """

    ids: tuple
    xy: np.ndarray
    source: str = "ReflectorMap"

    def __post_init__(self):
        src = self.source
        ids = tuple(self.ids)
        xy = np.array(self.xy, dtype=float)
        object.__setattr__(self, "ids", ids)
        if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] != len(ids):
            raise input_error(src, "reflectors", xy.shape, f"{len(ids)} (x, y) pairs")
        for i, rid in enumerate(ids):
            if not isinstance(rid, str) or not rid:
                raise input_error(src, f"reflectors[{i}].id", rid, "a non-empty string")
        seen = {}
        for i, rid in enumerate(ids):
            if rid in seen:
                raise input_error(
                    src, f"reflectors[{i}].id", rid, f"a unique id (also reflectors[{seen[rid]}])"
                )
            seen[rid] = i
        bad = np.flatnonzero(~np.all(np.isfinite(xy), axis=1))
        if bad.size:
            i = int(bad[0])
            raise input_error(src, f"reflectors[{i}]", xy[i].tolist(), "finite x and y [m]")
        if len(ids) < 3:
            raise input_error(src, "reflectors", len(ids), "at least 3 reflectors")
        centred = xy - xy.mean(axis=0)
        spread = float(np.max(np.hypot(centred[:, 0], centred[:, 1])))
        sv = np.linalg.svd(centred, compute_uv=False)
        if spread == 0.0 or sv[-1] <= 1e-9 * max(spread, 1.0) * math.sqrt(len(ids)):
            raise input_error(src, "reflectors", "all on one line", "reflectors not all collinear")
        xy.setflags(write=False)
        object.__setattr__(self, "xy", xy)

    def __len__(self):
        return len(self.ids)

    def index(self, rid):
        """Index of the reflector called ``rid``.

        Raises
        ------
        TricycleInputError
            Unknown id.
        """
        try:
            return self.ids.index(rid)
        except ValueError:
            raise input_error(self.source, "reflector_id", rid, "an id of the map") from None

    def to_file_dict(self):
        """The map as a ``tricycle-map/1`` JSON object."""
        return {
            "schema": MAP_SCHEMA,
            "reflectors": [
                {"id": rid, "x": float(x), "y": float(y)}
                for rid, (x, y) in zip(self.ids, self.xy, strict=True)
            ],
        }


def _from_file_dict(obj, source):
    check_fields(obj, source, required=("schema", "reflectors"), optional=("_comment", "hall"))
    if "hall" in obj:
        check_fields(obj["hall"], source, required=("width_m", "depth_m"), where="hall")
        for key in ("width_m", "depth_m"):
            require_range(
                obj["hall"][key], source, f"hall.{key}", 0.0, MAX_COORDINATE_M, unit="m",
                lo_open=True, why="a hall side",
            )
    refl = obj["reflectors"]
    if not isinstance(refl, list):
        raise input_error(source, "reflectors", type(refl).__name__, "a list of reflectors")
    if len(refl) > MAX_REFLECTORS:
        raise input_error(
            source, "reflectors", f"<{len(refl)} reflectors>", f"at most {MAX_REFLECTORS}"
        )
    ids, xy = [], []
    for i, r in enumerate(refl):
        where = f"reflectors[{i}]"
        check_fields(r, source, required=("id", "x", "y"), where=where)
        rid = r["id"]
        if not isinstance(rid, str) or not rid or len(rid) > MAX_ID_LENGTH:
            shown = rid if not isinstance(rid, str) or len(rid) <= 80 else (
                f"{rid[:20]}... ({len(rid)} characters)"
            )
            raise input_error(
                source, f"{where}.id", shown,
                f"a non-empty string of at most {MAX_ID_LENGTH} characters",
            )
        ids.append(rid)
        xy.append(
            tuple(
                require_range(
                    r[k], source, f"{where}.{k}", -MAX_COORDINATE_M, MAX_COORDINATE_M,
                    unit="m", why="a site of at most 10 km",
                )
                for k in ("x", "y")
            )
        )
    return ReflectorMap(tuple(ids), np.array(xy, dtype=float).reshape(-1, 2), source=source)


def default_lab_map():
    """The embedded, illustrative lab: 20 m × 12 m hall with 8 reflectors (SPEC §9).

    Returns
    -------
    ReflectorMap
    """
    name = "plant/data/lab_map.json"
    text = resources.files("tricycle_workbench.plant").joinpath("data/lab_map.json")
    text = text.read_text("utf-8")
    return _from_file_dict(load_json(name, MAP_SCHEMA, text=text), name)


def load_map(path=None):
    """Load a ``tricycle-map/1`` file.

    Parameters
    ----------
    path : str or Path or None
        Map file; ``None`` returns :func:`default_lab_map`.

    Returns
    -------
    ReflectorMap

    Raises
    ------
    TricycleInputError
        Unreadable file, bad JSON or schema, a missing or unknown field, or an invalid map.
    """
    if path is None:
        return default_lab_map()
    return _from_file_dict(load_json(path, MAP_SCHEMA), str(path))
