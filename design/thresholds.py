"""The thresholds of the stability-margin gate and their TOML configuration.

Owns :class:`Thresholds` (the frozen set of numbers every gated criterion of
:data:`tricycle_workbench.design.criteria.CRITERIA` is compared with, defaults SPEC §10),
:func:`find_pyproject` (the nearest pyproject.toml at or above a folder), :func:`load_config`
(threshold overrides from ``[tool.tricycle.check]`` of that pyproject.toml or of a ``--config``
TOML file) and :func:`configured_thresholds`, the one merge (defaults, then the file, then
explicit values) that both ``tricycle check`` and ``check_table(config=...)`` use, so that the
CI gate and a pytest gate cannot disagree. Light on purpose: the command line builds its option
defaults from :class:`Thresholds` at start-up.
"""

from dataclasses import dataclass
from pathlib import Path

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.core.fileio import require_number

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the tomli backport (a dependency there)
    import tomli as tomllib

__all__ = ["CONFIG_KEYS", "Thresholds", "configured_thresholds", "find_pyproject", "load_config"]

#: TOML key of ``[tool.tricycle.check]`` → field of :class:`Thresholds`.
CONFIG_KEYS = {
    "min-damping": "min_damping",
    "min-decay": "min_decay",
    "speed-tolerance": "speed_tolerance",
    "wheelbase-tolerance": "wheelbase_tolerance",
    "delay": "delay",
}


@dataclass(frozen=True)
class Thresholds:
    """Thresholds of the gate (defaults: SPEC §10).

    Parameters
    ----------
    min_damping : float
        Minimum damping ratio ζ of every closed-loop pole [-].
    min_decay : float
        Minimum decay rate min(−Re s) [1/s], or [1/m] for a distance-domain table; 0 means
        asymptotically stable.
    speed_tolerance : float
        Relative speed tolerance: fixed gains must be stable on v(1 ± tol) and the schedule
        envelope extends each direction's range by this fraction [-].
    wheelbase_tolerance : float
        Relative wheelbase mismatch L′ ∈ L(1 ± tol) the loop must survive [-].
    delay : float
        Latency of the pose-derived terms (ε, ξ) the loop must tolerate [s] (one control period
        plus the localizer's processing).
    """

    min_damping: float = 0.4
    min_decay: float = 0.0
    speed_tolerance: float = 0.1
    wheelbase_tolerance: float = 0.02
    delay: float = 0.02

    def __post_init__(self):
        src = "thresholds"
        require_number(self.min_damping, src, "min_damping", lo=-1.0, hi=1.0)
        require_number(self.min_decay, src, "min_decay", lo=0.0)
        require_number(self.speed_tolerance, src, "speed_tolerance", lo=0.0, hi=0.99)
        require_number(self.wheelbase_tolerance, src, "wheelbase_tolerance", lo=0.0, hi=0.99)
        require_number(self.delay, src, "delay", lo=0.0)


def find_pyproject(start=None):
    """The nearest ``pyproject.toml`` in ``start`` or one of its parent folders.

    Parameters
    ----------
    start : str or Path, optional
        Folder to start from; ``None`` = the current working directory.

    Returns
    -------
    Path or None
        The first ``pyproject.toml`` found going upward (whether or not it has a
        ``[tool.tricycle.check]`` table), relative to the current directory when ``start`` is
        ``None`` (``pyproject.toml``, ``../pyproject.toml``, …); ``None`` when there is none up
        to the root.
    """
    folder = Path.cwd() if start is None else Path(start)
    for depth, candidate in enumerate((folder, *folder.resolve().parents)):
        if (candidate / "pyproject.toml").is_file():
            if start is None:
                return Path(*[".."] * depth, "pyproject.toml")
            return candidate / "pyproject.toml"
    return None


def load_config(path=None, *, required=False):
    """Threshold overrides from a TOML file's ``[tool.tricycle.check]`` table.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; ``None`` = the nearest ``pyproject.toml`` in the current folder or above it
        (:func:`find_pyproject`), if any. A file given explicitly (``--config``) may hold the
        keys in ``[tool.tricycle.check]`` or at its top level.
    required : bool
        The file must exist (``--config``).

    Returns
    -------
    dict
        Field name of :class:`Thresholds` → value, for the keys present (``min-damping``,
        ``min-decay``, ``speed-tolerance``, ``wheelbase-tolerance``, ``delay``; underscores
        accepted too).

    Raises
    ------
    TricycleInputError
        Unreadable or invalid TOML, unknown key, or a non-numeric value.
    """
    explicit = path is not None
    if path is None:
        path = find_pyproject()
        if path is None:
            return {}
    path = Path(path)
    src = str(path)
    if not path.exists():
        if required or explicit:
            raise TricycleInputError(f"{src}: file not found", source=src)
        return {}
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise TricycleInputError(f"{src}: cannot read: {exc}", source=src) from None
    except ValueError as exc:  # tomllib.TOMLDecodeError
        raise TricycleInputError(f"{src}: invalid TOML: {exc}", source=src) from None
    section = data.get("tool", {}).get("tricycle", {}).get("check")
    where = "tool.tricycle.check"
    if section is None:
        if not explicit or "tool" in data:
            return {}
        section, where = data, ""
    if not isinstance(section, dict):
        raise input_error(src, where, section, "a TOML table")
    out = {}
    for key, value in section.items():
        name = CONFIG_KEYS.get(key) or (key if key in CONFIG_KEYS.values() else None)
        full = f"{where}.{key}" if where else key
        if name is None:
            raise TricycleInputError(
                f"{src}: unknown key '{full}' (expected one of {', '.join(CONFIG_KEYS)}; a typo?)",
                source=src,
                field=full,
                value=key,
            )
        out[name] = require_number(value, src, full)
    return out


def configured_thresholds(config=True, overrides=None):
    """The gate's thresholds: defaults, then a TOML file's values, then explicit overrides.

    This is the single merge used by ``tricycle check`` (``--config`` and the threshold
    options) and by ``check_table(..., config=...)``.

    Parameters
    ----------
    config : bool or str or Path
        ``True``: ``[tool.tricycle.check]`` of the nearest pyproject.toml at or above the
        current folder (none found: the defaults); a path: that TOML file, which must exist;
        ``False``: no file.
    overrides : dict, optional
        Field name of :class:`Thresholds` → value; ``None`` values are ignored (an option not
        given).

    Returns
    -------
    Thresholds

    Raises
    ------
    TricycleInputError
        A bad file (see :func:`load_config`) or a value out of range.
    """
    if config is True:
        values = load_config()
    elif config is False:
        values = {}
    else:
        values = load_config(config, required=True)
    values.update({k: v for k, v in (overrides or {}).items() if v is not None})
    return Thresholds(**values)
