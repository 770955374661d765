"""``python -m phs_blocks`` is ``phs-blocks``; the shell completion scripts complete what the
parser accepts (read here from the parser itself, not from the generator's tree)."""

import argparse
import functools
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from phs_blocks.cli import build_parser, main
from phs_blocks.completion import SHELLS, script

PHS_BLOCKS = shutil.which("phs-blocks", path=str(Path(sys.executable).parent))


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {o for a in parser._actions for o in a.option_strings}


@pytest.mark.long  # two fresh interpreters per case (~1 s each on an idle machine)
def test_python_m_runs_the_command_line_with_the_same_exit_status():
    assert PHS_BLOCKS is not None
    for args, status in [(["--version"], 0), (["simulate", "no-such-scenario.yaml"], 2)]:
        module = subprocess.run([sys.executable, "-m", "phs_blocks", *args], capture_output=True, text=True)
        script_ = subprocess.run([PHS_BLOCKS, *args], capture_output=True, text=True)
        assert module.returncode == script_.returncode == status, args
        assert module.stdout == script_.stdout
        assert "Traceback" not in module.stderr
        if status == 2 and args:
            assert module.stderr.strip().splitlines()[-1] == script_.stderr.strip().splitlines()[-1]
            assert "no-such-scenario.yaml" in module.stderr


def test_completion_command_prints_the_script(capsys):
    assert main(["completion", "bash"]) == 0
    assert capsys.readouterr().out == script("bash")
    with pytest.raises(SystemExit) as exit_:
        main(["completion", "tcsh"])
    assert exit_.value.code == 2


@functools.cache
def bash_script() -> str:
    return script("bash")


def long(options: set[str]) -> set[str]:
    return {o for o in options if o.startswith("--")}


def bash_complete(line: str) -> set[str]:
    """What the generated bash script offers for the command line ``line`` (cursor at its end)."""
    words = line.split(" ")
    program = (bash_script() + "\nCOMP_WORDS=(" + " ".join(f"'{w}'" for w in words) + ")\n"
               f"COMP_CWORD={len(words) - 1}\n_phs_blocks\nprintf '%s\\n' \"${{COMPREPLY[@]}}\"\n")
    proc = subprocess.run(["bash", "-c", program], capture_output=True, text=True, cwd="/", check=True)
    return {w for w in proc.stdout.splitlines() if w}


def test_bash_script_is_valid_bash():
    proc = subprocess.run(["bash", "-n"], input=bash_script(), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_bash_completes_every_subcommand_and_option_of_the_parser():
    parser = build_parser()
    commands = _subparsers(parser)
    assert {"simulate", "check", "identify", "sweep", "fmu", "completion"} <= set(commands)
    assert bash_complete("phs-blocks ") == set(commands)
    assert bash_complete("phs-blocks -") == _options(parser)
    assert bash_complete("phs-blocks --") == long(_options(parser))
    assert bash_complete("phs-blocks si") == {c for c in commands if c.startswith("si")}
    for name, sub in commands.items():
        assert bash_complete(f"phs-blocks {name} -") == _options(sub), name
        for nested, subsub in _subparsers(sub).items():  # phs-blocks fmu build
            assert nested in bash_complete(f"phs-blocks {name} ")
            assert bash_complete(f"phs-blocks {name} {nested} -") == _options(subsub)


def test_bash_completes_the_choices_of_an_option():
    simulate = _subparsers(build_parser())["simulate"]
    method = next(a for a in simulate._actions if "--method" in a.option_strings)
    assert bash_complete("phs-blocks simulate --method ") == set(method.choices)
    assert bash_complete("phs-blocks simulate --method ra") == {c for c in method.choices if c.startswith("ra")}
    assert bash_complete("phs-blocks completion ") == set(SHELLS)


@pytest.mark.parametrize("shell", ["zsh", "fish"])
def test_other_shells_scripts_parse(shell):
    text = script(shell)
    for name in _subparsers(build_parser()):
        assert name in text
    if shutil.which(shell) is None:
        pytest.skip(f"{shell} is not installed")
    proc = subprocess.run([shell, "-n"], input=text, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
