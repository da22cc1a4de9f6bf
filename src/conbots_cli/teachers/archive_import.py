"""Import of a published archive (``HH_teacher.zip`` …) into a record-import folder: its human
demonstrations (the data stage's reader, :mod:`conbots_cli.data.sax`) and its policy as a
project-format teacher. It lives in ``teachers/`` because it writes a teacher, which the data
stage below may not know.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from conbots_cli.board import physics
from conbots_cli.data.import_writer import ImportResult, import_folder, import_staging, write_import_contents
from conbots_cli.data.sax import load_archive_expert_dataset
from conbots_cli.runtime.io import sha256_file
from conbots_cli.teachers.archive import load_archive_teacher
from conbots_cli.teachers.files import save_teacher


def import_archive(
    path: str | Path,
    out: str | Path,
    *,
    modality: str | None = None,
    command: dict[str, Any] | None = None,
    with_teacher: bool = True,
) -> ImportResult:
    """Import a published archive into ``out``: its demonstrations as ``expert_<M>.npz`` (+ card),
    its policy as a teacher in the project's format under ``out/teacher/``
    (:func:`conbots_cli.teachers.files.save_teacher`; the demonstrations are read by
    :func:`conbots_cli.data.sax.load_archive_expert_dataset`), and ``manifest.json`` last.

    ``out`` is held (:meth:`RunFolder.lock`; a folder of another kind is refused before anything is
    written) and an earlier import there is replaced as a whole or not at all. Returns a
    :class:`conbots_cli.data.import_writer.ImportResult`.
    """
    with import_folder(out).lock():
        return _import_archive(Path(path), out, modality=modality, command=command, with_teacher=with_teacher)


def _import_archive(path: Path, out: str | Path, *, modality: str | None, command: dict[str, Any] | None, with_teacher: bool) -> ImportResult:
    """:func:`import_archive` once ``out`` is held."""
    dataset = load_archive_expert_dataset(path, modality)
    teacher = load_archive_teacher(path) if with_teacher else None  # read everything before writing
    source = {
        "path": str(path),
        "format": "sax",
        "sha256": sha256_file(path),
        "label": dataset.source,
        "archive_member": "data: expert_dataset[':serialized:'] (restricted unpickler)",
    }
    extra: dict[str, Any] = {}
    with import_staging(out) as staged:  # the teacher and the datasets replace an earlier import together
        if teacher is not None:
            stiffness = physics.MODALITIES[dataset.modality]
            card = {
                **teacher.card,
                "modality": dataset.modality,
                "stiffness": [stiffness.teacher, stiffness.learner],
                "expert_dataset": f"../expert_{dataset.modality}.npz",
            }
            directory = save_teacher(teacher, staged / "teacher", card)
            dataset.metadata["data_checksum"] = teacher.card.get("data_checksum")
            extra["teacher"] = {"directory": directory.name, "source": teacher.card.get("source")}
        manifest = write_import_contents(staged, {dataset.modality: dataset}, source=source, command=command or {}, extra=extra)
    return ImportResult(manifest, {dataset.modality: dataset})


__all__ = ["import_archive"]
