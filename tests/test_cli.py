"""The top-level command line: every bad command line is one line and exit code 2."""

import re

import pytest

from eelsweep.cli import main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["nosuch"], r"^eelsweep: error: argument COMMAND: invalid choice: 'nosuch' .*\(see eelsweep --help\)$"),
        (["simulate", "--bogus"], r"^eelsweep: error: unrecognized arguments: --bogus \(see eelsweep --help\)$"),
        (["run"], r"^eelsweep run: error: the following arguments are required: SPEC, --out"),
    ],
)
def test_bad_command_lines_are_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(message, err), err


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "simulate" in capsys.readouterr().out
