"""Named streams: independent of creation order, keyed by sha256 of the name."""

from __future__ import annotations

import hashlib
import struct

import numpy as np
import pytest

from factory.sim.streams import Streams, stream_entropy


def test_same_name_same_numbers_across_registries() -> None:
    a = Streams(11).get("cells/m1/process").random(5)
    b = Streams(11).get("cells/m1/process").random(5)
    assert (a == b).all()


def test_creation_order_does_not_matter() -> None:
    s1 = Streams(3)
    s1.get("cells/new-station/process").random(100)  # an extra station drawn first
    x1 = s1.get("cells/m1/process").random(10)
    x2 = Streams(3).get("cells/m1/process").random(10)
    assert (x1 == x2).all()


def test_different_names_and_seeds_differ() -> None:
    s = Streams(3)
    assert not (s.get("a").random(5) == s.get("b").random(5)).any()
    assert not (Streams(1).get("a").random(5) == Streams(2).get("a").random(5)).any()


def test_entropy_is_seed_plus_sha256_words() -> None:
    digest = hashlib.sha256(b"cells/R07/failures").digest()
    assert stream_entropy(5, "cells/R07/failures") == [5, *struct.unpack("<8I", digest)]
    expected = np.random.Generator(np.random.PCG64(np.random.SeedSequence([5, *struct.unpack("<8I", digest)])))
    assert Streams(5).get("cells/R07/failures").random() == expected.random()


def test_same_object_for_the_same_name() -> None:
    s = Streams(0)
    assert s.get("x") is s.get("x")
    assert "x" in s and s.names() == ["x"]


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True])
def test_bad_seed_refused(bad: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        Streams(bad)  # type: ignore[arg-type]
