"""Every code snippet of README.md and docs/*.md runs as written (issue 29 item 5).

Each fenced block carries a language tag. `sh` and `python` blocks run; the few that cannot run
here say so and why in the comment line above them, `<!-- snippet: not run: REASON -->` (a
cluster's daemons, SLURM, SSH hosts, the test suite itself, the wheel's install: tests/test_wheel.py),
and a python block that goes on from the one above says `<!-- snippet: continues -->` (it runs
after it, in one process). `text` blocks are listings (diagrams, printed output) and `toml`
blocks are parsed. Nothing else is allowed.

A doc's snippets run in its order, as a reader types them, in a copy of the repository
(its tracked files, `.venv` linked) with build/ as `make fmu fmu-native ssp` leaves it, from the
session's FMU builds (tests/conftest.py): `sh` blocks by bash -e from the copy's root, `python`
blocks by this venv's python. PATH holds no venv: a bare `fmpy` or `shearer` fails, as it does for
a reader without an activated venv. A dask scheduler address (tcp://HOST:PORT) is a LocalCluster's.
The snippets that run for a minute or more (the paper's runs through the FMU, the 0.5 ms runs,
`make paper`) are marked `slow_snippets`: `make test` leaves them out, `.ci/run` runs them.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN = ("sh", "python")
LISTED = ("text", "toml")
FENCE = re.compile(r"^(?P<indent> *)```(?P<tag>[^\s`]*)[^\n]*\n(?P<code>.*?)^(?P=indent)```[ \t]*$", re.M | re.S)
MARK = re.compile(r"<!-- snippet: (?P<what>not run|continues)(?:: (?P<why>.+?))? -->\s*$")
ADDRESS = re.compile(r"tcp://[\w.-]+:\d+")
# at most this many blocks of sh/python that do not run: a few, each with its reason
MOST_NOT_RUN = 6
# (doc, the block's first line): a minute or more each; make test leaves them out (-m "not slow_snippets")
SLOW = {("validation.md", ".venv/bin/shearer paper --engine core --out out/paper-core                # dt = 1 ms"),
        ("validation.md", "make paper      # also: shearer paper --preset guided --out out/paper-guided  (fmu, 1 ms)"),
        ("cutting.md", "import numpy as np"),           # both: four 12 s runs of the closed cutting loop
        ("fmu.md", "make fmu-native                                   # build/native/CoalShearer.fmu")}  # CMake, pytest


@dataclass(frozen=True)
class Snippet:
    doc: str          # the file's name
    line: int         # the fence's line, 1-based
    tag: str
    code: str         # dedented
    mark: str | None  # "not run", "continues" or None
    why: str | None

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}"

    @property
    def first_line(self) -> str:
        return self.code.splitlines()[0] if self.code else ""


def snippets(path: Path) -> list:
    text = path.read_text()
    found = []
    for match in FENCE.finditer(text):
        before = text[:match.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = MARK.search(before)
        found.append(Snippet(path.name, text.count("\n", 0, match.start()) + 1, match.group("tag"),
                             textwrap.dedent(match.group("code")), mark and mark.group("what"),
                             mark and mark.group("why")))
    return found


ALL = {path.name: snippets(path) for path in DOCS}


def test_every_block_has_a_tag_and_each_that_does_not_run_says_why():
    assert sum(len(found) for found in ALL.values()) > 25   # the reader is not vacuous
    problems = [f"{s.id}: tag {s.tag!r}" for found in ALL.values() for s in found if s.tag not in RUN + LISTED]
    problems += [f"{s.id}: not run, no reason" for found in ALL.values() for s in found
                 if s.mark == "not run" and not s.why]
    problems += [f"{s.id}: continues, but is no python block after one" for found in ALL.values()
                 for k, s in enumerate(found) if s.mark == "continues"
                 and (s.tag != "python" or k == 0 or found[k - 1].tag != "python")]
    assert problems == []
    not_run = [s.id for found in ALL.values() for s in found if s.mark == "not run"]
    assert len(not_run) <= MOST_NOT_RUN, not_run
    firsts = {(s.doc, s.first_line) for found in ALL.values() for s in found if s.tag in RUN}
    assert SLOW <= firsts, SLOW - firsts   # each slow mark names a block that is there


def test_the_reader_finds_indented_fences_marks_and_listings():
    """A break of the reader (an indented fence missed, a mark not read) fails here, not silently."""
    doc = ("x\n\n```sh\necho a\n```\n<!-- snippet: not run: a daemon -->\n```python\nimport os\n```\n"
           "1. a list item\n\n   ```python\n   x = 1\n   ```\n<!-- snippet: continues -->\n```python\ny = x\n```\n"
           "```text\nout\n```\n")
    path = Path(os.environ.get("TMPDIR", "/tmp")) / "snippet_reader_check.md"
    path.write_text(doc)
    try:
        found = snippets(path)
    finally:
        path.unlink()
    assert [(s.tag, s.code, s.mark, s.why) for s in found] == [
        ("sh", "echo a\n", None, None), ("python", "import os\n", "not run", "a daemon"),
        ("python", "x = 1\n", None, None), ("python", "y = x\n", "continues", None), ("text", "out\n", None, None)]


def test_every_toml_block_parses():
    blocks = [s for found in ALL.values() for s in found if s.tag == "toml"]
    assert blocks
    for snippet in blocks:
        tomllib.loads(snippet.code)


# -- running them -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def built(coal_shearer_fmu, cutting_load_fmu, cylinder_fmu, native_shearer_fmu, native_fmi3_fmu):
    """build/'s files as `make fmu fmu-native ssp` writes them: relative path -> the session's build."""
    return {"CoalShearer.fmu": coal_shearer_fmu, "CuttingLoad.fmu": cutting_load_fmu,
            "HydraulicCylinder.fmu": cylinder_fmu, "native/CoalShearer.fmu": native_shearer_fmu,
            "native/fmi3/CoalShearer.fmu": native_fmi3_fmu}


def repository_copy(dest: Path, built: dict) -> Path:
    """The tracked files (their times kept, so make finds build/ newer), .venv linked, build/ filled.
    The venv must be the one `make venv` made for this pyproject.toml: else the copy's make would
    reinstall it, editable, from the copy."""
    cksum = subprocess.run("cksum < pyproject.toml", shell=True, cwd=ROOT, capture_output=True, text=True)
    stamp = ROOT / ".venv" / f".installed-{cksum.stdout.split()[0]}"
    assert stamp.exists(), f"{stamp} missing: run `make venv` first (the snippets run make)"
    tracked = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in tracked.decode().split("\0"):
        if name and (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    (dest / ".venv").symlink_to(ROOT / ".venv")
    made = stamp.stat().st_mtime   # the stamp newer than pyproject.toml: make does not reinstall
    os.utime(dest / "pyproject.toml", (made - 1, made - 1))
    for relative, source in built.items():
        (dest / "build" / relative).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, dest / "build" / relative)
    from shearer_host import ssp
    ssp.build_all(dest / "build", dest / "build")
    return dest


@pytest.fixture(scope="module")
def scheduler():
    """A LocalCluster's address, for the snippets that name a scheduler (tcp://HOST:PORT)."""
    from shearer_studies.sweep import local_cluster
    cluster = local_cluster(2)
    yield cluster.scheduler_address
    cluster.close()


def environment() -> dict:
    venv_bin = str(ROOT / ".venv" / "bin")
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and Path(p).resolve() != Path(venv_bin).resolve())
    env["MPLBACKEND"] = "Agg"
    return env


def run_snippet(snippet: Snippet, previous: list, cwd: Path, address: str | None):
    """Run one snippet (after the python blocks it continues) in cwd; returns CompletedProcess."""
    code = snippet.code
    if snippet.mark == "continues":
        code = "".join(s.code for s in previous) + code
    if address:
        code = ADDRESS.sub(address, code)
    # python -c, as typed into python: no __main__ file for dask's spawned workers to run again
    command = ["bash", "-e", "-o", "pipefail", "-c", code] if snippet.tag == "sh" else [sys.executable, "-c", code]
    return subprocess.run(command, cwd=cwd, env=environment(), capture_output=True, text=True, timeout=1200)


@pytest.fixture
def scheduler_if_named(request):
    def address(snippets_):
        return request.getfixturevalue("scheduler") if any(ADDRESS.search(s.code) for s in snippets_) else None
    return address


def _split(doc: str):
    """A doc's runnable snippets: the fast ones, and the slow ones (SLOW) in their own case."""
    runnable = [s for s in ALL[doc] if s.tag in RUN and s.mark != "not run"]
    return ([s for s in runnable if (doc, s.first_line) not in SLOW],
            [s for s in runnable if (doc, s.first_line) in SLOW])


FAST = [doc for doc in ALL if _split(doc)[0]]
SLOW_DOCS = [doc for doc in ALL if _split(doc)[1]]


def _shebang() -> str:
    return (ROOT / ".venv" / "bin" / "shearer").read_text().splitlines()[0]


def _run_all(doc, chosen, built, tmp_path, scheduler_if_named):
    shebang = _shebang()
    copy = repository_copy(tmp_path / "repo", built)
    address = scheduler_if_named(chosen)
    failed = []
    python_before = []
    for snippet in ALL[doc]:
        if snippet.tag == "python" and snippet.mark != "continues":
            python_before = []
        if snippet in chosen:
            done = run_snippet(snippet, python_before, copy, address)
            if done.returncode != 0:
                failed.append(f"{snippet.id} ({snippet.first_line}) exit {done.returncode}:\n"
                              f"{done.stdout[-2000:]}\n{done.stderr[-3000:]}")
        if snippet.tag == "python":
            python_before.append(snippet)
    assert _shebang() == shebang, "a snippet reinstalled the venv from the copy: run `make venv`"
    assert not failed, "\n\n".join(failed)


@pytest.mark.parametrize("doc", FAST)
def test_the_docs_snippets_run_as_written(doc, built, tmp_path, scheduler_if_named):
    _run_all(doc, _split(doc)[0], built, tmp_path, scheduler_if_named)


@pytest.mark.slow_snippets
@pytest.mark.parametrize("doc", SLOW_DOCS)
def test_the_docs_slow_snippets_run_as_written(doc, built, tmp_path, scheduler_if_named):
    _run_all(doc, _split(doc)[1], built, tmp_path, scheduler_if_named)
