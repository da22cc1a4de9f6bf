"""A preset's stages before and after, in one run: ``stage_cpu.py`` on a baseline commit's code and on this checkout's.

Usage::

    nice -n 10 .venv/bin/python benchmarks/stage_compare.py --preset paper --out DIR [--baseline main]
        [--seed-from REPRODUCE_FOLDER] [--workers N]

The baseline's ``src/`` is taken from git (``git archive BASELINE src``, default ``main``) into
``DIR/baseline-src``, the candidate's the same way (``--candidate``, default ``HEAD``: committed
code, so that editing the checkout meanwhile changes nothing) into ``DIR/candidate-src``. Each runs
``benchmarks/stage_cpu.py --preset PRESET`` in its own process (``PYTHONPATH`` = its ``src``; the task
plugins are the installed ones) into ``DIR/baseline/<preset>`` and ``DIR/candidate/<preset>``, one
after the other, and the stage table of each (wall and CPU seconds, CPU = the process and its
finished workers) is printed side by side with the load average before and after.

``--seed-from FOLDER`` copies a finished reproduce folder's recordings, expert dataset and teacher
(their folders and stage stamps) into both folders first, so that both skip those stages and the
comparison is of the learners, the evaluation and the report (the stages whose code differs when
the teacher is not changed). Without it both run from an empty folder.

Then the two folders' results are compared: ``scores.parquet``, ``scores.csv``, ``references.csv``
and the paths files byte for byte; ``report.json``, ``report.md``, ``report.html`` and ``tests.txt``
byte for byte after replacing each folder's own path by ``FOLDER`` and the learner run's creation
time in the provenance by ``created TIME``; the figures' PNG bytes. ``--baseline`` should be the
commit the candidate branched from (``git merge-base main HEAD``), so that only the candidate's own
changes differ. The last
line reads ``pipeline CPU <b> s -> <c> s (<x>x); identical: scores <yes|no>, report <yes|no>, figures <yes|no>``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from git_source import source_of  # noqa: E402  (benchmarks/: the scripts' own folder is on sys.path)

REPO = Path(__file__).resolve().parents[1]
STAGES = ("recordings", "expert", "teacher", "learners", "evaluate", "report")
SEEDED = ("recordings", "expert", "teacher")
REPORT_TEXTS = ("report.json", "report.md", "report.html", "tests.txt")


def seed(folder: Path, source: Path) -> None:
    """Copy ``source``'s recordings, expert dataset and teacher (folders and stamps) into ``folder``."""
    (folder / "stages").mkdir(parents=True)
    shutil.copy2(source / "reproduce.json", folder / "reproduce.json")
    for stage in SEEDED:
        shutil.copy2(source / "stages" / f"{stage}.json", folder / "stages" / f"{stage}.json")
    for name in ("recordings", "expert", "teacher"):
        shutil.copytree(source / name, folder / name)


def run_side(src: Path, preset: str, folder: Path, workers: int | None) -> tuple[dict[str, tuple[float, float]], str]:
    """``stage_cpu.py`` with ``src`` first on the path; per stage (wall, CPU) and its output."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(src), *filter(None, [os.environ.get("PYTHONPATH")])]))
    command = [sys.executable, str(REPO / "benchmarks" / "stage_cpu.py"), "--preset", preset, "--out", str(folder)]
    if workers is not None:
        command += ["--workers", str(workers)]
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{folder}: stage_cpu.py failed ({done.returncode}):\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}")
    stages: dict[str, tuple[float, float]] = {}
    for line in done.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] in (*STAGES, "all"):
            try:
                stages[parts[0]] = (float(parts[1]), float(parts[2]))
            except ValueError:
                continue
    return stages, done.stdout


CREATED = re.compile(rb"created \d{4}-\d\d-\d\dT\d\d:\d\d:\d\d[+-]\d\d:\d\d")
"""The learner run's creation time in the report's provenance ("run format: ..., created <time>"):
the two folders' learners were trained at different times."""


def digest(path: Path, folder: Path | None = None) -> str:
    """SHA-256 of a file's bytes (with ``folder``: after replacing that folder's path by ``FOLDER``
    and the run's creation time by ``created TIME``)."""
    data = path.read_bytes()
    if folder is not None:
        data = CREATED.sub(b"created TIME", data.replace(str(folder).encode(), b"FOLDER"))
    return hashlib.sha256(data).hexdigest()


def compare(a: Path, b: Path) -> dict[str, list[str]]:
    """The files that differ (or are missing on one side), by group: scores, report, figures."""
    groups: dict[str, list[Path]] = {
        "scores": [Path("run/scores.parquet"), Path("run/scores.csv"), Path("run/references.csv"),
                   *sorted(p.relative_to(a) for p in (a / "run" / "paths").glob("*.npz"))],
        "report": [Path("report") / name for name in REPORT_TEXTS],
        "figures": sorted(p.relative_to(a) for p in (a / "report" / "figures").glob("*.png")),
    }
    differing: dict[str, list[str]] = {}
    for group, files in groups.items():
        differing[group] = []
        names = set(files) | ({p.relative_to(b) for p in (b / "report" / "figures").glob("*.png")} if group == "figures" else set())
        for name in sorted(names):
            if not (a / name).is_file() or not (b / name).is_file():
                differing[group].append(f"{name} (missing on one side)")
                continue
            texts = group == "report"
            if digest(a / name, a if texts else None) != digest(b / name, b if texts else None):
                differing[group].append(str(name))
    return differing


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", required=True, choices=("quick", "paper"))
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--baseline", default="main", help="git revision of the baseline's src/")
    parser.add_argument("--candidate", default="HEAD", help="git revision of the candidate's src/ (committed code only)")
    parser.add_argument("--seed-from", type=Path, default=None, help="reproduce folder whose first three stages both reuse")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    sides = {"baseline": source_of(args.baseline, out / "baseline-src"),
             "candidate": source_of(args.candidate, out / "candidate-src")}
    measured: dict[str, dict[str, tuple[float, float]]] = {}
    folders: dict[str, Path] = {}
    for side, src in sides.items():
        folder = out / side / args.preset
        if folder.exists():
            shutil.rmtree(folder)
        if args.seed_from is not None:
            seed(folder, args.seed_from.resolve())
        before = os.getloadavg()
        measured[side], _ = run_side(src, args.preset, folder, args.workers)
        after = os.getloadavg()
        folders[side] = folder
        print(f"{side}: {src} -> {folder}; load average before {before[0]:.2f} {before[1]:.2f}, after {after[0]:.2f} {after[1]:.2f}",
              flush=True)
    revision = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.candidate], capture_output=True, text=True).stdout.strip()
    base_revision = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.baseline], capture_output=True, text=True).stdout.strip()
    print(f"\npreset {args.preset}: baseline {args.baseline} ({base_revision}) vs candidate {revision}"
          + (f", first three stages reused from {args.seed_from}" if args.seed_from else ", from empty folders"))
    print(f"{'stage':<12} {'base wall':>10} {'base CPU':>9} {'new wall':>9} {'new CPU':>8} {'CPU ratio':>9}")
    for stage in (*STAGES, "all"):
        (bw, bc), (cw, cc) = measured["baseline"].get(stage, (0.0, 0.0)), measured["candidate"].get(stage, (0.0, 0.0))
        ratio = f"{bc / cc:.2f}x" if cc > 0.05 else "—"
        print(f"{stage:<12} {bw:10.1f} {bc:9.1f} {cw:9.1f} {cc:8.1f} {ratio:>9}")
    differing = compare(folders["baseline"], folders["candidate"])
    for group, names in differing.items():
        for name in names:
            print(f"differs ({group}): {name}")
    (_, base_cpu), (_, new_cpu) = measured["baseline"]["all"], measured["candidate"]["all"]
    same = {group: "no" if names else "yes" for group, names in differing.items()}
    print(f"pipeline CPU {base_cpu:.1f} s -> {new_cpu:.1f} s ({base_cpu / new_cpu:.2f}x); identical: scores {same['scores']}, "
          f"report {same['report']}, figures {same['figures']}")
    return 0 if all(v == "yes" for v in same.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
