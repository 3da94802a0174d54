"""The command line a new user meets: help for every option, output that
does not overwrite another scenario's, every written file printed, the
timing line, quiet Drake output, the field reference."""

import subprocess
import sys

import pytest

from cpg_drake.cli import DefaultRunDir, MakeParser, main


def _Subcommands():
    parser = MakeParser()
    sub = next(a for a in parser._actions
               if a.__class__.__name__ == "_SubParsersAction")
    return sub.choices


@pytest.mark.parametrize("name", sorted(_Subcommands()))
def test_every_option_of_every_subcommand_has_help(name):
    parser = _Subcommands()[name]
    for action in parser._actions:
        if action.dest == "help":
            continue
        assert action.help and len(action.help) > 10, (name, action.dest)
        # Options with a default or choices say so.
        if action.option_strings and action.default not in (None, False) \
                and not isinstance(action.default, bool):
            assert "default" in action.help, (name, action.dest)


def test_scenarios_lists_default_and_prints_the_field_reference(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("default ")
    assert "push_2000N" in out
    assert main(["scenarios", "--fields", "reflexes.rpy"]) == 0
    out = capsys.readouterr().out
    assert "reflexes.rpy.k_rpy" in out and "k_rpy of Eq. 6" in out
    assert "terrain" not in out
    assert main(["scenarios", "--fields", "nope"]) == 2
    assert "top-level fields are" in capsys.readouterr().err


def test_run_output_is_named_apart_and_lists_every_file(tmp_path, capsys,
                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert DefaultRunDir("default", None) == DefaultRunDir("default", "{}")
    assert DefaultRunDir("default", "{speed_mps: 0.5}") != \
        DefaultRunDir("default", None)
    assert main(["run", "--duration", "0.3"]) == 0
    first = capsys.readouterr().out
    assert main(["run", "--duration", "0.3", "--scenario-text",
                 "{speed_mps: 0.5}"]) == 0
    second = capsys.readouterr().out
    plain = DefaultRunDir("default", None, 0.3)
    other = DefaultRunDir("default", "{speed_mps: 0.5}", 0.3)
    assert plain != other and plain.exists() and other.exists()
    for out, directory in ((first, plain), (second, other)):
        for name in ("metrics.json", "scenario.yaml", "logs.npz",
                     "rpy.png"):
            assert f"wrote {directory / name}" in out
        assert "built in" in out and "simulated in" in out
    # An explicit --out holding another scenario's run is not overwritten.
    assert main(["run", "--duration", "0.3", "--out", str(plain),
                 "--scenario-text", "{speed_mps: 0.4}"]) == 2
    assert "another scenario" in capsys.readouterr().err
    assert main(["run", "--duration", "0.3", "--out", str(plain),
                 "--scenario-text", "{speed_mps: 0.4}", "--force"]) == 0


def test_a_run_prints_no_drake_warning_noise(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "cpg_drake.cli", "run", "--duration", "0.1",
         "--out", str(tmp_path / "quiet")], capture_output=True, text=True,
        timeout=300)
    assert done.returncode == 0, done.stderr
    output = done.stdout + done.stderr
    assert "half spaces" not in output and "WARNING" not in output


def test_html_alone_does_not_announce_a_live_server(tmp_path, capsys):
    assert main(["run", "--duration", "0.2", "--html", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "meshcat:" not in out and "replay.html" in out
    assert (tmp_path / "replay.html").stat().st_size > 10_000


def test_html_alone_keeps_drakes_server_log_quiet(tmp_path):
    """Drake logs "Meshcat listening for connections at ..." on its own
    handler (stderr): a replay-only run has no live view to announce."""
    import subprocess
    import sys
    run = subprocess.run(
        [sys.executable, "-m", "cpg_drake.cli", "run", "--duration", "0.05",
         "--html", "--no-progress", "--out", str(tmp_path / "html")],
        capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "listening" not in run.stderr + run.stdout
    live = subprocess.run(
        [sys.executable, "-c", "import cpg_drake.cli as c; c._MakeMeshcat()"],
        capture_output=True, text=True, timeout=300)
    assert "listening" in live.stderr + live.stdout     # the check can fail
