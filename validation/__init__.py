"""The robot's software stack (laser localizer, guidance controllers) and the harness that
runs it against the plant: closed-loop scenarios, metrics, plots, Monte Carlo, and the
``tricycle`` command line. Imports ``plant`` and ``design``."""

__all__ = []
