"""The README and docs/: every example runs, every console sample is what the command prints, the command table
is the CLI's, every relative link resolves.

Each page's fenced blocks run in order in one temporary folder holding a copy of ``tests/data`` (the examples
are written to run from the repository's root). ```sh blocks run line by line: an ``airfoilmesh`` command
in-process through ``main(argv)`` (what the ``airfoilmesh`` script calls), any other line in bash. ```console
blocks run command by command, their stdout compared line by line; ```python blocks run in one fresh namespace
per page; ```toml blocks are parsed. A block whose line before it is ``<!-- file: NAME -->`` is written to NAME
first; ``<!-- not run: reason -->`` leaves one out (kept few). The design pages (docs/design/) quote the source:
their blocks are excerpts and are not run; their links are checked with the others'.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from airfoilmesh.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, *sorted(DOCS.rglob("*.md"))]
#: The pages whose blocks are examples a user runs; the design pages quote the source (excerpts, not examples).
EXAMPLES = [p for p in PAGES if DOCS / "design" not in p.parents]
LANGUAGES = {"sh", "console", "python", "toml", "text", ""}

#: The design pages docs/index.md links.
DESIGN = {DOCS / "design" / f"{name}.md"
          for name in ("generation", "refinement", "curving", "adaptation", "formats", "study", "layers", "cases")}


@dataclass(frozen=True)
class Block:
    page: Path
    line: int          # 1-based line of the opening fence
    language: str
    body: str
    note: str          # the HTML comment on the line before the fence, without <!-- -->, or ""

    def __str__(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line} ({self.language})"


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of a page (fences at the start of a line), in order."""
    lines = page.read_text().splitlines()
    found, i = [], 0
    while i < len(lines):
        m = re.fullmatch(r"```(\S*)\s*", lines[i])
        if not m:
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines)) if lines[j].rstrip() == "```"), None)
        assert end is not None, f"{page.relative_to(ROOT)}:{i + 1}: a fence that is not closed"
        c = re.fullmatch(r"<!--(.*)-->", lines[i - 1].strip()) if i else None
        found.append(Block(page, i + 1, m.group(1), "\n".join(lines[i + 1:end]) + "\n",
                           c.group(1).strip() if c else ""))
        i = end + 1
    return found


def _prose(page: Path) -> str:
    """The page without its fenced blocks and inline code, where links are."""
    text = re.sub(r"^```.*?^```[ \t]*$", "", page.read_text(), flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    return env


SHELL_PRELUDE = 'set -euo pipefail\nairfoilmesh() { "$AIRFOILMESH_PYTHON" -m airfoilmesh "$@"; }\n'


def _shell(script: str, cwd: Path) -> subprocess.CompletedProcess:
    env = _env() | {"AIRFOILMESH_PYTHON": sys.executable}
    return subprocess.run(["bash", "-c", SHELL_PRELUDE + script], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def _words(line: str) -> list[str]:
    """A shell line as words, comments dropped; operators (``>``, ``|``, ``&&``, ...) are words of their own."""
    lex = shlex.shlex(line, posix=True, punctuation_chars=True)
    lex.whitespace_split = True
    return list(lex)


def _command(line: str, cwd: Path) -> tuple[int, str, str]:
    """Run one line of a shell example: an ``airfoilmesh`` command in-process through ``main(argv)``, as the
    ``airfoilmesh`` script does (quick: no interpreter start per command), anything else in bash."""
    words = _words(line)
    if not words or words[0] != "airfoilmesh" or any(set(w) <= set("();<>|&") for w in words):
        r = _shell(line, cwd)
        return r.returncode, r.stdout, r.stderr
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(words[1:])
    finally:
        os.chdir(here)
    return status, out.getvalue(), err.getvalue()


def _sessions(block: str) -> list[tuple[str, list[str]]]:
    """A console block as (command, expected output lines); ``$ `` starts a command."""
    sessions: list[tuple[str, list[str]]] = []
    for line in block.splitlines():
        if line.startswith("$ "):
            sessions.append((line[2:], []))
        else:
            assert sessions, f"console output before any command: {line!r}"
            sessions[-1][1].append(line)
    return sessions


def _run(block: Block, folder: Path, namespace: dict) -> None:
    if block.language == "sh":
        for line in block.body.splitlines():
            assert not line.rstrip().endswith("\\") and "<<" not in line, f"{block}: one command per line"
            status, _, err = _command(line, folder)
            assert status == 0, f"{block}: {line} failed (exit {status}):\n{err}"
    elif block.language == "console":
        for command, expected in _sessions(block.body):
            status, out, err = _command(command, folder)
            assert status == 0, f"{block}: {command} failed (exit {status}):\n{err}"
            assert [line.rstrip() for line in out.splitlines()] == expected, f"{block}: {command}"
    elif block.language == "python":
        here = os.getcwd()
        os.chdir(folder)
        try:
            exec(compile(block.body, str(block), "exec"), namespace)  # noqa: S102 - the page's own example
        finally:
            os.chdir(here)
    elif block.language == "toml":
        tomllib.loads(block.body)


RUNNABLE = [p for p in EXAMPLES if any(b.language in ("sh", "console", "python") for b in blocks(p))]


@pytest.mark.parametrize("page", RUNNABLE, ids=[str(p.relative_to(ROOT)) for p in RUNNABLE])
def test_every_example_of_the_page_runs(page, tmp_path, monkeypatch):
    shutil.copytree(ROOT / "tests" / "data", tmp_path / "tests" / "data")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__main__"}
    for block in blocks(page):
        if block.note.startswith("not run:"):
            continue
        if block.note.startswith("file:"):
            (tmp_path / block.note.removeprefix("file:").strip()).write_text(block.body)
        _run(block, tmp_path, namespace)


def test_blocks_are_of_known_languages_and_few_are_left_out():
    every = [b for page in EXAMPLES for b in blocks(page)]
    assert [str(b) for b in every if b.language not in LANGUAGES] == [], f"fence languages: {sorted(LANGUAGES)}"
    skipped = [b for b in every if b.note.startswith("not run:")]
    assert all(b.note.removeprefix("not run:").strip() for b in skipped), "a block left out says why"
    assert len(skipped) <= 8, [str(b) for b in skipped]
    notes = {b.note.split(":")[0] for b in every if b.note}
    assert notes <= {"not run", "file"}, notes


def test_the_console_samples_of_today_are_kept():
    commands = {command for page in EXAMPLES for b in blocks(page) if b.language == "console"
                for command, _ in _sessions(b.body)}
    assert {"airfoilmesh verify test.gri", "airfoilmesh connectivity test.gri -o tables",
            "airfoilmesh curve test.gri -o q2.gri -q 2 --all", "airfoilmesh convert test.gri test.su2"} <= commands


def test_readme_is_a_map_of_at_most_300_lines():
    assert len(README.read_text().splitlines()) <= 300


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(actions[0].choices) if actions else {}


def test_readme_command_table_lists_exactly_the_commands_of_the_cli():
    parser = build_parser()
    commands = _subcommands(parser)
    rows = re.findall(r"^\| `airfoilmesh ([^`]*)` \|", README.read_text(), flags=re.M)
    listed = set()
    for row in rows:
        words = row.split()
        p = parser
        if not words[0].startswith("-"):
            p = commands[words[0]]
            modes = _subcommands(p)
            listed.add(words[0])
            if modes:
                p = modes[words[1]]
                listed.add(f"{words[0]} {words[1]}")
        known = {o for a in p._actions for o in a.option_strings}
        options = set(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", row))
        assert options <= known, (row, options - known)
    expected = set(commands) | {f"{name} {mode}" for name, p in commands.items() for mode in _subcommands(p)}
    assert listed == expected


def _anchors(page: Path) -> set[str]:
    """GitHub's anchors of a page's headings: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"^```.*?^```[ \t]*$", "", page.read_text(), flags=re.S | re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
            for h in re.findall(r"^#+ (.*)$", text, flags=re.M)}


def _links() -> list[tuple[Path, str, Path, str]]:
    """Every relative link of the pages: (page, link, target file, anchor)."""
    found = []
    for page in PAGES:
        for link in re.findall(r"\]\(([^)\s]+)\)", _prose(page)):
            if re.match(r"[a-z]+:", link):
                continue
            path, _, anchor = link.partition("#")
            found.append((page, link, (page.parent / path).resolve() if path else page, anchor))
    return found


def test_every_relative_link_points_to_a_file_and_heading_that_exist():
    broken = []
    for page, link, target, anchor in _links():
        if not target.exists():
            broken.append(f"{page.relative_to(ROOT)}: {link}")
        elif anchor and target.suffix == ".md" and anchor not in _anchors(target):
            broken.append(f"{page.relative_to(ROOT)}: {link} (no such heading)")
    assert broken == []


def test_the_design_pages_docs_index_links_exist():
    assert sorted(str(p.relative_to(ROOT)) for p in DESIGN if not p.exists()) == []


def test_readme_first_height_table_is_the_wall_units_correlation():
    """The README's table of first heights (y+ = 1, c = 1) is geometry/wall_units' to the digits it prints, and
    its formula is the one wall_units computes: the README cannot drift from the code."""
    from airfoilmesh.geometry.wall_units import CHORD_REYNOLDS, first_height_table

    text = README.read_text()
    assert "Cf = (2 log10 Re − 0.65)^−2.3" in text and "y = y+ c / (Re √(Cf / 2))" in text
    rows = re.findall(r"^\| (\d(?:\.\d+)?e\d+) \| (0\.\d+) \| (\d\.\d+e-\d+) \|$", text, flags=re.M)
    assert [float(re_) for re_, _, _ in rows] == list(CHORD_REYNOLDS)
    for (re_, cf, h), (_, cf_code, h_code) in zip(rows, first_height_table(CHORD_REYNOLDS)):
        assert cf == f"{cf_code:.5f}", re_
        assert h == f"{h_code:.3e}".replace("e-0", "e-"), re_


def test_readme_viscous_config_is_the_example_file():
    """The README's three-element config at Re = 9e6 is examples/three-element-viscous.toml (same elements,
    mesh and layers; the file adds comments and its [study])."""
    from airfoilmesh.config import load_config, parse_config

    (block,) = [b for b in blocks(README) if b.note == "file: viscous.toml"]
    shown, example = parse_config(block.body), load_config(ROOT / "examples" / "three-element-viscous.toml")
    assert shown.spec == example.spec
    assert [e.name for e in shown.elements] == [e.name for e in example.elements] == ["Slat", "Main", "Flap"]
