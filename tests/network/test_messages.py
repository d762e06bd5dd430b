"""Message schemas: every type round-trips; bytes are canonical; bad payloads are refused clearly."""

from __future__ import annotations

import dataclasses
import json
import typing

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factory.network import MESSAGE_TYPES, Ack, CustomerOrder, Message, MessageError, ProgramDownload, decode
from factory.network.messages import canonical

TEXT = st.text(max_size=12)
FLOATS = st.floats(allow_nan=False, allow_infinity=False)


def _strategy(hint: object) -> st.SearchStrategy:
    origin = typing.get_origin(hint)
    if origin is tuple:
        return st.lists(_strategy(typing.get_args(hint)[0]), max_size=4).map(tuple)
    if origin is dict:
        return st.dictionaries(TEXT, _strategy(typing.get_args(hint)[1]), max_size=3)
    if origin in (typing.Union, __import__("types").UnionType):
        return st.one_of(*[st.none() if a is type(None) else _strategy(a) for a in typing.get_args(hint)])
    return {str: TEXT, int: st.integers(-(2**40), 2**40), float: FLOATS, bool: st.booleans()}[hint]  # type: ignore[index]


def messages(cls: type[Message]) -> st.SearchStrategy[Message]:
    hints = typing.get_type_hints(cls)
    return st.builds(cls, **{f.name: _strategy(hints[f.name]) for f in dataclasses.fields(cls)})


def test_the_isa95_message_types_are_registered() -> None:
    assert set(MESSAGE_TYPES) == {
        "order",
        "work-order-release",
        "dispatch",
        "program-download",
        "operation-start",
        "operation-complete",
        "status-report",
        "alarm",
        "quality-result",
        "production-performance",
        "material-request",
        "inventory-update",
        "ack",
        "program-request",
        "consumption-report",
    }
    for cls in MESSAGE_TYPES.values():
        assert cls.VERSION >= 1 and cls.__doc__


@pytest.mark.parametrize("mtype", sorted(MESSAGE_TYPES))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_round_trip(mtype: str, data: st.DataObject) -> None:
    msg = data.draw(messages(MESSAGE_TYPES[mtype]))
    raw = msg.encode()
    back = decode(raw)
    assert back == msg and type(back) is type(msg)
    assert back.encode() == raw  # canonical: the same bytes again
    doc = json.loads(raw)
    assert doc["type"] == mtype and doc["v"] == MESSAGE_TYPES[mtype].VERSION


def test_bytes_do_not_depend_on_field_or_dict_order() -> None:
    a = decode(b'{"v":1,"type":"status-report","body":{"t_s":1.5,"state":"up","source":"x","counts":{"b":2,"a":1}}}')
    b = decode(b'{"body":{"counts":{"a":1,"b":2},"source":"x","state":"up","t_s":1.5},"type":"status-report","v":1}')
    assert a.encode() == b.encode()
    assert (
        a.encode()
        == b'{"body":{"counts":{"a":1,"b":2},"since_s":null,"source":"x","state":"up","t_s":1.5},"type":"status-report","v":1}'
    )


def test_floats_are_exact() -> None:
    m = CustomerOrder(order_id="o", variant="v", options=(), placed_s=0.1 + 0.2, due_s=1 / 3)
    assert decode(m.encode()).placed_s == 0.1 + 0.2


def test_program_image_counts_on_the_wire() -> None:
    p = ProgramDownload(device="cells/R01", program_id="R01-v3", version=3, size_bytes=20_000, checksum="ab")
    assert p.payload_size() == 20_000


@pytest.mark.parametrize(
    ("raw", "fragment"),
    [
        (b"not json", "invalid JSON"),
        (b"[1, 2]", 'expected an object with "type"'),
        (b'{"type":"order","v":1}', 'expected an object with "type", "v" and "body"'),
        (b'{"type":"shipment","v":1,"body":{}}', "unknown message type 'shipment'"),
        (b'{"type":"ack","v":2,"body":{"of_source":"a","of_id":1}}', "unsupported schema version 2"),
        (b'{"type":"ack","v":true,"body":{"of_source":"a","of_id":1}}', "unsupported schema version True"),
        (b'{"type":"ack","v":1,"body":[]}', "body must be an object"),
        (b'{"type":"ack","v":1,"body":{"of_source":"a"}}', "missing field 'of_id'"),
        (b'{"type":"ack","v":1,"body":{"of_source":"a","of_id":1,"x":0}}', "unknown field 'x'"),
        (b'{"type":"ack","v":1,"body":{"of_source":"a","of_id":"1"}}', "ack.of_id: expected an integer"),
        (b'{"type":"ack","v":1,"body":{"of_source":"a","of_id":true}}', "ack.of_id: expected an integer"),
        (b'{"type":"ack","v":1,"body":{"of_source":5,"of_id":1}}', "ack.of_source: expected a string"),
        (
            b'{"type":"order","v":1,"body":{"order_id":"o","variant":"v","options":"x","placed_s":0,"due_s":1}}',
            "order.options: expected a list",
        ),
        (
            b'{"type":"order","v":1,"body":{"order_id":"o","variant":"v","options":[],"placed_s":NaN,"due_s":1}}',
            "order.placed_s: expected a finite number",
        ),
        (
            b'{"type":"quality-result","v":1,"body":{"work_order_id":"w","station":"s","test":"t","passed":1,"t_s":0}}',
            "quality-result.passed: expected true or false",
        ),
        (b"\xff\xfe", "invalid JSON"),
    ],
)
def test_bad_payloads_are_refused_with_a_reason(raw: bytes, fragment: str) -> None:
    with pytest.raises(MessageError, match=None) as err:
        decode(raw)
    assert fragment in str(err.value)


def test_non_finite_values_cannot_be_sent() -> None:
    with pytest.raises(MessageError, match="cannot encode"):
        CustomerOrder(order_id="o", variant="v", options=(), placed_s=float("nan"), due_s=1.0).encode()


def test_a_message_is_encoded_once_and_decoded_copies_do_not_share_mutable_fields() -> None:
    from factory.network import StatusReport
    from factory.network.messages import shareable

    order = CustomerOrder(order_id="o1", variant="v", options=("a",), placed_s=1.0, due_s=2.0)
    assert order.encode() is order.encode()  # worked out once
    assert shareable(CustomerOrder) and not shareable(StatusReport)
    report = StatusReport(source="cim/a", state="up", t_s=1.0, counts={"units": 1})
    raw = report.encode()
    report.counts["units"] = 2  # a dict can change in place: encoded again, never stale
    assert report.encode() != raw
    a, b = decode(raw), decode(raw)
    assert a == b and a.counts is not b.counts  # type: ignore[attr-defined]
    # defaults are filled in for fields the payload leaves out, fresh for each message
    bare = decode(b'{"body":{"source":"cim/a","state":"up","t_s":1.0},"type":"status-report","v":1}')
    assert (
        bare.counts == {}
        and bare.counts
        is not decode(  # type: ignore[attr-defined]
            b'{"body":{"source":"cim/a","state":"up","t_s":1.0},"type":"status-report","v":1}'
        ).counts
    )  # type: ignore[attr-defined]


def _general(msg: Message) -> bytes:
    """The general canonical encoder (the second implementation of the compiled ones)."""
    doc = {"type": msg.TYPE, "v": msg.VERSION, "body": msg.body()}
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False).encode()


@pytest.mark.parametrize("mtype", sorted(MESSAGE_TYPES))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_the_compiled_encoder_writes_the_general_bytes(mtype: str, data: st.DataObject) -> None:
    msg = data.draw(messages(MESSAGE_TYPES[mtype]))
    assert msg.encode() == _general(msg)
    if canonical(msg):  # it stands for its decoding: equal, values of the same types
        back = decode(msg.encode())
        assert back == msg and all(type(getattr(back, f)) is type(getattr(msg, f)) for f in _names(msg))


def _names(msg: Message) -> list[str]:
    return [f.name for f in dataclasses.fields(msg)]


class _Text(str):
    pass


@pytest.mark.parametrize(
    "msg",
    [
        CustomerOrder(order_id="o", variant="v", options=(), placed_s=0, due_s=1.0),  # int in a float field
        CustomerOrder(order_id="o", variant="v", options=["a"], placed_s=0.0, due_s=1.0),  # type: ignore[arg-type]
        CustomerOrder(order_id=_Text("o"), variant="v", options=(), placed_s=0.0, due_s=1.0),
        CustomerOrder(order_id="o", variant="v", options=(_Text("a"),), placed_s=0.0, due_s=1.0),
        Ack(of_source="x", of_id=True),  # a bool in an int field
    ],
)
def test_values_not_of_their_declared_type_are_written_as_before_and_not_canonical(msg: Message) -> None:
    assert msg.encode() == _general(msg)
    assert not canonical(msg)


def test_a_canonical_message_is_handed_over_itself_on_the_local_bus() -> None:
    from factory.network import LocalBus
    from factory.sim import Simulation

    sim = Simulation()
    bus = LocalBus(sim)
    got: list[Message] = []
    bus.attach("a", lambda d: None)
    bus.attach("b", lambda d: got.append(d.message))
    exact = CustomerOrder(order_id="o", variant="v", options=("x",), placed_s=0.5, due_s=1.0)
    loose = CustomerOrder(order_id="o", variant="v", options=("x",), placed_s=0, due_s=1.0)
    bus.send("a", "b", exact)
    bus.send("a", "b", loose)
    sim.run(1.0)
    assert got[0] is exact
    assert got[1] == loose and got[1] is not loose and type(got[1].placed_s) is float  # decoded
