import subprocess
import sys

from tricycle_workbench.validation.cli import main


def test_help_lists_every_command(capsys):
    try:
        main(["--help"])
    except SystemExit as exc:
        assert exc.code == 0
    out = capsys.readouterr().out
    for cmd in ("derive", "tune", "check", "simulate", "localize", "validate"):
        assert cmd in out


def test_usage_error_exits_2():
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", "nonsense"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
