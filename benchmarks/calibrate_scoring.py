"""Calibration table of the scoring rules: how reference paths score on FC and on letter shapes.

For every episode set (FC: 50 episodes from ``fc_cursor.fc_episode`` at 50 distinct, seeded real
offsets; letters: ``conbots_wesl.letters()`` when the WESL plugin is installed or its source is in the
repository's ``plugins/wesl/src``, otherwise a few synthetic letter-sized curves, and the table
says so) and every reference path below, the script
computes the raw discrete Fréchet distance d_F (board units), d_F / R and the similarity under both
rules (``score_absolute``: FC, no alignment; ``score_shape``: WESL, bounded scale and rotation),
and prints mean ± sd over the episodes as a Markdown table.

Reference paths (the pair starts at (30, 30); episode row t is the target shown at step t + 1; a
path is the learner's T positions after each step):

* motionless: the learner never leaves the centre;
* uniform random: actions U[−2, 2]², moved/clipped/rounded by ``physics.move_pair`` (not connected);
* heuristic follower: ``physics.heuristic_learner_action`` on the normal-16 noisy view from
  ``physics.noisy_target``, moved by ``physics.move_pair`` (not connected);
* perfect follower with a lag of k steps: path[t] = target[max(t − k, 0)], k = 5, 10;
* exact copy of the target;
* (letters, to show what shape calibration forgives) a ×0.7 copy turned by 20°, and a tiny
  scribble (a random walk of ±0.05 units per step from the centre).

Run: ``.venv/bin/python benchmarks/calibrate_scoring.py [--seed 0] [--episodes 50]``.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
from collections.abc import Callable
from datetime import date
from pathlib import Path

import numpy as np

from conbots_cli.board import physics
from conbots_cli.tasks import fc_cursor
from conbots_cli.tasks import scoring

PathMaker = Callable[[np.ndarray, np.random.Generator], np.ndarray]


def fc_targets(count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """``count`` FC episodes (250, 2) at distinct real offsets drawn from U[0, 10)."""
    offsets = np.unique(rng.uniform(0.0, 10.0, size=count))
    assert offsets.size == count, "offsets must be distinct"
    return [fc_cursor.fc_episode(float(alpha)) for alpha in offsets]


def synthetic_letters() -> dict[str, np.ndarray]:
    """Letter-sized stand-ins (72, 2), about 12 × 16 board units around the centre: two closed
    curves (an 'o'-like ellipse, an '8'-like lemniscate) and two open ones (an 'l'-like loop with a
    tail, an 's'-like double bend)."""
    t = np.linspace(0.0, 2.0 * np.pi, 72)
    u = np.linspace(0.0, 1.0, 72)
    curves = {
        "ellipse": (30.0 + 6.0 * np.cos(t), 30.0 + 8.0 * np.sin(t)),
        "eight": (30.0 + 6.0 * np.sin(2.0 * t), 30.0 + 8.0 * np.sin(t)),
        "loop": (30.0 + 5.0 * np.sin(t) + 6.0 * u, 30.0 - 8.0 * np.cos(t) + 4.0 * u),
        "s-bend": (30.0 + 6.0 * np.sin(2.0 * np.pi * u), 22.0 + 16.0 * u),
    }
    return {name: np.stack(xy, axis=1) for name, xy in curves.items()}


def _import_wesl() -> tuple[object | None, str]:
    """``conbots_wesl`` if installed, else from the repository's ``plugins/wesl/src``, else None."""
    try:
        import conbots_wesl  # type: ignore[import-not-found]

        return conbots_wesl, "installed"
    except ImportError:
        pass
    in_tree = Path(__file__).resolve().parents[1] / "plugins" / "wesl" / "src"
    if (in_tree / "conbots_wesl").is_dir():
        sys.path.insert(0, str(in_tree))
        try:
            import conbots_wesl  # type: ignore[import-not-found]

            return conbots_wesl, "in-tree source, not installed"
        except ImportError:
            sys.path.remove(str(in_tree))
    return None, ""


def letter_targets() -> tuple[list[np.ndarray], str]:
    """The WESL letters if the plugin is available, else the synthetic stand-ins; and a label."""
    wesl, origin = _import_wesl()
    if wesl is None:
        letters = synthetic_letters()
        return list(letters.values()), f"synthetic stand-ins ({', '.join(letters)}; conbots_wesl not available)"
    letters = wesl.letters()  # type: ignore[attr-defined]
    return [np.asarray(v, dtype=np.float64) for v in letters.values()], f"WESL letters ({len(letters)}, conbots_wesl {origin})"


def motionless(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.tile(np.asarray(physics.BOARD_CENTRE), (len(target), 1))


def _walk(target: np.ndarray, act: Callable[[int, np.ndarray], np.ndarray]) -> np.ndarray:
    """Step a lone learner (not connected) from the centre with ``act(t, learner) -> (1, 2)``."""
    teacher, learner = physics.initial_positions(1)
    stiffness = physics.MODALITIES["LH"]
    path = np.empty_like(target)
    for t in range(len(target)):
        action = act(t, learner)
        teacher, learner, _ = physics.move_pair(
            teacher, learner, np.zeros((1, 2)), action, stiffness, connected=False
        )
        path[t] = learner[0]
    return path


def uniform_random(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return _walk(target, lambda t, learner: rng.uniform(-2.0, 2.0, size=(1, 2)))


def heuristic(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    def act(t: int, learner: np.ndarray) -> np.ndarray:
        seen = physics.noisy_target(target[t : t + 1], "normal", 16.0, rng)
        return physics.heuristic_learner_action(seen, learner, rng)

    return _walk(target, act)


def lagged(k: int) -> PathMaker:
    def make(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return target[np.maximum(np.arange(len(target)) - k, 0)]

    return make


def exact_copy(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return target.copy()


def shrunk_turned(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    centre = target.mean(axis=0)
    c, s = math.cos(math.radians(20.0)), math.sin(math.radians(20.0))
    return 0.7 * (target - centre) @ np.array([[c, -s], [s, c]]).T + centre


def tiny_scribble(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    steps = rng.uniform(-0.05, 0.05, size=target.shape)
    return np.asarray(physics.BOARD_CENTRE) + np.cumsum(steps, axis=0)


COMMON_PATHS: dict[str, PathMaker] = {
    "motionless at the centre": motionless,
    "uniform random actions": uniform_random,
    "heuristic follower (normal-16 noise)": heuristic,
    "perfect follower, lag 10": lagged(10),
    "perfect follower, lag 5": lagged(5),
    "exact copy": exact_copy,
}
LETTER_EXTRAS: dict[str, PathMaker] = {
    "×0.7 copy turned 20°": shrunk_turned,
    "tiny scribble (±0.05/step)": tiny_scribble,
}

RULES = {"absolute": scoring.score_absolute, "shape": scoring.score_shape}


def measure(targets: list[np.ndarray], paths: dict[str, PathMaker], seed: int) -> dict[str, dict[str, np.ndarray]]:
    """For each path maker: arrays over episodes of d, d/R and similarity under each rule."""
    results: dict[str, dict[str, np.ndarray]] = {}
    for index, (name, make) in enumerate(paths.items()):
        rng = np.random.default_rng([seed, index])
        rows: dict[str, list[float]] = {}
        for target in targets:
            path = make(target, rng)
            for rule, score_fn in RULES.items():
                score = score_fn(path, target)
                rows.setdefault(f"{rule}_d", []).append(score.distance)
                rows.setdefault(f"{rule}_ratio", []).append(score.details["distance_ratio"])
                rows.setdefault(f"{rule}_sim", []).append(score.similarity)
        results[name] = {key: np.asarray(values) for key, values in rows.items()}
    return results


def _cell(values: np.ndarray, digits: int) -> str:
    return f"{values.mean():.{digits}f} ± {values.std(ddof=1) if values.size > 1 else 0.0:.{digits}f}"


def markdown_table(results: dict[str, dict[str, np.ndarray]]) -> str:
    header = (
        "| path | d_F abs | d_F/R abs | sim abs (FC rule) | d_F shape | d_F/R shape | sim shape (WESL rule) |\n"
        "|---|---|---|---|---|---|---|"
    )
    lines = [header]
    for name, r in results.items():
        lines.append(
            f"| {name} | {_cell(r['absolute_d'], 2)} | {_cell(r['absolute_ratio'], 3)} | "
            f"{_cell(r['absolute_sim'], 3)} | {_cell(r['shape_d'], 2)} | {_cell(r['shape_ratio'], 3)} | "
            f"{_cell(r['shape_sim'], 3)} |"
        )
    return "\n".join(lines)


def compare_powers(results: dict[str, dict[str, np.ndarray]], powers=(1.0, 1.5, 2.0, 3.0)) -> str:
    """Markdown table: FC-rule similarity of each row under exp(−(x/κ)^p) for several powers p,
    each with κ fixed so a motionless path (x = :data:`scoring.MOTIONLESS_DISTANCE_RATIO`) gets
    :data:`scoring.MOTIONLESS_SIMILARITY`; and the smallest separation of adjacent rows (gap of
    the means over the pooled sd). Rows are sorted by mean d/R, worst first."""
    names = sorted(results, key=lambda n: -results[n]["absolute_ratio"].mean())
    lines = ["| p | κ | " + " | ".join(names) + " | min gap | min gap / sd |", "|---" * (len(names) + 4) + "|"]
    for power in powers:
        kappa = scoring.MOTIONLESS_DISTANCE_RATIO / math.log(1.0 / scoring.MOTIONLESS_SIMILARITY) ** (1.0 / power)
        sims = [np.exp(-((results[n]["absolute_ratio"] / kappa) ** power)) for n in names]
        gaps = [b.mean() - a.mean() for a, b in zip(sims, sims[1:])]
        pooled = [math.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2.0) for a, b in zip(sims, sims[1:])]
        effect = [g / sd for g, sd in zip(gaps, pooled) if sd > 0]
        cells = " | ".join(f"{s.mean():.3f}" for s in sims)
        lines.append(f"| {power:g} | {kappa:.3f} | {cells} | {min(gaps):.3f} | {min(effect):.2f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=50, help="FC episodes (default 50)")
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    fc = fc_targets(args.episodes, rng)
    letters, letter_label = letter_targets()
    radii_fc = np.array([scoring.target_radius(t) for t in fc])
    radii_letters = np.array([scoring.target_radius(t) for t in letters])

    print(f"# Scoring calibration — {date.today().isoformat()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}, seed {args.seed}")
    print(
        f"mapping: sim = exp(-(d/(κR))^p), κ = {scoring.SIMILARITY_KAPPA:.4f}, p = {scoring.SIMILARITY_POWER:g}; "
        f"shape rule: scale in {scoring.SHAPE_SCALE_BOUNDS}, rotation within ±"
        f"{math.degrees(scoring.SHAPE_ROTATION_BOUNDS[1]):.0f}°"
    )
    print(f"\n## FC: {len(fc)} episodes (offsets U[0, 10), seed {args.seed}); R = {_cell(radii_fc, 2)} board units\n")
    fc_results = measure(fc, COMMON_PATHS, args.seed)
    print(markdown_table(fc_results))
    print("\n### FC rule under other powers p of the mapping (κ re-fitted so motionless → "
          f"{scoring.MOTIONLESS_SIMILARITY:g})\n")
    print(compare_powers(fc_results))
    print(f"\n## Letters: {letter_label}; R = {_cell(radii_letters, 2)} board units\n")
    print(markdown_table(measure(letters, {**COMMON_PATHS, **LETTER_EXTRAS}, args.seed)))


if __name__ == "__main__":
    main()
