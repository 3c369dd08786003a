"""Both command lines are built the same way (``tablegen.commands``, ``service.commands``: one module per
sub-command, ``register`` and ``run``), and a command module that fails to import is an error that names it,
never a sub-command silently left out of ``--help``."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import REPO


@pytest.mark.parametrize("prog", ["tablegen", "service"])
def test_a_command_module_that_fails_to_import_is_an_error(prog):
    cli = "tablegen.cli" if prog == "tablegen" else "service.cli"
    code = (f"import sys, {prog}.commands as c; c.COMMANDS.append('no_such_command'); "
            f"from {cli} import main; sys.exit(main(['--help']))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode != 0 and "usage:" not in p.stdout
    assert f"the command module {prog}.commands.no_such_command cannot be imported" in p.stderr, p.stderr[-2000:]


@pytest.mark.parametrize("prog", ["tablegen", "service"])
def test_every_listed_command_module_registers_one_sub_command_that_runs_it(prog):
    import argparse
    import importlib

    commands = importlib.import_module(f"{prog}.commands").COMMANDS
    for name in commands:
        module = importlib.import_module(f"{prog}.commands.{name}")
        sub = argparse.ArgumentParser().add_subparsers(dest="command")
        module.register(sub)
        (parser,) = sub.choices.values()
        assert parser.get_default("func") is module.run, name


def test_qsam_sub_commands_are_its_command_modules():
    from service.cli import build_parser
    from service.commands import COMMANDS

    help_text = build_parser().format_help()
    assert all(f"    {name} " in help_text for name in COMMANDS)
    assert COMMANDS == ["replay", "run", "demo"]
