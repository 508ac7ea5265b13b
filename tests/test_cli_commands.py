"""Every subcommand the README documents is in `hopsim --help`; a broken command module fails loudly."""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

import pytest

from hopsim import cli

ROOT = Path(__file__).resolve().parent.parent
# `hopsim CMD` in the README's code and inline code: ".venv/bin/hopsim run ...", "`hopsim dispersion ...`"
DOCUMENTED = re.compile(r"(?:bin/|`)hopsim ([a-z][a-z-]*)(?: ([a-z][a-z-]*))?")
NESTED = {"terrain"}  # commands with their own subcommands


def _documented() -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for cmd, sub in DOCUMENTED.findall((ROOT / "README.md").read_text()):
        found.setdefault(cmd, set())
        if cmd in NESTED and sub:
            found[cmd].add(sub)
    return found


def _help(args: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert cli.main([*args, "--help"]) == 0
    return capsys.readouterr().out


def _commands(help_text: str) -> set[str]:
    # argparse lists the subcommands as "{run,plan,...}" in the usage line
    match = re.search(r"\{([a-z,-]+)\}", help_text)
    assert match, help_text
    return set(match.group(1).split(","))


def test_every_documented_subcommand_is_in_help(capsys: pytest.CaptureFixture[str]) -> None:
    documented = _documented()
    assert len(documented) >= 10, documented  # the README's usage block was found
    listed = _commands(_help([], capsys))
    assert set(documented) <= listed, set(documented) - listed
    for cmd in NESTED:
        assert documented[cmd] and documented[cmd] <= _commands(_help([cmd], capsys)), documented[cmd]


def test_broken_command_module_fails_loudly(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "hopsim.cli_batch", None)  # its import raises ImportError
    with pytest.raises(ImportError):
        cli.build_parser()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the crash log
    assert cli.main(["--help"]) == 1  # not a parser without the batch commands
    err = capsys.readouterr().err
    assert re.search(r"internal error: (ModuleNotFound|Import)Error: .*hopsim\.cli_batch", err), err


def test_version_prints_the_package_and_code_version(capsys: pytest.CaptureFixture[str]) -> None:
    from hopsim.version import code_version

    assert cli.main(["--version"]) == 0
    out = capsys.readouterr().out.strip()
    assert re.fullmatch(r"hopsim \S+ \(code version [0-9a-f]{16}\)", out) and code_version() in out


def test_config_prints_the_resolved_scenario_that_loads_back(capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    from hopsim.config import load_scenario, scenario_from_dict

    assert cli.main(["config", "valley-plateau", "--seed", "7", "--planner", "protrusion",
                     "--set", "planner.d_max_m=6"]) == 0
    data = yaml.safe_load(capsys.readouterr().out)
    cfg = scenario_from_dict(data, "printed")
    assert (cfg.seed, cfg.planner.name, cfg.planner.d_max_m) == (7, "protrusion", 6.0)
    expected = load_scenario("valley-plateau", ["seed=7", "planner.name=protrusion", "planner.d_max_m=6"])
    assert cfg == expected


@pytest.mark.parametrize(("args", "message"), [
    (["config", "valley-plateau", "--set", "planner.bogus=1"], "planner.bogus: unknown key"),
    (["config", "nosuch"], "unknown scenario 'nosuch'"),
    (["config", "valley-plateau", "--planner", "nope"], "nope"),
])
def test_config_errors_are_one_line(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
