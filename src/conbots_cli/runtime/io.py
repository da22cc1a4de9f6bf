"""Small file helpers shared by every stage: atomic writes (of a file, :func:`atomic_path`; of a
folder's contents, :func:`staged_folder`), checksums, config files."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from conbots_cli.errors import ConbotsError

ZIP_READ_ERRORS: tuple[type[BaseException], ...] = (
    zipfile.BadZipFile,  # not a zip, a bad CRC
    zlib.error,  # a corrupt deflate stream
    EOFError,  # truncated data
    RuntimeError,  # an encrypted member ("password required")
    NotImplementedError,  # a compression method zipfile does not know
    OSError,
    ValueError,
)
"""What reading a member of a zip (an archive, a ``.npz``) raises for a damaged or unusual file:
callers turn any of these into one line naming the file and member."""

LOCK_FILE = ".lock"
"""The lock file of a folder being written (:func:`conbots_cli.runtime.run_folder.lock_folder`)."""


@contextmanager
def atomic_path(destination: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``destination``; rename it over ``destination`` on success.

    Nothing is left half-written: on an exception the temporary file is removed and the old
    ``destination`` (if any) is untouched. A full disk is reported as a :class:`ConbotsError`.
    """
    destination = Path(destination)
    try:
        destination.parent.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(
            prefix=f".{destination.name}.", suffix=suffix + ".tmp", dir=destination.parent
        )
    except OSError as exc:  # a folder the user cannot write, a full disk, a file in the way
        raise ConbotsError(f"{destination}: could not write ({exc.strerror or exc})") from None
    os.close(handle)
    temporary = Path(name)
    # mkstemp creates the file 0600; give the result the permissions an ordinary open() would.
    os.chmod(temporary, 0o666 & ~current_umask())
    try:
        yield temporary
        os.replace(temporary, destination)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise ConbotsError(f"{destination}: could not write ({exc.strerror or exc})") from exc
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def current_umask() -> int:
    """The process's umask (read by setting it and restoring it at once)."""
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _is_owned_default(name: str) -> bool:
    return True


@contextmanager
def staged_folder(
    root: str | os.PathLike[str], owned: Callable[[str], bool] = _is_owned_default, lock_file: str = LOCK_FILE
) -> Iterator[Path]:
    """Yield an empty sibling folder to build ``root``'s new contents in; swap it in on success.

    ``root``'s contents are then replaced as a whole or not at all: the new folder is built beside
    it (``.<name>.new-…``), the entries of ``root`` that ``owned(name)`` rejects (a user's notes)
    are moved into it, and two renames swap the folders; the old one is kept until the swap
    succeeded and removed only then. A held lock file is hard-linked into the new folder first, so
    the lock is never off. On any failure (a full disk, an exception, Ctrl-C) the sibling is
    removed and ``root`` is left exactly as it was; an ``OSError`` becomes a one-line
    :class:`ConbotsError`.
    """
    root = Path(root)
    try:
        root.parent.mkdir(parents=True, exist_ok=True)
        staged = Path(tempfile.mkdtemp(prefix=f".{root.name}.new-", dir=root.parent))
        os.chmod(staged, 0o777 & ~current_umask())
    except OSError as exc:
        raise ConbotsError(f"{root}: could not create a folder beside it to build in ({exc.strerror or exc})") from None
    try:
        yield staged
        _swap_in(root, staged, owned, lock_file)
    except OSError as exc:
        shutil.rmtree(staged, ignore_errors=True)
        raise ConbotsError(f"{root}: could not write ({exc.strerror or exc}); the folder was left as it was") from None
    except ConbotsError as exc:  # e.g. a full disk met by an atomic write: name the file as the user knows it
        shutil.rmtree(staged, ignore_errors=True)
        message = str(exc).replace(str(staged), str(root))
        raise ConbotsError(f"{message}; the folder was left as it was" if root.exists() else message) from None
    except BaseException:
        shutil.rmtree(staged, ignore_errors=True)
        raise


def _swap_in(root: Path, staged: Path, owned: Callable[[str], bool], lock_file: str) -> None:
    """Replace ``root`` by ``staged`` (built), keeping ``root``'s entries that are not ``owned``."""
    if not root.exists():
        os.rename(staged, root)
        return
    moved: list[str] = []
    old: Path | None = None
    try:
        for entry in sorted(root.iterdir()):
            if entry.name == lock_file:
                os.link(entry, staged / lock_file)
            elif not owned(entry.name):
                os.rename(entry, staged / entry.name)
                moved.append(entry.name)
        old = Path(tempfile.mkdtemp(prefix=f".{root.name}.old-", dir=root.parent))
        os.rename(root, old)  # replaces the empty folder mkdtemp made
        os.rename(staged, root)
    except OSError:
        if old is not None and not root.exists() and any(old.iterdir()):
            os.rename(old, root)
        for name in moved:
            os.rename(staged / name, root / name)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)


def write_text_atomic(destination: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``destination`` through a temporary file and a rename."""
    with atomic_path(destination) as temporary:
        temporary.write_text(text, encoding="utf-8")


def write_json_atomic(destination: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON to ``destination`` atomically."""
    write_text_atomic(destination, json.dumps(data, indent=2, sort_keys=False, default=str) + "\n")


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_json_file(path: str | os.PathLike[str], label: str = "", hint: str = "") -> Any:
    """The JSON value in ``path``; one-line :class:`ConbotsError` when it is unreadable or not JSON:
    ``"<label><path>: unreadable (…)<hint>"`` / ``"…: not valid JSON (msg, line n)<hint>"`` (e.g.
    ``label="teacher card "``, ``hint="; use --force to start over"``)."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConbotsError(f"{label}{path}: unreadable ({exc}){hint}") from None
    except json.JSONDecodeError as exc:
        raise ConbotsError(f"{label}{path}: not valid JSON ({exc.msg}, line {exc.lineno}){hint}") from None


def read_config_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML, YAML or JSON config file into a dict; one-line errors name the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConbotsError(f"config file {path}: not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConbotsError(f"config file {path}: unreadable ({exc})") from None
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            import tomllib

            data = tomllib.loads(text)
        elif suffix in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text) or {}
        elif suffix == ".json":
            data = json.loads(text)
        else:
            raise ConbotsError(f"config file {path}: unknown format {suffix!r}, expected .toml, .yaml, .yml or .json")
    except ConbotsError:
        raise
    except Exception as exc:  # parser errors of three libraries, all reported the same way
        first_line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConbotsError(f"config file {path}: not valid {suffix[1:].upper()} ({first_line})") from None
    if not isinstance(data, dict):
        raise ConbotsError(f"config file {path}: expected a table of settings at the top level")
    return data
