"""Typed plant messages modelled on ISA-95 / B2MML, with a stable serialisation.

Every message type is a frozen dataclass with a ``TYPE`` (its name on the wire
and in key expressions), a ``VERSION`` and an ``ACK`` flag (commands that the
receiver acknowledges and the sender retries). The serialisation is canonical
JSON — sorted keys, no spaces, floats written exactly (``repr``), UTF-8::

    {"body":{...},"type":"work-order-release","v":1}

so the same message always gives the same bytes, on every machine. Decoding is
strict: a payload from outside that is not valid JSON, names an unknown type or
version, lacks a field, has an extra one or a value of the wrong type raises a
:class:`MessageError` that says which, never anything else.

>>> m = CustomerOrder(order_id="O-1", variant="numeric-4line", options=("vibrate",), placed_s=0.0, due_s=7200.0)
>>> m.encode()[:48]
b'{"body":{"due_s":7200.0,"options":["vibrate"],"o'
>>> decode(m.encode()) == m
True
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar, Union, get_args, get_origin

__all__ = [
    "MESSAGE_TYPES",
    "Ack",
    "Alarm",
    "ConsumptionReport",
    "CustomerOrder",
    "Dispatch",
    "InventoryUpdate",
    "MaterialRequest",
    "Message",
    "MessageError",
    "OperationComplete",
    "OperationStart",
    "ProductionPerformance",
    "ProgramDownload",
    "ProgramRequest",
    "QualityResult",
    "StatusReport",
    "WorkOrderRelease",
    "canonical",
    "decode",
    "register_message",
    "shareable",
]


class MessageError(ValueError):
    """A payload that is not a valid message; the text says what is wrong."""


@dataclass(frozen=True)
class Message:
    """Base of all message types."""

    TYPE: ClassVar[str] = ""
    VERSION: ClassVar[int] = 1
    #: Whether the receiver acknowledges it (and the sender retries until it does).
    ACK: ClassVar[bool] = False

    def body(self) -> dict[str, Any]:
        """The fields as plain JSON data."""
        out: dict[str, Any] = {}
        for name, container in _LAYOUT[type(self)]:
            v = getattr(self, name)
            out[name] = list(v) if container == "tuple" else (dict(v) if container == "dict" else v)
        return out

    def encode(self) -> bytes:
        """Canonical bytes of the message.

        A message is a value: once made it does not change, so its bytes are
        worked out once (a message sent to several receivers is encoded once).
        Types with a ``dict`` field are encoded every time, since a dict can be
        changed in place.
        """
        wire: bytes | None = self.__dict__.get("_wire")
        if wire is not None:
            return wire
        fast = _FAST[type(self)]
        if fast is not None:
            wire = fast(self)
            if wire is not None:
                object.__setattr__(self, "_wire", wire)
                object.__setattr__(self, "_canonical", True)
                return wire
        doc = {"type": self.TYPE, "v": self.VERSION, "body": self.body()}
        try:
            wire = _ENCODER.encode(doc).encode()
        except ValueError as exc:
            raise MessageError(f"{self.TYPE}: cannot encode ({exc})") from None
        if type(self) not in _MUTABLE:
            object.__setattr__(self, "_wire", wire)
        return wire

    def payload_size(self) -> int:
        """Bytes on the wire beyond the encoded message (a program's image, say)."""
        return 0


M = TypeVar("M", bound=type[Message])

#: The canonical serialisation: sorted keys, no spaces, UTF-8, no NaN or infinity.
_DECODER = json.JSONDecoder()
_ENCODER = json.JSONEncoder(sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False)

#: Message classes by ``TYPE``.
MESSAGE_TYPES: dict[str, type[Message]] = {}
Converter = Callable[[Any, str], Any]
#: Per class: field name -> (converter from JSON data, required, where for errors).
_FIELDS: dict[type[Message], dict[str, tuple[Converter, bool, str]]] = {}
#: Per class: (field name, "tuple" / "dict" / "") for encoding.
_LAYOUT: dict[type[Message], list[tuple[str, str]]] = {}
#: Per class: (field name, function giving its default) for the fields that have one.
_DEFAULTS: dict[type[Message], list[tuple[str, Callable[[], Any]]]] = {}
#: Classes with a field that can change in place (a dict): never cached.
_MUTABLE: set[type[Message]] = set()
#: Per class: its compiled encoder (:func:`_compile_encoder`), or None.
_FAST: dict[type[Message], Callable[[Message], bytes | None] | None] = {}


def register_message(cls: M) -> M:
    """Class decorator: make ``cls`` decodable by its ``TYPE``."""
    if not cls.TYPE:
        raise ValueError(f"{cls.__name__} has no TYPE")
    if cls.TYPE in MESSAGE_TYPES and MESSAGE_TYPES[cls.TYPE] is not cls:
        raise ValueError(f"message type {cls.TYPE!r} is already registered")
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)
    _FIELDS[cls] = {
        f.name: (
            _converter(hints[f.name]),
            f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING,
            f"{cls.TYPE}.{f.name}",
        )
        for f in fields
    }
    _LAYOUT[cls] = [
        (f.name, "tuple" if get_origin(hints[f.name]) is tuple else "dict" if get_origin(hints[f.name]) is dict else "")
        for f in fields
    ]
    defaults: list[tuple[str, Callable[[], Any]]] = []
    for f in fields:
        if f.default is not dataclasses.MISSING:
            defaults.append((f.name, _constant(f.default)))
        elif f.default_factory is not dataclasses.MISSING:
            defaults.append((f.name, f.default_factory))
    _DEFAULTS[cls] = defaults
    if "__post_init__" in vars(cls):
        raise TypeError(f"{cls.__name__}: message types have no __post_init__ (decode does not call it)")
    if any(container == "dict" for _, container in _LAYOUT[cls]):
        _MUTABLE.add(cls)
    _FAST[cls] = None if cls in _MUTABLE else _compile_encoder(cls, {f.name: hints[f.name] for f in fields})
    MESSAGE_TYPES[cls.TYPE] = cls
    return cls


def _constant(value: Any) -> Callable[[], Any]:
    return lambda: value


#: Field types the compiled encoders write themselves: the check of a value (``{v}``),
#: true when it is *not* of the type, and its JSON text.
_PLAIN: dict[Any, tuple[str, str]] = {
    str: ("type({v}) is not str", "_s({v})"),
    int: ("type({v}) is not int", "_i({v})"),
    float: ("type({v}) is not float or not _fin({v})", "_f({v})"),
    bool: ("type({v}) is not bool", "('true' if {v} else 'false')"),
    str | None: ("{v} is not None and type({v}) is not str", "('null' if {v} is None else _s({v}))"),
    int | None: ("{v} is not None and type({v}) is not int", "('null' if {v} is None else _i({v}))"),
    float | None: (
        "{v} is not None and (type({v}) is not float or not _fin({v}))",
        "('null' if {v} is None else _f({v}))",
    ),
    tuple[str, ...]: ("type({v}) is not tuple or not _all_str({v})", "('[' + ','.join(map(_s, {v})) + ']')"),
    tuple[int, ...]: ("type({v}) is not tuple or not _all_int({v})", "('[' + ','.join(map(_i, {v})) + ']')"),
}


def _all_str(values: tuple[Any, ...]) -> bool:
    return all(type(v) is str for v in values)


def _all_int(values: tuple[Any, ...]) -> bool:
    return all(type(v) is int for v in values)


def _compile_encoder(cls: type[Message], hints: dict[str, Any]) -> Callable[[Message], bytes | None] | None:
    """A function writing the canonical bytes of a ``cls`` message directly (no dict, no
    general JSON encoder), or None if a field type is not one it writes.

    It returns None for a message whose fields do not all hold exactly their declared
    plain types (an ``int`` in a ``float`` field, a ``list`` for a tuple, a subclass of
    ``str``...): those take the general encoder, which writes what is there. So its
    bytes are always those of the general encoder (a test compares them), and a
    message it encodes is *canonical*: :func:`decode` of its bytes gives an equal
    message with values of the same types (see :func:`canonical`).
    """
    if any(hint not in _PLAIN for hint in hints.values()):
        return None
    names = sorted(hints)
    lines = [f"def encode_{cls.__name__}(m):", "    d = m.__dict__"]
    parts = []
    for i, name in enumerate(names):
        check, text = _PLAIN[hints[name]]
        v = f"v{i}"
        lines.append(f"    {v} = d[{name!r}]")
        lines.append(f"    if {check.format(v=v)}:")
        lines.append("        return None")
        key = json.dumps(name) + ":"
        parts.append(repr(("," if i else "") + key) + " + " + text.format(v=v))
    head = repr('{"body":{')
    tail = repr("}," + '"type":' + json.dumps(cls.TYPE, ensure_ascii=False) + ',"v":' + repr(cls.VERSION) + "}")
    body = " + ".join(parts) if parts else "''"
    lines.append(f"    return ({head} + {body} + {tail}).encode()")
    scope: dict[str, Any] = {
        "_s": json.encoder.encode_basestring,
        "_i": int.__repr__,
        "_f": float.__repr__,
        "_fin": math.isfinite,
        "_all_str": _all_str,
        "_all_int": _all_int,
    }
    exec("\n".join(lines), scope)  # the source is made above from field names and types
    fn: Callable[[Message], bytes | None] = scope[f"encode_{cls.__name__}"]
    return fn


def canonical(msg: Message) -> bool:
    """Whether ``msg`` has been encoded (:meth:`Message.encode`) and :func:`decode` of its
    bytes gives a message equal to it with values of the same types, so that ``msg``
    itself may stand for its decoding (a bus that delivers the very bytes it sent needs
    not decode them)."""
    return "_canonical" in msg.__dict__


def shareable(cls: type[Message]) -> bool:
    """Whether a decoded message of type ``cls`` may be handed to several receivers
    (no field of it can be changed in place)."""
    return cls not in _MUTABLE


def _str(value: Any, where: str) -> str:
    if type(value) is not str:
        raise MessageError(f"{where}: expected a string, got {type(value).__name__}")
    return value


def _int(value: Any, where: str) -> int:
    if type(value) is not int:
        raise MessageError(f"{where}: expected an integer, got {type(value).__name__}")
    return value


def _float(value: Any, where: str) -> float:
    t = type(value)
    if (t is not float and t is not int) or not math.isfinite(value):
        raise MessageError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _bool(value: Any, where: str) -> bool:
    if type(value) is not bool:
        raise MessageError(f"{where}: expected true or false, got {type(value).__name__}")
    return value


def _converter(hint: Any) -> Converter:
    """A function checking JSON data against ``hint`` and converting it (lists to tuples)."""
    origin = get_origin(hint)
    if origin in (Union, types.UnionType):
        options = [o for o in get_args(hint) if o is not type(None)]
        optional = type(None) in get_args(hint)
        convs = [_converter(o) for o in options]

        def union(value: Any, where: str) -> Any:
            if value is None and optional:
                return None
            errors = []
            for conv in convs:
                try:
                    return conv(value, where)
                except MessageError as exc:
                    errors.append(str(exc))
            raise MessageError(errors[0])

        return union
    if origin is tuple:
        item_hint = get_args(hint)[0]
        item = _converter(item_hint)
        # lists of strings or integers: one type check per item, no conversion
        plain = item_hint if item_hint in (str, int) else None

        def seq(value: Any, where: str) -> tuple[Any, ...]:
            if type(value) is not list:
                raise MessageError(f"{where}: expected a list, got {type(value).__name__}")
            if plain is not None and all(type(v) is plain for v in value):
                return tuple(value)
            return tuple(item(v, f"{where}[{i}]") for i, v in enumerate(value))

        return seq
    if origin is dict:
        val = _converter(get_args(hint)[1])

        def mapping(value: Any, where: str) -> dict[str, Any]:
            if type(value) is not dict:
                raise MessageError(f"{where}: expected an object, got {type(value).__name__}")
            return {str(k): val(v, f"{where}.{k}") for k, v in value.items()}

        return mapping
    simple: dict[Any, Converter] = {str: _str, int: _int, float: _float, bool: _bool}
    if hint in simple:
        return simple[hint]
    raise TypeError(f"unsupported message field type {hint!r}")  # pragma: no cover


def decode(data: bytes | str) -> Message:
    """The message in ``data`` (canonical JSON), validated field by field.

    Raises:
        MessageError: what is wrong with the payload.
    """
    try:
        doc = _DECODER.decode(data.decode() if isinstance(data, bytes) else data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise MessageError(f"not a message: invalid JSON ({exc})") from None
    if not isinstance(doc, dict) or set(doc) != {"type", "v", "body"}:
        raise MessageError('not a message: expected an object with "type", "v" and "body"')
    kind, version, body = doc["type"], doc["v"], doc["body"]
    cls = MESSAGE_TYPES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise MessageError(f"unknown message type {kind!r} (expected one of: {', '.join(sorted(MESSAGE_TYPES))})")
    if version != cls.VERSION or isinstance(version, bool):
        raise MessageError(f"{kind}: unsupported schema version {version!r} (expected {cls.VERSION})")
    if not isinstance(body, dict):
        raise MessageError(f"{kind}: body must be an object")
    fields = _FIELDS[cls]
    for key in body:
        if key not in fields:
            raise MessageError(f"{kind}: unknown field {key!r} (expected: {', '.join(fields)})")
    # a frozen dataclass made without its __init__ (which sets field by field through
    # object.__setattr__): the defaults, then the converted fields
    msg = object.__new__(cls)
    values = msg.__dict__
    for name, make in _DEFAULTS[cls]:
        values[name] = make()
    for name, (conv, required, where) in fields.items():
        if name not in body:
            if required:
                raise MessageError(f"{kind}: missing field {name!r}")
            continue
        values[name] = conv(body[name], where)
    return msg


# -- the message types --------------------------------------------------------
@register_message
@dataclass(frozen=True)
class CustomerOrder(Message):
    """A customer's order for one product (lot size one); B2MML SalesOrder."""

    TYPE = "order"
    order_id: str
    variant: str
    options: tuple[str, ...]
    placed_s: float
    due_s: float
    priority: int = 0


@register_message
@dataclass(frozen=True)
class WorkOrderRelease(Message):
    """Shop-floor control (MRP) releases a work order to production; B2MML ProductionSchedule."""

    TYPE = "work-order-release"
    ACK = True
    work_order_id: str
    order_id: str
    variant: str
    process_plan: str
    released_s: float
    quantity: int = 1
    serial: str = ""
    placed_s: float = 0.0


@register_message
@dataclass(frozen=True)
class Dispatch(Message):
    """An area controller hands a cell the operations to do on a work order; B2MML ProductionRequest."""

    TYPE = "dispatch"
    ACK = True
    work_order_id: str
    cell: str
    operations: tuple[str, ...]
    programs: tuple[str, ...]
    variant: str = ""
    serial: str = ""
    order_id: str = ""
    #: Whether the cell reports the unit's start (``operation-start``): the area's first cell does.
    report_start: bool = False


@register_message
@dataclass(frozen=True)
class ProgramDownload(Message):
    """A device program from the machine files; ``size_bytes`` of image travel with it."""

    TYPE = "program-download"
    ACK = True
    device: str
    program_id: str
    version: int
    size_bytes: int
    checksum: str

    def payload_size(self) -> int:
        return self.size_bytes


@register_message
@dataclass(frozen=True)
class ProgramRequest(Message):
    """A cell controller asks the machine files for a program it does not have."""

    TYPE = "program-request"
    ACK = True
    device: str
    program_id: str


@register_message
@dataclass(frozen=True)
class ConsumptionReport(Message):
    """The components an operation actually put into a unit, by lot; B2MML MaterialActual."""

    TYPE = "consumption-report"
    ACK = True
    work_order_id: str
    source: str
    part_numbers: tuple[str, ...]
    lots: tuple[str, ...]
    quantities: tuple[int, ...]
    defects: tuple[int, ...]
    t_s: float


@register_message
@dataclass(frozen=True)
class OperationStart(Message):
    """A device started an operation on a work order; B2MML OperationsEvent."""

    TYPE = "operation-start"
    work_order_id: str
    device: str
    operation: str
    t_s: float


@register_message
@dataclass(frozen=True)
class OperationComplete(Message):
    """A device finished an operation: ``result`` is ``ok``, ``rework`` or ``scrap``."""

    TYPE = "operation-complete"
    work_order_id: str
    device: str
    operation: str
    t_s: float
    result: str = "ok"


@register_message
@dataclass(frozen=True)
class StatusReport(Message):
    """A controller's or device's state (since ``since_s``) and counters; B2MML EquipmentInformation."""

    TYPE = "status-report"
    source: str
    state: str
    t_s: float
    counts: dict[str, int] = field(default_factory=dict)
    since_s: float | None = None


@register_message
@dataclass(frozen=True)
class Alarm(Message):
    """Something needs attention: ``severity`` is ``info``, ``warning`` or ``critical``."""

    TYPE = "alarm"
    source: str
    severity: str
    code: str
    text: str
    t_s: float


@register_message
@dataclass(frozen=True)
class QualityResult(Message):
    """A vision or test result for a work order or a part; B2MML QualityTestResult.

    ``result`` is a textual result (what a recognition found, a fault code);
    ``value`` a measured one.
    """

    TYPE = "quality-result"
    work_order_id: str
    station: str
    test: str
    passed: bool
    t_s: float
    value: float | None = None
    result: str = ""


@register_message
@dataclass(frozen=True)
class ProductionPerformance(Message):
    """A cell's production over a period; B2MML ProductionPerformance."""

    TYPE = "production-performance"
    source: str
    period_start_s: float
    period_end_s: float
    produced: int
    scrapped: int
    reworked: int = 0


@register_message
@dataclass(frozen=True)
class MaterialRequest(Message):
    """A cell asks for material; B2MML MaterialRequest."""

    TYPE = "material-request"
    ACK = True
    source: str
    part_number: str
    quantity: int
    location: str


@register_message
@dataclass(frozen=True)
class InventoryUpdate(Message):
    """Material moved or was consumed; B2MML MaterialInformation (``delta`` parts, + in, - out)."""

    TYPE = "inventory-update"
    location: str
    part_number: str
    lot: str
    delta: int
    reason: str


@register_message
@dataclass(frozen=True)
class Ack(Message):
    """The acknowledgement of a command: ``status`` is ``ok`` or ``error``."""

    TYPE = "ack"
    of_source: str
    of_id: int
    status: str = "ok"
    detail: str = ""
