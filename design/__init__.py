"""Control design: symbolic error dynamics, Routh–Hurwitz, pole placement, gain tables,
export and stability margins. ``design`` may import ``plant``'s model; never ``validation``.

One home per concept: the symbolic Routh–Hurwitz conditions of a polynomial are
:mod:`.routh`'s; the numeric loop quantities of the characteristic coefficients with the servo
lag (Hurwitz values, closed-loop poles, damping and decay, discrete poles, loop margins) are
:mod:`.margins`' (lag 0 is the ideal loop); placing poles and the poles of a variant's gains
are :mod:`.placement`'s; the loop under uncertainty (mismatch, lag, the fixed gains' stable
speed interval, the schedule envelope) is :mod:`.robustness`'; the python-control systems are
:mod:`.linear`'s. The gate ``tricycle check`` is four modules: :mod:`.thresholds` (the numbers
and their TOML configuration), :mod:`.criteria` (the table of criteria), :mod:`.check` (the
runner) and :mod:`.check_report` (the report and its text / JSON renderings).
"""

__all__ = []
