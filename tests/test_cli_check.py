"""Tests of the command line's help (validation.cli.build_parser with _options.HelpFormatter on
every sub-command): each option's default is said once, and never as "None" or "False"."""

import argparse

import pytest

from tricycle_workbench.validation.cli import build_parser


def _subparsers():
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def _option_blocks(text):
    """Option string → its whole help entry (the lines of one option, joined)."""
    blocks, key = {}, None
    for line in text.splitlines():
        if line.startswith("  -"):
            key = line.split()[0].rstrip(",")
            blocks[key] = line.strip()
        elif key is not None and line.startswith("   "):
            blocks[key] += " " + line.strip()
        else:
            key = None
    return blocks


@pytest.mark.parametrize("command", sorted(_subparsers()))
def test_help_says_each_default_once(command, monkeypatch):
    monkeypatch.setenv("COLUMNS", "1000")  # no wrapping: one line per help text
    parser = _subparsers()[command]
    text = parser.format_help()
    doubled = [line for line in text.splitlines() if line.count("(default:") > 1]
    assert not doubled, doubled
    assert "(default: None)" not in text and "(default: False)" not in text
    blocks = _option_blocks(text)
    for action in parser._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS:
            continue
        block = blocks[action.option_strings[0]]
        assert block.count("(default:") <= 1, block
        if action.nargs != 0 and action.default is not None:  # a value with a default: said
            assert block.count("(default") == 1, block
