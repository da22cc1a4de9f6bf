"""The learner run's work list: resume after the longest complete prefix of snapshots."""

from __future__ import annotations

import hashlib
import json

from conbots_cli.learners.chains import ChainWork, chain_work, iter_chains
from conbots_cli.runtime.runs import RunLayout


def fake_snapshot(layout: RunLayout, learner: int, condition: str, unit: int, digest: str = "d") -> None:
    """A snapshot card and weights file that pass the completeness check (the content is not a
    real network: the work list only reads cards and checksums)."""
    stem = layout.snapshot_stem(learner, condition, unit)
    stem.parent.mkdir(parents=True, exist_ok=True)
    weights = stem.with_name(stem.name + ".safetensors")
    weights.write_bytes(f"{learner}{condition}{unit}".encode())
    card = {
        "format": "conbots-learner", "format_version": 1, "learner": learner, "condition": condition, "unit": unit,
        "config_digest": digest, "weights": {"file": weights.name, "sha256": hashlib.sha256(weights.read_bytes()).hexdigest()},
    }
    stem.with_name(stem.name + ".json").write_text(json.dumps(card))


def test_work_list_resumes_after_the_longest_complete_prefix(tmp_path):
    layout = RunLayout(tmp_path)
    for unit in (0, 1, 2, 4):  # unit 3 is missing
        fake_snapshot(layout, 0, "connected", unit)
    for unit in range(0, 6):
        fake_snapshot(layout, 0, "alone", unit)
    fake_snapshot(layout, 1, "connected", 0, digest="another run")
    fake_snapshot(layout, 1, "alone", 0)
    (layout.snapshot_stem(1, "alone", 0).with_name("unit-00.safetensors")).write_bytes(b"damaged")
    work = chain_work(layout, 2, ("connected", "alone"), units=5, first_unit=0, digest="d")
    assert work == [
        ChainWork(0, "connected", 3, 5, 2),
        ChainWork(0, "alone", 6, 5, 5),
        ChainWork(1, "connected", 0, 5, None),
        ChainWork(1, "alone", 0, 5, None),
    ]
    assert [w.done for w in work] == [False, True, False, False]
    assert [w.pending_units for w in work] == [3, 0, 6, 6]
    without_untrained = chain_work(layout, 1, ("connected",), units=5, first_unit=1, digest="d")
    assert without_untrained == [ChainWork(0, "connected", 3, 5, 2)]


def test_chains_are_in_learner_then_condition_order():
    assert iter_chains(2, ("connected", "alone")) == [(0, "connected"), (0, "alone"), (1, "connected"), (1, "alone")]
