"""Named random streams: one independent numpy ``Generator`` per entity name.

A stream is seeded from ``numpy.random.SeedSequence`` with entropy
``(root seed, the eight 32-bit words of sha256(name))``. The seed of a stream
depends only on the root seed and on its own name, never on creation order or on
Python's ``hash()``: adding a station never changes the numbers another station
draws (common random numbers across variants).

>>> s = Streams(7)
>>> a = s.get("cells/m1/process").random()
>>> b = Streams(7).get("cells/m1/process").random()
>>> a == b
True
"""

from __future__ import annotations

import hashlib
import struct

import numpy as np

__all__ = ["Streams", "stream_entropy"]


def stream_entropy(root_seed: int, name: str) -> list[int]:
    """The ``SeedSequence`` entropy for stream ``name`` under ``root_seed``."""
    if root_seed < 0:
        raise ValueError(f"seed must be >= 0, got {root_seed}")
    digest = hashlib.sha256(name.encode("utf-8")).digest()
    return [int(root_seed), *struct.unpack("<8I", digest)]


class Streams:
    """A registry of named, independent random generators under one root seed.

    ``get(name)`` returns the same ``numpy.random.Generator`` object for the same
    name within one registry, so a component may look its stream up repeatedly.
    """

    def __init__(self, root_seed: int) -> None:
        if not isinstance(root_seed, int) or isinstance(root_seed, bool) or root_seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {root_seed!r}")
        self.root_seed = root_seed
        self._streams: dict[str, np.random.Generator] = {}

    def get(self, name: str) -> np.random.Generator:
        """The generator of stream ``name`` (created on first use)."""
        gen = self._streams.get(name)
        if gen is None:
            seq = np.random.SeedSequence(stream_entropy(self.root_seed, name))
            gen = np.random.Generator(np.random.PCG64(seq))
            self._streams[name] = gen
        return gen

    def names(self) -> list[str]:
        """Names of the streams created so far, sorted."""
        return sorted(self._streams)

    def __contains__(self, name: object) -> bool:
        return name in self._streams
