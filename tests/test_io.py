"""Output paths: every command checks where it will write before it starts work."""

import os
import sys

import pytest

from footdrake.errors import InputError
from footdrake.io import atomic_write_text, check_output_dir, check_output_file, reported_as

# /proc refuses new files even for root, for whom permission bits do not count.
UNWRITABLE = "/proc"
needs_proc = pytest.mark.skipif(not sys.platform.startswith("linux") or
                                not os.path.isdir(UNWRITABLE), reason="needs Linux /proc")


def _field(call) -> tuple[str, str]:
    with pytest.raises(InputError) as e:
        call()
    return e.value.source, e.value.message


def test_output_files(tmp_path):
    check_output_file("--json", tmp_path / "new.json")  # a new file in an existing folder
    check_output_file("--json", None)
    assert _field(lambda: check_output_file("--json", tmp_path))[1].startswith(
        "is a directory"), "a folder is not a file name"
    src, msg = _field(lambda: check_output_file("--json", tmp_path / "no" / "x.json"))
    assert src == "--json" and "does not exist" in msg, msg
    assert list(tmp_path.iterdir()) == [], "a check must leave nothing behind"


def test_output_folders(tmp_path):
    check_output_dir("--out", tmp_path / "a" / "b")  # made later, under a writable folder
    check_output_dir("--out", tmp_path)
    (tmp_path / "f").write_text("x")
    assert "not a folder" in _field(lambda: check_output_dir("--out", tmp_path / "f"))[1]
    assert "not a folder" in _field(lambda: check_output_dir("--out", tmp_path / "f" / "x"))[1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"], "nothing made by a check"


@needs_proc
def test_unwritable_places_are_refused_up_front():
    assert "not writable" in _field(lambda: check_output_file("--out", f"{UNWRITABLE}/m.json"))[1]
    assert "not writable" in _field(lambda: check_output_dir("--out", f"{UNWRITABLE}/runs"))[1]


@needs_proc
def test_a_write_that_fails_anyway_is_reported_as_bad_input():
    with pytest.raises(InputError) as e, reported_as("--out", f"{UNWRITABLE}/x/y.txt"):
        atomic_write_text(f"{UNWRITABLE}/x/y.txt", "text")
    assert e.value.source == "--out" and e.value.message.startswith("cannot write"), e.value


@needs_proc
@pytest.mark.parametrize("args", [
    ("train", "--demos", "DEMOS", "--out", f"{UNWRITABLE}/model.json"),
    ("demonstrate", "--expert", "oracle", "--count", "1", "--out", f"{UNWRITABLE}/d.json"),
    ("evaluate", "--terrains", "flat", "--policies", "nominal", "--runs", "1",
     "--out", f"{UNWRITABLE}/results"),
    ("reproduce", "--out", f"{UNWRITABLE}/results"),
    ("walk", "--json", f"{UNWRITABLE}/walk.json"),
    ("terrain", "export", "terrain1", "--out", f"{UNWRITABLE}/t.json"),
])
def test_commands_refuse_an_unwritable_output_in_one_line(run_cli, args):
    from footdrake.learning.model import default_demos_path

    args = [str(default_demos_path()) if a == "DEMOS" else a for a in args]
    r = run_cli(*args, timeout=120)
    assert r.returncode == 2, f"{args}: exit {r.returncode}: {r.stderr[-500:]}"
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("footdrake:")]
    assert len(lines) == 1 and "not writable" in lines[0], r.stderr[-500:]
    assert "Traceback" not in r.stderr


def test_exit_status_maps_what_a_user_causes_to_the_commands_statuses(capsys):
    # footdrake's commands and the example scripts (cli.run_script) share this mapping.
    from footdrake.cli import exit_status

    def bad_input():
        raise InputError("t.json", "boxes[0].size", "must be > 0")

    def interrupted():
        raise KeyboardInterrupt

    assert exit_status(lambda: None) == 0 and exit_status(lambda: 3) == 3
    assert exit_status(bad_input) == 2
    assert capsys.readouterr().err == "footdrake: error: t.json: boxes[0].size: must be > 0\n"
    assert exit_status(interrupted) == 130
    assert capsys.readouterr().err == "footdrake: interrupted\n"
    with pytest.raises(ValueError):
        exit_status(lambda: int("x"))  # a bug stays a traceback (exit status 1)


def test_version_is_the_package_version(run_cli):
    import footdrake

    p = run_cli("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"footdrake {footdrake.__version__}", \
        (p.returncode, p.stdout, p.stderr)
    from importlib.metadata import version

    assert version("footdrake") == footdrake.__version__, \
        "pyproject.toml must read the version from footdrake.__version__"
