r"""The framing of the zenoh bus: several messages in one zenoh put.

A batch is one put: its payload the messages' bytes separated by ``\x1e`` (the
ASCII record separator; canonical JSON escapes every control character, so a
message's bytes never hold one), its attachment the UTF-8 text ``source path,
sequence`` of each message, every field separated by ``\x1f`` (the unit
separator; never in a path or a number). See :mod:`factory.network.zenoh_bus`.
"""

from __future__ import annotations

__all__ = ["REC", "SEP", "frame", "unframe"]

#: Between the fields of an attachment (never in a path, a type or a number).
SEP = "\x1f"
#: Between the messages of a batch (never in canonical JSON, which escapes control characters).
REC = b"\x1e"


def frame(keys: list[str], payloads: list[bytes]) -> list[tuple[bytes, str]]:
    r"""The zenoh puts (payload, attachment) that carry ``payloads``: one for all of them.

    ``keys[i]`` is ``"<source path>\x1f<sequence>"`` of ``payloads[i]``. The payload of the
    put is the messages' bytes separated by ``\x1e`` (canonical JSON never holds a control
    character); its attachment, the keys separated by ``\x1f``. Bytes that hold a
    ``\x1e`` (not canonical JSON) go one message per put.

    >>> frame(["cells/R01\x1f7", "cells/R02\x1f0"], [b'{"a":1}', b'{"b":2}'])
    [(b'{"a":1}\x1e{"b":2}', 'cells/R01\x1f7\x1fcells/R02\x1f0')]
    >>> unframe(b'{"a":1}\x1e{"b":2}', b'cells/R01\x1f7\x1fcells/R02\x1f0')
    [(('cells/R01', 7), b'{"a":1}'), (('cells/R02', 0), b'{"b":2}')]
    >>> len(frame(["s\x1f0", "s\x1f1"], [b"x\x1ey", b"z"]))
    2
    """
    body = REC.join(payloads)
    if body.count(REC) == len(payloads) - 1:
        return [(body, SEP.join(keys))]
    return [(payload, key) for key, payload in zip(keys, payloads, strict=True)]


def unframe(payload: bytes, attachment: bytes) -> list[tuple[tuple[str, int], bytes]]:
    """((source path, sequence), bytes) of each message of a put made by :func:`frame`;
    ``ValueError`` if it is not one."""
    fields = attachment.decode().split(SEP)
    n = len(fields) // 2
    bodies = payload.split(REC) if n > 1 else [payload]
    if len(fields) != 2 * len(bodies):
        raise ValueError("not a batch of the zenoh bus")
    return list(zip(zip(fields[0::2], map(int, fields[1::2]), strict=True), bodies, strict=True))
