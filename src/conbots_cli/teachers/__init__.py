"""Teachers: trained teacher policies, their files, the teacher-algorithm registry and quality.

Public API (import from here):

* :class:`MlpTeacher` (:mod:`conbots_cli.teachers.policies`);
* files and specs: :func:`resolve_teacher`, :func:`teacher_checksum`, :func:`load_teacher`,
  :func:`save_teacher`, :func:`teacher_files` (:mod:`conbots_cli.teachers.files`) and
  :func:`load_archive_teacher` (:mod:`conbots_cli.teachers.archive`, the published zips);
* the board's teacher protocol, re-exported for convenience: :class:`BatchTeacher`,
  :class:`OracleTeacher`, :func:`as_batch_teacher` (:mod:`conbots_cli.board.teacher_interface`).
"""

from conbots_cli.board.teacher_interface import BatchTeacher, CallableTeacher, OracleTeacher, as_batch_teacher
from conbots_cli.teachers.archive import load_archive_teacher, modality_from_name
from conbots_cli.teachers.files import load_teacher, resolve_teacher, save_teacher, teacher_checksum, teacher_files
from conbots_cli.teachers.policies import MlpTeacher

__all__ = [
    "BatchTeacher",
    "CallableTeacher",
    "MlpTeacher",
    "OracleTeacher",
    "as_batch_teacher",
    "load_archive_teacher",
    "load_teacher",
    "modality_from_name",
    "resolve_teacher",
    "save_teacher",
    "teacher_checksum",
    "teacher_files",
]
