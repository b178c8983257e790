"""Command-line values checked before any computation, with one line naming the option and the value typed:
numbers (:func:`number`: finite, within range) and output paths (:func:`output_file`, :func:`output_dir`;
a one-line error instead of a traceback after minutes of work). What these cheap checks cannot see (a full
disk, /proc) is an ``OSError`` with a file name, which :func:`wingtunnel.cli.main.main` turns into one line
as well."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from wingtunnel.errors import ConfigError

__all__ = ["number", "output_dir", "output_file"]


def number(option: str, value: Any, kind: type = float, *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None) -> Any:
    """``value`` of the numeric option ``option`` (``None``: not given, returned as is), refused unless finite
    and within ``bounds`` (``gt``, ``ge``, ``lt``, ``le``): ``--jobs: expected an integer >= 0, got -1``."""
    from wingtunnel.config.schema import Field, validate

    if value is None:
        return None
    return validate({option: value}, (Field(option, kind, gt=gt, ge=ge, lt=lt, le=le),))[option]


def _writable_dir(d: Path, option: str, text: str) -> None:
    if not d.exists():
        raise ConfigError(f"{option}: cannot write {text}: directory {d} does not exist")
    if not d.is_dir():
        raise ConfigError(f"{option}: cannot write {text}: {d} is not a directory")
    if not os.access(d, os.W_OK | os.X_OK):
        raise ConfigError(f"{option}: cannot write {text}: directory {d} is not writable")


def output_file(text: str, option: str) -> Path:
    """The file ``text`` given with ``option``, once its directory exists and is writable."""
    p = Path(text)
    if p.is_dir():
        raise ConfigError(f"{option}: cannot write {text}: it is a directory")
    _writable_dir(p.parent, option, text)
    return p


def output_dir(text: str, option: str) -> Path:
    """The directory ``text`` given with ``option``: an existing directory, or one that can be made (its
    nearest existing ancestor is a writable directory)."""
    p = Path(text)
    if p.exists():
        if not p.is_dir():
            raise ConfigError(f"{option}: cannot write {text}: it exists and is not a directory")
        return p
    ancestor = p.absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    _writable_dir(ancestor, option, text)
    return p
