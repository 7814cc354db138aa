"""Progress of long validation work on stderr: a bar on a terminal, plain lines in a log.

Owns the one progress reporter that ``tricycle validate --runs``, ``--budget`` and the
campaigns share. On a terminal it is a :mod:`tqdm` bar (count, rate, elapsed time and ETA),
in a notebook kernel tqdm's widget bar (``tqdm.auto``: long notebook cells show their progress);
when stderr is not a terminal (a log file, a CI job) it writes a plain line now and then (at
most every :data:`LINE_INTERVAL` seconds and at the end), so that a log holds a few lines, not
thousands of carriage returns. Counts may be fractional (a campaign counts runs of every
controller: one controller's batch advances the count by a fraction of its runs).
"""

import sys
import time

from tqdm import tqdm
from tqdm.auto import tqdm as auto_tqdm

__all__ = ["LINE_INTERVAL", "Progress"]

#: Minimum time between two plain progress lines when stderr is not a terminal [s].
LINE_INTERVAL = 10.0


class Progress:
    """Progress of ``total`` units of work on stderr.

    Parameters
    ----------
    total : float
        Units of work to do (e.g. runs).
    label : str
        What is being done (the bar's prefix and the lines' subject).
    unit : str
        Name of a unit (``"runs"``).
    enabled : bool
        False (``--no-progress``) or nothing to do: writes nothing.
    stream : file, optional
        Default: ``sys.stderr``.
    """

    def __init__(self, total, label, unit="runs", enabled=True, stream=None):
        self.total, self.label, self.unit = total, label, unit
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(enabled) and total > 0
        self.done = 0.0
        self.t0 = self.t_line = time.perf_counter()
        self.bar = None
        if self.enabled and self.stream is sys.stderr and _in_notebook():
            self.bar = auto_tqdm(total=total, desc=label, unit=unit.rstrip("s") or unit)
        elif self.enabled and _is_terminal(self.stream):
            self.bar = tqdm(
                total=total,
                desc=label,
                file=self.stream,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total_fmt} "
                + unit
                + " [{elapsed}<{remaining}, {rate_fmt}]",
                unit=unit.rstrip("s") or unit,
                dynamic_ncols=True,
            )

    def add(self, k):
        """``k`` more units are done."""
        self.done += k
        if not self.enabled:
            return
        finished = self.done >= self.total * (1.0 - 1e-9)  # fractional counts add up to ~total
        if self.bar is not None:
            self.bar.update(k)
            if finished:
                self.bar.close()
            return
        now = time.perf_counter()
        if now - self.t_line >= LINE_INTERVAL or finished:
            self.t_line = now
            elapsed = now - self.t0
            left = elapsed * (self.total - self.done) / self.done if self.done > 0 else 0.0
            self.stream.write(
                f"{self.label}: {self.done:.0f}/{self.total:g} {self.unit} "
                f"({100.0 * self.done / self.total:.0f} %), {elapsed:.0f} s elapsed, "
                f"ETA {left:.0f} s\n"
            )
            self.stream.flush()


def _in_notebook():
    """True inside a Jupyter kernel (where ``tqdm.auto`` is the widget bar)."""
    return "ipykernel" in sys.modules and auto_tqdm is not tqdm


def _is_terminal(stream):
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())
