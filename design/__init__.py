"""Control design: symbolic error dynamics, Routh–Hurwitz, pole placement, gain tables,
export and stability margins. ``design`` may import ``plant``'s model; never ``validation``."""

__all__ = []
