"""The import of a recording into an expert-dataset folder: ``expert_<M>.npz`` (+ card) per
modality and ``manifest.json`` last."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any


from conbots_cli import __version__
from conbots_cli.board import physics
from conbots_cli.errors import ConbotsError
from conbots_cli.data.expert import ExpertDataset, save_expert_dataset
from conbots_cli.runtime.io import sha256_file, write_json_atomic

from conbots_cli.data.board_mapping import DEFAULT_STEPS, Calibration, build_expert_datasets
from conbots_cli.data.recording_format import OPTIONAL_COLUMNS, read_recording
from conbots_cli.data.trials import MIN_SAMPLES, split_trials
from conbots_cli.runtime.versions import package_versions


def dataset_file_name(modality: str) -> str:
    """``expert_<MODALITY>.npz``: the file of one modality's expert dataset in an import folder."""
    return f"expert_{modality}.npz"


def write_import(
    out: str | Path,
    datasets: Mapping[str, ExpertDataset],
    *,
    source: Mapping[str, Any],
    command: Mapping[str, Any],
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write the expert datasets (``expert_<M>.npz`` + card each) and then ``manifest.json``.

    The manifest is written last, so a folder with a manifest is complete. Expert files listed by
    an older manifest in the same folder but not produced now are removed. Returns the manifest.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConbotsError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / "manifest.json"
    stale: set[str] = set()
    if manifest_path.is_file():
        try:
            old = json.loads(manifest_path.read_text(encoding="utf-8"))
            stale = {str(entry.get("file")) for entry in old.get("datasets", {}).values() if isinstance(entry, dict)}
        except (OSError, ValueError, AttributeError):
            stale = set()
    entries: dict[str, Any] = {}
    for modality, dataset in datasets.items():
        file_name = dataset_file_name(modality)
        card = save_expert_dataset(dataset, out / file_name)
        entries[modality] = {
            "file": file_name,
            "card": card.name,
            "sha256": sha256_file(out / file_name),
            "trajectories": dataset.n_trajectories,
            "transitions": dataset.n_transitions,
            "synthetic": dataset.synthetic,
            "summary": dataset.summary(),
        }
    for name in stale - {entry["file"] for entry in entries.values()}:
        if name.startswith("expert_") and name.endswith(".npz") and "/" not in name:
            (out / name).unlink(missing_ok=True)
            (out / name).with_suffix(".json").unlink(missing_ok=True)
    manifest: dict[str, Any] = {
        "kind": "conbots.record-import",
        "format_version": 1,
        "conbots_version": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": dict(command),
        "source": dict(source),
        "synthetic": any(d.synthetic for d in datasets.values()),
        "trajectories_per_modality": {m: d.n_trajectories for m, d in datasets.items()},
        "transitions": sum(d.n_transitions for d in datasets.values()),
        "datasets": entries,
        **(dict(extra) if extra else {}),
        "package_versions": package_versions(),
    }
    write_json_atomic(manifest_path, manifest)
    return manifest


@dataclass
class ImportResult:
    """What :func:`import_recording` produced."""

    manifest: dict[str, Any]
    datasets: dict[str, ExpertDataset] = field(default_factory=dict)


def import_recording(
    path: str | Path,
    out: str | Path,
    *,
    calibration: Calibration | None = None,
    steps: int = DEFAULT_STEPS,
    decimals: int = physics.DECIMALS,
    drop_still: bool = False,
    fmt: str | None = None,
    min_samples: int = MIN_SAMPLES,
    command: Mapping[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ImportResult:
    """Validate, resample and map a CSV/Parquet recording; write one expert dataset per modality
    and a manifest into ``out``.

    Kept in one piece (≈ 60 lines): most of it is the manifest's provenance, written out field by field.
    """
    if not 0 <= decimals <= 6:
        raise ConbotsError(f"--decimals {decimals}: expected 0..6")
    if min_samples < 2:
        raise ConbotsError(f"--min-samples {min_samples}: expected at least 2")
    calibration = calibration or Calibration.identity()
    table = read_recording(path, fmt)
    trials = split_trials(table, min_samples)
    synthetic = any(trial.synthetic for trial in trials)
    source_label = "simulated" if synthetic else f"recording {Path(path).name}"
    datasets = build_expert_datasets(
        trials,
        calibration,
        steps=steps,
        decimals=decimals,
        drop_still=drop_still,
        source=source_label,
        progress=progress,
    )
    if not datasets:
        raise ConbotsError(f"recording {path}: no transitions left (the teacher never moves)")
    subjects = {t.teacher_subject for t in trials} | {t.learner_subject for t in trials}
    source = {
        "path": str(path),
        "format": table.format,
        "sha256": sha256_file(path),
        "label": source_label,
        "rows": table.n_rows,
        "sessions": len({t.session for t in trials}),
        "trials": len(trials),
        "subjects": len(subjects),
        "optional_columns": [name for name in OPTIONAL_COLUMNS if name in table.columns],
    }
    extra = {
        "calibration": calibration.to_dict(),
        "resampling": {
            "steps": steps,
            "samples_per_trajectory": steps + 1,
            "method": "linear interpolation in time (numpy.interp) on a uniform grid from the first to the last sample",
            "min_samples": min_samples,
            "drop_still": drop_still,
        },
        "board": {
            "agent_range": [physics.AGENT_LOW, physics.AGENT_HIGH],
            "target_range": [physics.TARGET_LOW, physics.TARGET_HIGH],
            "decimals": decimals,
        },
    }
    manifest = write_import(out, datasets, source=source, command=command or {}, extra=extra)
    return ImportResult(manifest, datasets)


__all__ = [
    "dataset_file_name",
    "import_recording",
    "ImportResult",
    "write_import",
]
