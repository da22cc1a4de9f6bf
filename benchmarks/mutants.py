"""Mutation testing over a curated list: does the suite catch wrong answers? (Not run in CI.)

Applies each mutant of ``benchmarks/mutants.toml`` (an exact text replacement in one source file)
to a scratch copy of the repository, runs that mutant's own test subset there with the project's
venv (``PYTHONPATH`` = the copy's ``src`` and plugin sources, checked to win over the installed
packages), restores the file, and prints one line per mutant, then ``mutants killed: K/N`` as the
last line. A mutant is *killed* when its tests fail (or time out); a mutant whose text is not found
exactly once, or whose file no longer compiles, is reported ``invalid`` and counted as not killed,
so a stale list shows up instead of inflating the score. The unmutated copy is run first on the
union of the subsets; if it fails, nothing is scored.

Why a hand-rolled applier over a declared list and not mutmut or cosmic-ray:

* the point is a *curated* list of wrong answers a user would rely on (the springs' sign, the
  noise as a variance, H3's "lower is better", a stale evaluation), each paired with the tests
  meant to catch it; mutmut and cosmic-ray generate every operator mutant of a module
  (thousands over physics, scoring, stats, evaluation and the report), most of them equivalent
  or irrelevant, which takes hours on this project's 2 shared cores and buries the few that
  matter;
* mutmut 3 runs the code through trampolines inserted into every function, which numba-compiled
  kernels (the Fréchet distance) cannot take, and it needs its own copy layout and a whole-suite
  baseline; cosmic-ray needs a session database and a per-mutant test command anyway;
* a replacement list is reviewable in a diff, and a mutant that no longer applies after a
  refactor is reported (``invalid``) rather than silently skipped.

The scratch copy is ``git archive HEAD`` (the committed tree; ``--worktree`` copies the working
files instead, to try uncommitted tests); the repository itself is never modified.

Usage::

    nice -n 15 .venv/bin/python benchmarks/mutants.py            # every mutant
    .venv/bin/python benchmarks/mutants.py --only spring-sign-on-learner --keep /tmp/mut16
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LIST = REPO / "benchmarks" / "mutants.toml"
PYTHONPATH_DIRS = ("src", "plugins/fc/src", "plugins/wesl/src")
COPIED = ("src", "plugins", "tests", "pyproject.toml", "docs", "examples")


@dataclass(frozen=True)
class Mutant:
    """One text replacement in ``file`` (repository-relative) and the pytest arguments that should
    catch it."""

    id: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]
    why: str


def load_mutants(path: Path) -> list[Mutant]:
    """The mutants of the TOML list; ``tests`` may name a ``[defaults]`` subset."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    subsets = data.get("defaults", {})
    mutants = []
    for entry in data["mutant"]:
        tests = entry["tests"]
        tests = subsets[tests] if isinstance(tests, str) else tests
        mutants.append(Mutant(entry["id"], entry["file"], entry["old"], entry["new"], tuple(tests), entry.get("why", "")))
    ids = [m.id for m in mutants]
    if len(set(ids)) != len(ids):
        raise SystemExit(f"{path}: duplicate mutant ids")
    return mutants


def make_copy(destination: Path, worktree: bool) -> None:
    """The repository's committed tree (or, with ``worktree``, its working files) in ``destination``."""
    destination.mkdir(parents=True, exist_ok=True)
    if worktree:
        ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", ".pytest_cache")
        for name in COPIED:
            source = REPO / name
            if source.is_dir():
                shutil.copytree(source, destination / name, ignore=ignore, dirs_exist_ok=True)
            elif source.is_file():
                shutil.copy2(source, destination / name)
        return
    archive = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", "HEAD", *COPIED],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(destination, filter="data")


def environment(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(str(copy / d) for d in PYTHONPATH_DIRS)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    return env


def check_imports(copy: Path, env: dict[str, str]) -> None:
    """Fail unless ``conbots_cli`` and the plugins import from the copy."""
    code = "import conbots_cli, conbots_fc, conbots_wesl; print(conbots_cli.__file__, conbots_fc.__file__, conbots_wesl.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=copy, env=env, capture_output=True, text=True, check=True).stdout
    for path in out.split():
        if not Path(path).resolve().is_relative_to(copy.resolve()):
            raise SystemExit(f"imports {path} instead of the copy in {copy}: check PYTHONPATH / the editable installs")


def run_tests(copy: Path, env: dict[str, str], tests: tuple[str, ...], timeout: float) -> tuple[str, float]:
    """``("pass" | "fail" | "timeout", seconds)`` of pytest on ``tests`` in the copy."""
    start = time.perf_counter()
    command = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m", "not slow", *tests]
    try:
        result = subprocess.run(command, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - start
    return ("pass" if result.returncode == 0 else "fail"), time.perf_counter() - start


def apply(copy: Path, mutant: Mutant) -> str | None:
    """Write the mutant into the copy; returns the original text, or ``None`` if it does not apply."""
    path = copy / mutant.file
    if not path.is_file():
        return None
    original = path.read_text(encoding="utf-8")
    if original.count(mutant.old) != 1:
        return None
    mutated = original.replace(mutant.old, mutant.new)
    try:
        compile(mutated, str(path), "exec")
    except SyntaxError:
        return None
    path.write_text(mutated, encoding="utf-8")
    return original


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", type=Path, default=LIST, help="the mutant list (TOML)")
    parser.add_argument("--only", action="append", default=[], help="run only this mutant id (repeatable)")
    parser.add_argument("--worktree", action="store_true", help="copy the working files instead of HEAD")
    parser.add_argument("--keep", type=Path, help="use (and keep) this scratch folder instead of a temporary one")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per test run (a timeout counts as killed)")
    args = parser.parse_args(argv)

    mutants = load_mutants(args.list)
    if args.only:
        unknown = set(args.only) - {m.id for m in mutants}
        if unknown:
            raise SystemExit(f"unknown mutant id(s): {', '.join(sorted(unknown))}")
        mutants = [m for m in mutants if m.id in args.only]
    scratch = args.keep or Path(tempfile.mkdtemp(prefix="conbots-mutants-"))
    if args.keep and scratch.exists():
        shutil.rmtree(scratch)
    started = time.perf_counter()
    try:
        make_copy(scratch, args.worktree)
        env = environment(scratch)
        check_imports(scratch, env)
        union = tuple(dict.fromkeys(t for m in mutants for t in m.tests if t.startswith("tests/")))
        status, seconds = run_tests(scratch, env, union, args.timeout * 2)
        print(f"baseline  {status:8s} {seconds:6.1f} s  {len(union)} test files unmutated", flush=True)
        if status != "pass":
            print("mutants killed: 0/0 (the unmutated tests fail: nothing scored)")
            return 1
        killed = 0
        for mutant in mutants:
            original = apply(scratch, mutant)
            if original is None:
                print(f"invalid   {'':8s} {0.0:6.1f} s  {mutant.id}: text not found once in {mutant.file} (or does not compile)", flush=True)
                continue
            try:
                status, seconds = run_tests(scratch, env, mutant.tests, args.timeout)
            finally:
                (scratch / mutant.file).write_text(original, encoding="utf-8")
            caught = status != "pass"
            killed += caught
            print(f"{'killed' if caught else 'SURVIVED':9s} {status:8s} {seconds:6.1f} s  {mutant.id}: {mutant.why}", flush=True)
        print(f"total {time.perf_counter() - started:.0f} s")
        print(f"mutants killed: {killed}/{len(mutants)}")
        return 0
    finally:
        if not args.keep:
            shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
