"""Small file helpers shared by every stage: atomic writes, checksums, config files."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from conbots_cli.errors import ConbotsError


@contextmanager
def atomic_path(destination: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``destination``; rename it over ``destination`` on success.

    Nothing is left half-written: on an exception the temporary file is removed and the old
    ``destination`` (if any) is untouched. A full disk is reported as a :class:`ConbotsError`.
    """
    destination = Path(destination)
    destination.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(
        prefix=f".{destination.name}.", suffix=suffix + ".tmp", dir=destination.parent
    )
    os.close(handle)
    temporary = Path(name)
    # mkstemp creates the file 0600; give the result the permissions an ordinary open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)
    try:
        yield temporary
        os.replace(temporary, destination)
    except OSError as exc:
        temporary.unlink(missing_ok=True)
        raise ConbotsError(f"{destination}: could not write ({exc.strerror or exc})") from exc
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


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
