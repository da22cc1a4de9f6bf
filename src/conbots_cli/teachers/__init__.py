"""Teachers: trained teacher policies, their files, the teacher-algorithm registry and quality.

The package's public API, what the other stages import (everything else is imported from the
module that defines it):

* :class:`MlpTeacher` (:mod:`conbots_cli.teachers.policies`);
* files and specs: :func:`resolve_teacher`, :func:`teacher_checksum`, :func:`load_teacher`,
  :func:`save_teacher`, :func:`teacher_files` (:mod:`conbots_cli.teachers.files`) and
  :func:`load_archive_teacher` (:mod:`conbots_cli.teachers.archive`, the published zips);
* the board's teacher protocol, the one a teacher object follows: :class:`BatchTeacher`,
  :class:`OracleTeacher`, :func:`as_batch_teacher` (:mod:`conbots_cli.board.teacher_interface`).
"""

from conbots_cli.board.teacher_interface import BatchTeacher, OracleTeacher, as_batch_teacher
from conbots_cli.teachers.archive import load_archive_teacher
from conbots_cli.teachers.files import load_teacher, resolve_teacher, save_teacher, teacher_checksum, teacher_files
from conbots_cli.teachers.policies import MlpTeacher

__all__ = [
    "BatchTeacher",
    "MlpTeacher",
    "OracleTeacher",
    "as_batch_teacher",
    "load_archive_teacher",
    "load_teacher",
    "resolve_teacher",
    "save_teacher",
    "teacher_checksum",
    "teacher_files",
]
