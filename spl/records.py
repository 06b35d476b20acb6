"""Typed records: one definition gives the log schema, the wire encodings and the decoders.

A record is a class decorated with `@record` whose fields are declared with `quantity(...)` (a
number with a unit), `integer(...)`, `flag(...)`, `text(...)`, `blob(...)` (bytes, base64 in
JSON), `numbers(...)` (a list of numbers with a unit), `records(...)` (a list of nested records,
integers or strings) or `nested(...)` (one nested record). The decorator turns the class into a
`msgspec.Struct` (its methods and docstring kept), each field annotated with its doc and unit.
From that one definition:

* `json_schema(cls)` gives the JSON Schema written into MCAP logs (units and docs included),
* `pack(obj)` / `unpack(cls, data)`: MessagePack, the encoding of the per-tick bus messages,
* `encode(obj)` / `decode(cls, data)`: compact JSON, the encoding of logs and viewers,
* `to_dict(obj)` / `from_dict(cls, d)`: the record as the plain data of its JSON text.

Every decoder raises `RecordError` (and nothing else) naming the record and the path of the bad
field (`$.command.walk_vx`), with a short `reason` ("malformed", "non_finite") for counting.
Non-finite floats are written as null in JSON (JSON has no NaN) and read back from null as NaN
(logs keep what was computed); `unpack`, the decoder of what arrives from other processes,
refuses any NaN or infinity (`non_finite`), so none crosses a process boundary.
"""

from __future__ import annotations

import enum
import json
import math
import sys
import typing
from functools import lru_cache
from typing import Annotated, Any, TypeVar

import msgspec

T = TypeVar("T")


class RecordError(ValueError):
    """A byte string or dict that does not decode into the record type it claims to be, or a
    message refused at a process boundary. `reason` is a short word to count it by."""

    def __init__(self, message: str, reason: str = "malformed") -> None:
        super().__init__(message)
        self.reason = reason


# ---- field declarations -------------------------------------------------------------------------
class _Declared:
    """What a field helper returns: the default, the unit and the doc of one field."""

    __slots__ = ("default", "factory", "unit", "doc")

    def __init__(self, default: Any = msgspec.NODEFAULT, factory: Any = msgspec.NODEFAULT, unit: str = "", doc: str = "") -> None:
        self.default = default
        self.factory = factory
        self.unit = unit
        self.doc = doc


def quantity(default: float = 0.0, unit: str = "", doc: str = "") -> Any:
    """A float field with its unit ("mm", "rad", "s", "mm/s", ...)."""
    return _Declared(default=default, unit=unit, doc=doc)


def integer(default: int = 0, unit: str = "", doc: str = "") -> Any:
    return _Declared(default=default, unit=unit, doc=doc)


def flag(default: bool = False, doc: str = "") -> Any:
    return _Declared(default=default, doc=doc)


def text(default: str = "", doc: str = "") -> Any:
    """A string field (or one of a `StrEnum`'s values, when annotated with the enum)."""
    return _Declared(default=default, doc=doc)


def numbers(length: int = 0, unit: str = "", doc: str = "", fill: float = 0.0) -> Any:
    """A list of floats; `length` is the default length (0 for variable length lists)."""
    return _Declared(factory=(lambda: [fill] * length) if length else list, unit=unit, doc=doc)


def blob(doc: str = "") -> Any:
    """A byte string (base64 text in JSON, `contentEncoding: base64` in the schema)."""
    return _Declared(default=b"", doc=doc)


def records(doc: str = "") -> Any:
    """A variable-length list of nested records (or of integers or strings)."""
    return _Declared(factory=list, doc=doc)


def nested(cls: type, doc: str = "", factory: Any = None) -> Any:
    """One nested record, default constructed (or made by `factory`, for other defaults)."""
    return _Declared(factory=factory or cls, doc=doc)


# ---- the decorator ------------------------------------------------------------------------------
_RECORD_TYPES: dict[str, type] = {}


_INT64 = Annotated[int, msgspec.Meta(ge=-(2**63), le=2**63 - 1)]
"""Integers are 64-bit (what MessagePack carries): a longer number is a decode error."""


def _annotate(tp: Any, unit: str, doc: str) -> Any:
    """The field type with its doc and unit (the schema shows both; `fields_of` reads them)."""
    if tp is int:
        tp = _INT64
    elif typing.get_origin(tp) is list and typing.get_args(tp) == (int,):
        tp = list[_INT64]
    description = (f"{doc} [{unit}]".strip() if unit else doc) or None
    meta = msgspec.Meta(description=description, extra_json_schema={"unit": unit} if unit else None, extra={"unit": unit, "doc": doc})
    return Annotated[tp, meta]


def record(cls: type[T]) -> type[T]:
    """Class decorator: the class as a `msgspec.Struct` registered as a record.

    Fields come from the class's annotations and the field helpers above; a field annotated
    with an enum takes its default as a member of that enum. Methods, class attributes and the
    docstring are kept; the module and qualified name are the class's (pickle and repr work).
    """
    caller = sys._getframe(1).f_locals
    module = sys.modules.get(cls.__module__)
    hints = typing.get_type_hints(cls, globalns=vars(module) if module else None, localns={**caller, cls.__name__: cls})
    own = cls.__dict__.get("__annotations__", {})
    fields = []
    for name in own:
        tp = hints[name]
        if typing.get_origin(tp) is typing.ClassVar:
            continue
        declared = cls.__dict__.get(name, msgspec.NODEFAULT)
        if not isinstance(declared, _Declared):
            declared = _Declared(default=declared)
        default = declared.default
        if isinstance(tp, type) and issubclass(tp, enum.Enum) and default is not msgspec.NODEFAULT:
            default = tp(default)
        fields.append((name, _annotate(tp, declared.unit, declared.doc), msgspec.field(default=default, default_factory=declared.factory)))
    skip = {"__dict__", "__weakref__", "__annotations__", "__module__", "__qualname__", *(f[0] for f in fields)}
    namespace = {k: v for k, v in cls.__dict__.items() if k not in skip}
    bases = tuple(b for b in cls.__bases__ if b is not object) or None
    struct = msgspec.defstruct(cls.__name__, fields, bases=bases, module=cls.__module__, namespace=namespace)
    struct.__qualname__ = cls.__qualname__
    _RECORD_TYPES[struct.__name__] = struct
    return struct  # type: ignore[return-value]


def record_type(name: str) -> type:
    """The record class registered under this name."""
    try:
        return _RECORD_TYPES[name]
    except KeyError:
        raise RecordError(f"unknown record type {name!r} (the module that defines it is not imported)") from None


def is_record(cls: Any) -> bool:
    return isinstance(cls, type) and issubclass(cls, msgspec.Struct)


# ---- encoders and decoders ----------------------------------------------------------------------
def _enc_hook(obj: Any) -> Any:
    """Numpy scalars (a numpy float32 or int64 stored in a field) encode as their Python value."""
    if type(obj).__module__ == "numpy" and getattr(obj, "ndim", None) == 0:
        return obj.item()
    raise NotImplementedError(f"a record field holds a {type(obj).__name__}, which has no encoding")


_JSON = msgspec.json.Encoder(enc_hook=_enc_hook)
_MSGPACK = msgspec.msgpack.Encoder(enc_hook=_enc_hook)
_json_decoders: dict[type, msgspec.json.Decoder] = {}
_msgpack_decoders: dict[type, msgspec.msgpack.Decoder] = {}

_FAILURES = (msgspec.MsgspecError, RecursionError, OverflowError, UnicodeError, ValueError, TypeError, MemoryError)
"""What decoding malformed input can raise (deep nesting, huge numbers, bad text): all become RecordError."""


def _error(cls: type, exc: BaseException) -> RecordError:
    if isinstance(exc, RecursionError):
        why = "nested too deeply"
    else:
        why = str(exc) or type(exc).__name__
    return RecordError(f"{cls.__name__}: {why}")


def _null_float(exc: msgspec.ValidationError) -> bool:
    return str(exc).startswith("Expected `float`, got `null`")


def pack(obj: Any) -> bytes:
    """MessagePack bytes of a record (the per-tick bus encoding)."""
    return _MSGPACK.encode(obj)


def unpack(cls: type[T], data: bytes | bytearray | memoryview) -> T:
    """Parse bytes produced by `pack`; any malformation, and any float that is not finite, raises
    `RecordError` (reasons "malformed" and "non_finite")."""
    dec = _msgpack_decoders.get(cls)
    if dec is None:
        dec = _msgpack_decoders[cls] = msgspec.msgpack.Decoder(cls)
    try:
        obj = dec.decode(data)
    except _FAILURES as exc:
        raise _error(cls, exc) from None
    except Exception as exc:  # noqa: BLE001 - malformed input must only ever give a RecordError
        raise _error(cls, exc) from None
    path = non_finite_path(obj)
    if path is not None:
        raise RecordError(f"{cls.__name__}: not a finite number at `{path}`", "non_finite")
    return obj


def non_finite_path(obj: Any) -> str | None:
    """The path (`$.command.walk_vx`) of the first float in a record that is NaN or infinite, or None.

    The common case costs one generated sum over every float of the record (a NaN or an
    infinity makes the sum non-finite); only then is the record walked to name the field.
    """
    try:
        total = _float_sum(type(obj))(obj)
    except OverflowError:
        total = math.inf
    if math.isfinite(total):
        return None
    return _walk_non_finite(obj, "$")


def _walk_non_finite(value: Any, path: str) -> str | None:
    if type(value) is float:
        return None if math.isfinite(value) else path
    if isinstance(value, msgspec.Struct):
        for name in value.__struct_fields__:
            found = _walk_non_finite(getattr(value, name), f"{path}.{name}")
            if found is not None:
                return found
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            found = _walk_non_finite(item, f"{path}[{i}]")
            if found is not None:
                return found
    return None


@lru_cache(maxsize=None)
def _float_sum(cls: type) -> Any:
    """A generated function: the sum of every float field of a record of type `cls` (0.0 if none)."""
    scope: dict[str, Any] = {"_sum": sum, "_map": map}
    done: dict[type, str] = {}

    def build(struct: type) -> str | None:
        if struct in done:
            return done[struct] or None
        done[struct] = ""
        name = f"_sum_{len(done)}"
        terms = []
        for f in msgspec.inspect.type_info(struct).fields:
            info = _unwrap(f.type)
            attr = f"o.{f.name}"
            if isinstance(info, msgspec.inspect.FloatType):
                terms.append(attr)
            elif isinstance(info, msgspec.inspect.StructType):
                inner = build(info.cls)
                if inner:
                    terms.append(f"{inner}({attr})")
            elif isinstance(info, msgspec.inspect.ListType):
                item = _unwrap(info.item_type)
                if isinstance(item, msgspec.inspect.FloatType):
                    terms.append(f"_sum({attr})")
                elif isinstance(item, msgspec.inspect.StructType):
                    inner = build(item.cls)
                    if inner:
                        terms.append(f"_sum(_map({inner}, {attr}))")
                elif not isinstance(item, _NO_FLOATS):
                    terms.append(f"_walk({attr})")
            elif not isinstance(info, _NO_FLOATS):
                terms.append(f"_walk({attr})")
        if not terms:
            return None
        exec(f"def {name}(o):\n    return 0.0 + " + " + ".join(terms) + "\n", scope)  # noqa: S102 - generated from the record's own fields
        done[struct] = name
        return name

    scope["_walk"] = lambda v: 0.0 if _walk_non_finite(v, "$") is None else math.nan
    top = build(cls)
    return scope[top] if top else (lambda o: 0.0)


_NO_FLOATS = (msgspec.inspect.IntType, msgspec.inspect.BoolType, msgspec.inspect.StrType, msgspec.inspect.BytesType,
              msgspec.inspect.EnumType, msgspec.inspect.LiteralType)


def encode(obj: Any) -> bytes:
    """Compact JSON bytes of a record (non-finite floats as null)."""
    return _JSON.encode(obj)


def decode(cls: type[T], data: bytes | bytearray | memoryview | str) -> T:
    """Parse JSON produced by `encode`; null in a float field is NaN; any malformation raises `RecordError`."""
    dec = _json_decoders.get(cls)
    if dec is None:
        dec = _json_decoders[cls] = msgspec.json.Decoder(cls)
    try:
        return dec.decode(data)
    except msgspec.ValidationError as exc:
        if not _null_float(exc):
            raise _error(cls, exc) from None
    except _FAILURES as exc:
        raise _error(cls, exc) from None
    # a non-finite float was written as null: the slow path reads it back as NaN
    try:
        plain = msgspec.json.decode(data)
    except _FAILURES as exc:
        raise _error(cls, exc) from None
    return _convert_with_nans(cls, plain)


def to_dict(obj: Any) -> dict:
    """The record as the plain data of its JSON text (non-finite floats None, bytes base64 text)."""
    return msgspec.json.decode(_JSON.encode(obj))


def from_dict(cls: type[T], d: Any) -> T:
    """Rebuild a record from plain data (as `to_dict` gives); missing fields take their defaults."""
    try:
        return msgspec.convert(d, cls)
    except msgspec.ValidationError as exc:
        if not _null_float(exc):
            raise _error(cls, exc) from None
    except _FAILURES as exc:
        raise _error(cls, exc) from None
    return _convert_with_nans(cls, d)


_type_info = lru_cache(maxsize=None)(msgspec.inspect.type_info)


def _convert_with_nans(cls: type[T], plain: Any) -> T:
    try:
        return msgspec.convert(_nulls_to_nan(_type_info(cls), plain), cls)
    except _FAILURES as exc:
        raise _error(cls, exc) from None


def _unwrap(info: Any) -> Any:
    while isinstance(info, msgspec.inspect.Metadata):
        info = info.type
    return info


def _nulls_to_nan(info: Any, value: Any) -> Any:
    """`value` with every null that stands in a float position replaced by NaN (new containers)."""
    info = _unwrap(info)
    if value is None and isinstance(info, msgspec.inspect.FloatType):
        return math.nan
    if isinstance(info, msgspec.inspect.StructType) and type(value) is dict:
        out = dict(value)
        for f in info.fields:
            if f.encode_name in out:
                out[f.encode_name] = _nulls_to_nan(f.type, out[f.encode_name])
        return out
    if isinstance(info, msgspec.inspect.ListType) and type(value) is list:
        item = _unwrap(info.item_type)
        if isinstance(item, msgspec.inspect.FloatType):
            return [math.nan if v is None else v for v in value]
        if isinstance(item, msgspec.inspect.StructType):
            return [_nulls_to_nan(item, v) for v in value]
    return value


# ---- schema and documentation -------------------------------------------------------------------
@lru_cache(maxsize=None)
def json_schema(cls: type) -> str:
    """The JSON Schema text of a record type: msgspec's schema with nested records and enums
    written in place (viewers need not follow `$ref`), numbers nullable; sorted keys, stable text."""
    schema = msgspec.json.schema(cls)
    return json.dumps(_in_place(schema, schema.get("$defs", {})), sort_keys=True)


def _in_place(node: Any, defs: dict) -> Any:
    """The schema `node` with every `$ref` replaced by its definition (the field's own keys, such
    as its description, win) and every number allowing null (a non-finite float's JSON text)."""
    if isinstance(node, dict):
        out = {k: _in_place(v, defs) for k, v in node.items() if k not in ("$ref", "$defs")}
        ref = node.get("$ref")
        if ref is not None:
            out = {**_in_place(defs[ref.rsplit("/", 1)[1]], defs), **out}
        if out.get("type") == "number":
            out["type"] = ["number", "null"]
        elif "enum" in out and "type" not in out:
            out["type"] = "integer" if all(type(v) is int for v in out["enum"]) else "string"
        return out
    if isinstance(node, list):
        return [_in_place(v, defs) for v in node]
    return node


def fields_of(cls: type) -> list[tuple[str, str, str]]:
    """(name, unit, doc) of each field, for documentation."""
    out = []
    for f in msgspec.structs.fields(cls):
        extra: dict = {}
        for meta in typing.get_args(f.type)[1:]:
            if isinstance(meta, msgspec.Meta) and meta.extra:
                extra = meta.extra
        out.append((f.name, extra.get("unit", ""), extra.get("doc", "")))
    return out
