"""Every command shows its defaults, refuses an unusable output path in one line, and
the package's documentation points only at files that are in the repository."""

import argparse
import re
import subprocess
from pathlib import Path

import pytest

from timbertwin.cli import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_command_is_built():
    assert set(_subparsers()) == set(COMMANDS)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_option_of_every_command_shows_its_default(command):
    p = _subparsers()[command]
    if p.get_default("_missing"):
        pytest.skip(f"{command} needs an extra: {p.get_default('_missing')}")
    formatter = p._get_formatter()
    missing = []
    for action in p._actions:
        if not action.option_strings or action.required:
            continue  # positional or required: there is no default to show
        if isinstance(action, argparse._HelpAction | argparse._VersionAction):
            continue
        shown = formatter._expand_help(action) if action.help else ""
        if "default" not in shown.lower():
            missing.append(f"{'/'.join(action.option_strings)}: {shown!r}")
    assert not missing, f"timbertwin {command} --help shows no default for: {missing}"
    text = p.format_help()
    assert "(default: " in text


def test_defaults_are_shown_as_a_person_reads_them():
    assemble = _subparsers()["assemble"].format_help()
    assert "--seed SEED           seed of the disturbances (default: 0)" in assemble
    assert "never ask the human (default: off)" in assemble
    assert "(default: $TIMBERTWIN_DB, else" in assemble  # an own default is not repeated
    assert "(default: None)" not in assemble


@pytest.fixture
def a_file(tmp_path) -> Path:
    f = tmp_path / "a_file"
    f.write_text("not a folder")
    return f


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["design", "--no-meshes", "--no-drawing", "--out", "{bad}"], "--out"),
        (["example", "--out", "{bad}"], "--out"),
        (["teach", "--out", "{bad}/demo.csv"], "--out"),
        (["learn", "{tmp}/no_demo.csv", "--out", "{bad}/skill.json"], "--out"),
        (["demo", "--out", "{bad}"], "--out"),
        (["campaign", "--skill", "{bad}/skill.json", "--report", "{bad}"], "--report"),
        (["report", "c", "--db", "{tmp}/r.db", "--out", "{bad}"], "--out"),
    ],
)
def test_an_output_path_that_cannot_be_written_is_refused_in_one_line(
    argv, option, a_file, tmp_path, capsys
):
    bad = a_file / "x"
    args = [a.format(bad=bad, tmp=tmp_path) for a in argv]
    if args[0] in ("campaign", "report", "demo"):
        pytest.importorskip("sqlalchemy", reason=f"{args[0]} needs the store extra (sqlalchemy)")
    assert main(args) == 1
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert f"timbertwin {args[0]}: error: {option} {bad}" in err
    assert f"{a_file} is a file, not a folder" in err
    assert f"give {option} a place you can write to" in err


def test_a_folder_given_as_an_output_file_is_refused(tmp_path, capsys):
    assert main(["teach", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert f"--out {tmp_path}: this is a folder; give --out a file name" in err


def _tracked(*patterns: str) -> list[Path]:
    out = subprocess.run(
        ["git", "ls-files", *patterns], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    return [ROOT / p for p in out]


def test_the_package_and_its_docs_point_only_at_files_in_the_repository():
    names = {p.name for p in _tracked()} | {p.name for p in (ROOT / "docs").glob("*.md")}
    sources = [*(ROOT / "src").rglob("*.py"), *(ROOT / "docs").glob("*.md"), ROOT / "README.md"]
    wrong = []
    for path in sources:
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(r"[\w./-]*\b[A-Za-z_][\w-]*\.md\b", text):
            if Path(m.group(0)).name not in names:
                wrong.append(f"{path.relative_to(ROOT)}: {m.group(0)}")
        if "SIM_NOTES" in text:
            wrong.append(f"{path.relative_to(ROOT)}: SIM_NOTES")
    assert not wrong, wrong
