"""validation/progress.py: which reporter is chosen, and what it writes."""

import io
import sys
from typing import ClassVar

from tricycle_workbench.validation import progress


class _FakeBar:
    made: ClassVar[list] = []

    def __init__(self, total, desc, unit):
        self.total, self.desc, self.n, self.closed = total, desc, 0.0, False
        _FakeBar.made.append(self)

    def update(self, k):
        self.n += k

    def close(self):
        self.closed = True


def test_a_notebook_kernel_gets_the_widget_bar(monkeypatch):
    monkeypatch.setitem(sys.modules, "ipykernel", object())
    monkeypatch.setattr(progress, "auto_tqdm", _FakeBar)
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # not a terminal: a kernel's stream
    pr = progress.Progress(4, "paper-track")
    pr.add(1.5)
    pr.add(2.5)
    bar = _FakeBar.made[-1]
    assert (bar.total, bar.desc, bar.n, bar.closed) == (4, "paper-track", 4.0, True)
    assert sys.stderr.getvalue() == ""  # no plain lines next to the widget


def test_outside_a_kernel_a_log_gets_plain_lines(monkeypatch):
    monkeypatch.delitem(sys.modules, "ipykernel", raising=False)
    log = io.StringIO()
    pr = progress.Progress(2, "budget", stream=log)
    pr.add(2)
    assert pr.bar is None
    assert log.getvalue().startswith("budget: 2/2 runs (100 %)")
