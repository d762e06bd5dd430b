"""Provenance: the files a scenario read and the versions a run ran under.

A scenario's **inputs** are the files it points at — today the product data
files of ``[product]`` (BOM, variants, process plan, machine files) — not the
scenario file itself (its hash is ``scenario_sha256``). Each input is an
:class:`Input`: its path relative to the scenario's folder (``/`` between
parts; the current folder for an in-memory scenario) and the sha256 of the very
bytes the loader parsed.

``inputs_sha256`` is the sha256 of the UTF-8 text made of one line
``path + "\\0" + sha256 + "\\n"`` per input, sorted by path; a scenario without
inputs has the sha256 of the empty text:

>>> inputs_sha256([])
'e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855'
>>> a = Input.of("bandit/bom.csv", b"part_number\\n")
>>> inputs_sha256([a]) == hashlib.sha256(f"bandit/bom.csv\\0{a.sha256}\\n".encode()).hexdigest()
True

:func:`versions` lists the versions of factory, Python and the dependencies
that shape a run's numbers; :func:`version_changes` says which differ.

>>> version_changes({"numpy": "2.1.0", "factory": "0.1.0"}, {"numpy": "2.2.0", "factory": "0.1.0"})
['numpy 2.1.0 -> 2.2.0']

This module imports nothing of ours: every room may use it.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import platform
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from ._version import __version__

__all__ = ["DEPENDENCIES", "Input", "inputs_sha256", "version_changes", "versions"]

#: The distributions whose versions results record (besides factory and Python).
DEPENDENCIES = ("simpy", "numpy", "pandas", "networkx", "pyarrow", "pydantic", "scipy", "eclipse-zenoh", "pymunk")


@dataclass(frozen=True, order=True)
class Input:
    """One file a scenario read: ``path`` relative to the scenario's folder, ``sha256`` of its bytes."""

    path: str
    sha256: str

    @classmethod
    def of(cls, path: str, data: bytes) -> Input:
        """The input ``path`` whose bytes are ``data``."""
        return cls(path, hashlib.sha256(data).hexdigest())

    def as_dict(self) -> dict[str, str]:
        """The JSON form (``{"path": ..., "sha256": ...}``)."""
        return {"path": self.path, "sha256": self.sha256}

    @classmethod
    def from_dict(cls, value: Mapping[str, Any]) -> Input:
        """The input of its JSON form."""
        return cls(str(value["path"]), str(value["sha256"]))


def inputs_sha256(inputs: Iterable[Input]) -> str:
    """sha256 over the sorted ``path\\0sha256\\n`` lines of ``inputs`` (see the module docstring)."""
    text = "".join(f"{i.path}\0{i.sha256}\n" for i in sorted(inputs))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def versions() -> dict[str, str]:
    """``{"factory": ..., "python": ..., <each of DEPENDENCIES>: ...}`` of this process."""
    out = {"factory": __version__, "python": platform.python_version()}
    for dist in DEPENDENCIES:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover
            out[dist] = "not installed"
    return out


def version_changes(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """``"name old -> new"`` for every name whose version differs (``none`` where one lacks it), in order."""
    names = list(dict.fromkeys([*old, *new]))
    return [
        f"{name} {old.get(name, 'none')} -> {new.get(name, 'none')}" for name in names if old.get(name) != new.get(name)
    ]
