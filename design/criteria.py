"""The criteria of the stability-margin gate: one table, :data:`CRITERIA`, that everything reads.

Owns what ``tricycle check`` evaluates (SPEC §4.4): one frozen :class:`Criterion` per criterion
— its name, where it is evaluated (per entry at its own speed, and/or along the schedule), its
requirement (a :class:`~tricycle_workbench.design.thresholds.Thresholds` field or a fixed
bound, or none: reported, not gated), its unit, its column in the per-entry report, how it is
measured and what it guards. The runner (:mod:`tricycle_workbench.design.check`) builds every
result row from this table, the report (:mod:`tricycle_workbench.design.check_report`) takes its
columns from it, and ``docs/check-criteria.md`` is :func:`markdown_table` (a test compares).

The robot's steering-servo lag τ is in the loop for every criterion. Per entry at its speed v
the criteria see the entry's fixed gains; along the schedule (SPEC §10 rule) they see the
envelope = each direction's speed range widened by the speed tolerance plus the held region
toward zero, where the exact Routh boundaries give the unstable speed ranges and a sweep plus
golden section gives the worst point of the others. In the time domain the decay requirement is
not applied in the held region toward zero (any gains' decay rate tends to 0 as v → 0).
"""

from dataclasses import dataclass, fields

from tricycle_workbench.design.thresholds import CONFIG_KEYS, Thresholds

__all__ = [
    "CRITERIA",
    "DOMAIN_UNIT",
    "OPT_IN_OPTIONS",
    "PLACES",
    "Criterion",
    "criterion",
    "markdown_table",
    "names",
]

#: Where a criterion is evaluated: at every entry's own speed, or along the schedule.
PLACES = ("entry", "schedule")
#: Unit placeholder: 1/s for a time-domain table, 1/m for a distance-domain one.
DOMAIN_UNIT = "1/s or 1/m"


@dataclass(frozen=True)
class Criterion:
    """One criterion of the gate.

    Attributes
    ----------
    name : str
        Name in the report (``criterion`` of every result row).
    places : tuple of str
        Where it is evaluated: ``"entry"`` and/or ``"schedule"``.
    measured : str
        How the value is computed (for the documentation).
    guards : str
        What a failure means (for the documentation).
    op : str or None
        Comparison of the value with the bound: ``"<"``, ``">"``, ``">="``; ``None`` =
        reported, not gated.
    threshold : str or None
        Field of :class:`~tricycle_workbench.design.thresholds.Thresholds` that is the bound;
        ``None`` = the fixed ``bound``.
    bound : float
        Fixed bound when ``threshold`` is ``None``.
    positive : bool
        The value must also be > 0 (the requirement reads ``> 0`` when the threshold is 0).
    unit : str
        Unit of the value: ``"-"``, ``"|z|"``, ``"deg"``, ``"rad/s"``, ``"s"`` or
        :data:`DOMAIN_UNIT`.
    column : str or None
        Header of its column in the per-entry table; ``{req}`` is replaced by the requirement
        without spaces. ``None`` = no column.
    opt_in : str or None
        An opt-in criterion (the predicted response of issue #13): the field of
        :class:`tricycle_workbench.design.response.ResponseThresholds` that switches it on
        (it is evaluated only when that field is not ``None``); ``None`` = always evaluated.
    opt_threshold : str or None
        For an opt-in criterion, the field of ``ResponseThresholds`` that is the bound
        (``None`` = the fixed ``bound``).
    """

    name: str
    places: tuple
    measured: str
    guards: str
    op: str | None = None
    threshold: str | None = None
    bound: float = 1.0
    positive: bool = False
    unit: str = "-"
    column: str | None = None
    opt_in: str | None = None
    opt_threshold: str | None = None

    @property
    def gated(self):
        """True when the criterion decides the verdict."""
        return self.op is not None

    def active(self, response=None):
        """True when the criterion is evaluated (always, or its opt-in field is given)."""
        return self.opt_in is None or (
            response is not None and getattr(response, self.opt_in) is not None
        )

    def requirement(self, thresholds, response=None):
        """The requirement as reported, e.g. ``">= 0.4"``; ``None`` when not gated.

        Parameters
        ----------
        thresholds : Thresholds
        response : ResponseThresholds, optional
            The opt-in thresholds (needed for an opt-in criterion with ``opt_threshold``).

        Returns
        -------
        str or None
        """
        if self.op is None:
            return None
        if self.opt_threshold is not None:
            bound = getattr(response, self.opt_threshold)
        elif self.threshold is None:
            bound = self.bound
        else:
            bound = getattr(thresholds, self.threshold)
        if self.positive and not bound > 0:
            return "> 0"
        return f"{self.op} {bound:g}"

    def unit_in(self, pole_domain):
        """The unit for a table of this pole domain (``"time"`` or ``"distance"``)."""
        if self.unit != DOMAIN_UNIT:
            return self.unit
        return "1/m" if pole_domain == "distance" else "1/s"

    def header(self, thresholds):
        """Header of the per-entry column (``None`` without a column)."""
        if self.column is None:
            return None
        return self.column.format(req=(self.requirement(thresholds) or "").replace(" ", ""))


_LAGGED = "of τ s⁴ + s³ + p2 s² + p1 s + p0 (the closed-loop cubic with the servo lag)"
_RESPONSE = "predicted response from (ε_G, ξ, γ) = (e0, ξ0, 0), linear loop with servo lag: "
#: Option of each opt-in field of ``ResponseThresholds``.
OPT_IN_OPTIONS = {
    "initial_offset": "--initial-offset",
    "max_overshoot": "--max-overshoot",
    "rate_headroom": "--rate-headroom",
    "max_settling_distance": "--max-settling-distance",
    "max_noise_std": "--max-noise-std",
}

#: The criteria, in the order of the report's rows and columns.
CRITERIA = (
    Criterion(
        "routh",
        ("entry", "schedule"),
        "Routh–Hurwitz " + _LAGGED + "; the value is the gain-reduction margin p0 / "
        "(p1 (p2 − τ p1)) (< 1 iff stable). Along the schedule: the exact unstable speed "
        "ranges, from the real roots of the Hurwitz conditions as polynomials in v",
        "the loop is unstable",
        op="<",
        column="gm{req}",
    ),
    Criterion(
        "speed_tolerance",
        ("entry",),
        "exact stable speed interval of the entry's fixed gains (Routh boundaries in v); the "
        "value is the relative headroom min(v − lo, hi − v) / |v|",
        "the fixed gains lose stability within v(1 ± speed tolerance)",
        op=">",
        threshold="speed_tolerance",
        column="dv{req}",
    ),
    Criterion(
        "wheelbase_routh",
        ("schedule",),
        "Routh–Hurwitz along the schedule for the plant wheelbases L(1 ± tolerance) (every "
        "Hurwitz condition is monotone in L′, so the two ends decide); the value is the worst "
        "gain-reduction margin",
        "a plant wheelbase within the tolerance makes the scheduled gains unstable",
        op="<",
        column=None,
    ),
    Criterion(
        "damping",
        ("entry", "schedule"),
        "minimum damping ratio −Re s / |s| over every closed-loop pole",
        "an oscillatory, poorly damped response",
        op=">=",
        threshold="min_damping",
        column="ζ{req}",
    ),
    Criterion(
        "decay",
        ("entry", "schedule"),
        "minimum decay rate −Re s over every closed-loop pole (per metre, −Re s / |v|, for a "
        "distance-domain table); the simple law's zero-dynamics pole −v/L is named when it is "
        "the slowest",
        "a slow (or no) convergence to the line",
        op=">=",
        threshold="min_decay",
        positive=True,
        unit=DOMAIN_UNIT,
        column="decay{req}",
    ),
    Criterion(
        "wheelbase_damping",
        ("entry",),
        "minimum damping ratio over the plant wheelbases L′ in L(1 ± tolerance) (worst L′ by "
        "sweep and golden section)",
        "the damping requirement fails on a vehicle whose wheelbase differs from the table's",
        op=">=",
        threshold="min_damping",
        column="ζ(L′)",
    ),
    Criterion(
        "wheelbase_decay",
        ("entry",),
        "minimum decay rate over the plant wheelbases L′ in L(1 ± tolerance) (worst L′ by "
        "sweep and golden section)",
        "the decay requirement fails on a vehicle whose wheelbase differs from the table's",
        op=">=",
        threshold="min_decay",
        positive=True,
        unit=DOMAIN_UNIT,
        column="decay(L′)",
    ),
    Criterion(
        "discrete_stability",
        ("entry", "schedule"),
        "largest |z| of the loop discretised exactly (zero-order hold) at the robot's control "
        "period T",
        "the sampled law is unstable",
        op="<",
        unit="|z|",
        column="|z|{req}",
    ),
    Criterion(
        "discrete_damping",
        ("entry", "schedule"),
        "minimum damping ratio of s = ln z / T over the eigenvalues of the sampled loop",
        "the sampled law is poorly damped",
        op=">=",
        threshold="min_damping",
        column="ζ(z)",
    ),
    Criterion(
        "discrete_decay",
        ("entry", "schedule"),
        "minimum decay rate −ln|z| / T of the sampled loop (per metre for a distance-domain table)",
        "the sampled law converges too slowly",
        op=">=",
        threshold="min_decay",
        positive=True,
        unit=DOMAIN_UNIT,
        column="decay(z)",
    ),
    Criterion(
        "gain_reduction_margin",
        ("entry",),
        "factor by which the loop gain, broken at the steering-rate input, may fall before "
        "instability (closed form; the value of the routh column)",
        "reported, not gated",
    ),
    Criterion(
        "phase_margin",
        ("entry",),
        "smallest phase margin over the gain crossovers of the loop broken at the "
        "steering-rate input",
        "reported, not gated",
        unit="deg",
        column="PM[deg]",
    ),
    Criterion(
        "crossover",
        ("entry",),
        "gain crossover frequency where that phase margin occurs",
        "reported, not gated",
        unit="rad/s",
        column="ωc[rad/s]",
    ),
    Criterion(
        "delay_margin",
        ("entry",),
        "whole-loop delay margin min PM / ω_c over the crossovers, every term delayed",
        "reported, not gated",
        unit="s",
        column="DM[s]",
    ),
    Criterion(
        "delay_margin_pose",
        ("entry", "schedule"),
        "delay margin with only the pose-derived terms (ε, ξ) delayed and γ fed back undelayed "
        "from the encoder; 0 when the loop is unstable",
        "the loop cannot tolerate the localizer's latency",
        op=">=",
        threshold="delay",
        unit="s",
        column="DMpose{req}",
    ),
    # ---- opt-in: the predicted response from (ε_G, ξ, γ) = (e0, ξ0, 0) (design.response), in
    # the linear loop with the servo lag on a straight path; per entry and at the scheduled
    # gains between the entries (not in the held regions of the envelope)
    Criterion(
        "response_overshoot",
        ("entry", "schedule"),
        _RESPONSE + "overshoot of ε_G, max(0, −min ε_G·sign e0) / |e0|",
        "the truck crosses the line by more than the allowed fraction of its initial offset",
        op="<=",
        opt_in="max_overshoot",
        opt_threshold="max_overshoot",
    ),
    Criterion(
        "response_rate",
        ("entry", "schedule"),
        _RESPONSE + "peak commanded steering rate max|u| divided by the robot's steer_rate_max",
        "from the design offset the law demands more steering rate than the headroom allows "
        "(the servo saturates)",
        op="<=",
        opt_in="rate_headroom",
        opt_threshold="rate_headroom",
    ),
    Criterion(
        "response_steer",
        ("entry", "schedule"),
        _RESPONSE + "peak steering angle max|γ| divided by the robot's steer_max",
        "from the design offset the law demands more steering angle than the wheel has",
        op="<=",
        bound=1.0,
        opt_in="initial_offset",
    ),
    Criterion(
        "response_settling",
        ("entry", "schedule"),
        _RESPONSE + "settling distance |v|·(last time |ε_G| > 2 % of |e0|)",
        "the truck needs more distance than allowed to reach the line",
        op="<=",
        unit="m",
        opt_in="max_settling_distance",
        opt_threshold="max_settling_distance",
    ),
    Criterion(
        "response_noise_std",
        ("entry", "schedule"),
        "steady-state std of ε_G under the given pose noise (white at the control period, or "
        "Gauss–Markov), ZOH-sampled loop, discrete Lyapunov equation",
        "the localizer's noise makes the truck wander more than allowed",
        op="<=",
        unit="m",
        opt_in="max_noise_std",
        opt_threshold="max_noise_std",
    ),
)

_BY_NAME = {c.name: c for c in CRITERIA}


def criterion(name):
    """The :class:`Criterion` called ``name`` (``KeyError`` if there is none)."""
    return _BY_NAME[name]


def names(place=None, *, gated=None, response=None):
    """Names of the criteria evaluated, in table order.

    Parameters
    ----------
    place : {"entry", "schedule"}, optional
        Only the criteria evaluated there.
    gated : bool, optional
        Only the gated (True) or the reported (False) criteria.
    response : ResponseThresholds, optional
        The opt-in thresholds: the opt-in criteria they switch on are included (without it,
        none: the default gate).

    Returns
    -------
    tuple of str
    """
    return tuple(
        c.name
        for c in CRITERIA
        if (place is None or place in c.places)
        and (gated is None or c.gated == gated)
        and c.active(response)
    )


def _requirement_words(c):
    if not c.gated:
        return "— (reported)"
    if c.opt_in is not None:
        when = f"opt-in, with `{OPT_IN_OPTIONS[c.opt_in]}`"
        if c.opt_threshold is None:
            return f"{c.op} {c.bound:g} ({when})"
        return f"{c.op} `{c.opt_threshold}` (`{OPT_IN_OPTIONS[c.opt_threshold]}`; {when} only)"
    if c.threshold is None:
        return f"{c.op} {c.bound:g}"
    default = {f.name: f.default for f in fields(Thresholds)}[c.threshold]
    key = next(k for k, v in CONFIG_KEYS.items() if v == c.threshold)
    text = f"{c.op} `{c.threshold}` (`--{key}`, default {default:g})"
    return f"> 0 and {text}" if c.positive else text


def markdown_table():
    """The criteria as the Markdown page ``docs/check-criteria.md``.

    Returns
    -------
    str
    """
    lines = [
        "# Criteria of `tricycle check`",
        "",
        "Generated from `tricycle_workbench.design.criteria.CRITERIA` by "
        "`markdown_table()`; a test keeps this file equal to it. Every criterion has the "
        "robot's steering-servo lag τ in the loop. *entry*: at each entry's own speed with its "
        "fixed gains; *schedule*: along the schedule envelope of each direction (its speed "
        "range widened by the speed tolerance, plus the held region toward zero), worst "
        "point reported. Thresholds come from the options, else `[tool.tricycle.check]` of "
        "`pyproject.toml` (or `--config FILE`), else the defaults.",
        "",
        "| criterion | where | requirement | unit | how it is measured | a failure means |",
        "|---|---|---|---|---|---|",
    ]
    for c in CRITERIA:
        cells = (
            f"`{c.name}`",
            ", ".join(c.places),
            _requirement_words(c),
            c.unit,
            c.measured,
            c.guards,
        )
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
    lines += [
        "",
        "The `response_*` criteria are opt-in: without their option they are not evaluated "
        "and the gate is unchanged. They use the predicted response of "
        "`tricycle_workbench.design.response` from the design initial condition "
        "(`--initial-offset`, default 0.2 m when another of their options is given; "
        "`--initial-heading`), per entry and at the scheduled gains between the entries "
        "(not in the held regions of the envelope); `response_noise_std` needs `--pose-noise`.",
        "",
        "## Thresholds",
        "",
        "Fields of `tricycle_workbench.design.thresholds.Thresholds`; `speed_tolerance` also "
        "widens the schedule envelope, `wheelbase_tolerance` sets the plant wheelbases "
        "L′ ∈ L(1 ± tolerance) of the `wheelbase_*` criteria.",
        "",
        "| field | option / TOML key | default |",
        "|---|---|---|",
    ]
    keys = {v: k for k, v in CONFIG_KEYS.items()}
    for f in fields(Thresholds):
        lines.append(f"| `{f.name}` | `--{keys[f.name]}` / `{keys[f.name]}` | {f.default:g} |")
    return "\n".join(lines) + "\n"
