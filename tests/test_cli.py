"""Tests of the ``tricycle`` root parser (:mod:`tricycle_workbench.validation.cli`): exactly the
eight sub-commands are registered, each with its own parser, help and handler."""

import argparse
import re
import signal
import subprocess
import sys
import time

import pytest

from tricycle_workbench.validation.cli import build_parser, main

#: A minimal valid command line of each sub-command (parsed only, never run).
MINIMAL = {
    "init": ["DIR"],
    "derive": [],
    "tune": ["--mode", "cruise", "--speeds", "0.5", "--zeta", "0.7", "--wn", "1"],
    "check": ["gains.json"],
    "export": ["gains.json", "-o", "law.c"],
    "simulate": ["--inputs", "in.csv", "--initial", "7,4,0,0", "--out", "logs"],
    "localize": "--detections d.csv --odometry o.csv --map m.json --initial 7,4,0 -o p.csv".split(),
    "validate": [],
}


def _subcommands(parser):
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert len(actions) == 1
    return actions[0]


def test_exactly_the_eight_subcommands_are_registered():
    sub = _subcommands(build_parser())
    assert list(sub.choices) == list(MINIMAL)
    assert sub.required and sub.dest == "command"
    # each one's own parser, named after it
    assert [p.prog for p in sub.choices.values()] == [f"tricycle {cmd}" for cmd in MINIMAL]


def test_root_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: tricycle [-h] COMMAND ...")
    listed = [line.split()[0] for line in out.splitlines() if re.match(r"    \w", line)]
    assert listed == list(MINIMAL)


@pytest.mark.parametrize("cmd", list(MINIMAL))
def test_each_subcommand_help_exits_0_with_its_usage(capsys, cmd):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    out, err = capsys.readouterr()
    assert out.startswith(f"usage: tricycle {cmd} ") and err == ""


@pytest.mark.parametrize("cmd", list(MINIMAL))
def test_each_subcommand_parses_a_minimal_command_line_to_its_handler(cmd):
    args = build_parser().parse_args([cmd, *MINIMAL[cmd]])
    assert args.command == cmd
    assert callable(args.func)
    assert args.func.__module__ == f"tricycle_workbench.validation.cli.{cmd}"


def test_usage_error_exits_2():
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", "nonsense"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "invalid choice: 'nonsense'" in proc.stderr


def test_help_does_not_import_the_heavy_modules():
    code = (
        "import sys\n"
        "from tricycle_workbench.validation.cli import build_parser\n"
        "build_parser()\n"
        "heavy = ('sympy', 'control', 'casadi', 'matplotlib', 'scipy',\n"
        "         'tricycle_workbench.plant.simulate',\n"
        "         'tricycle_workbench.validation.closed_loop')\n"
        "print(','.join(sorted(m for m in heavy if m in sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == ""


def _default_signals():
    """In the child: SIGINT and SIGTERM as a terminal gives them (the test runner's process may
    have inherited SIGINT ignored or blocked, and a child inherits both)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})


@pytest.mark.parametrize(("sig", "code", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                   (signal.SIGTERM, 143, "terminated")])
def test_signal_ends_cleanly_in_one_line(tmp_path, sig, code, word):
    proc = subprocess.Popen(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", "validate", "--scenario",
         "lab-tour", "--runs", "40", "--batch-size", "4", "--no-figures", "--no-progress",
         "--out", str(tmp_path / "campaign")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_default_signals,
    )
    deadline = time.monotonic() + 60
    while not (tmp_path / "campaign").exists() and time.monotonic() < deadline:
        time.sleep(0.1)  # the campaign has started working
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and word in lines[0] and "--resume" in lines[0], err
    assert "Traceback" not in err


def test_internal_error_is_one_line_exit_3(monkeypatch, capsys):
    from tricycle_workbench.validation.cli import derive

    def broken(args):
        raise RuntimeError("something\nwent wrong")

    real = derive.register

    def register(sub):
        real(sub)
        sub.choices["derive"].set_defaults(func=broken)

    monkeypatch.setattr(derive, "register", register)
    assert main(["derive"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "internal error: RuntimeError: something went wrong" in err[0]
    monkeypatch.setenv("TRICYCLE_DEBUG", "1")
    with pytest.raises(RuntimeError):
        main(["derive"])
