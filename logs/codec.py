"""Protocol Buffers for typed records: the binary encoding of the project's log channels.

A record type (`spl.records`) maps onto one protobuf message in package `spl`: floats are
`double`, integers `sint64`, flags `bool`, text and string enums `string`, integer enums
`sint64`, byte strings `bytes`, lists `repeated` (numbers packed) and nested records nested
messages, numbered in declaration order. `schema(cls)` gives the binary `FileDescriptorSet`
that MCAP stores with the channel (schema encoding `protobuf`), so Foxglove and any protobuf
reader can decode and plot every field; `encode` and `decode` are exact (every double, NaN and
infinities included). A log written before a record gained, lost or reordered fields decodes by
the schema stored in it (`decode(cls, data, schema_data)`): its fields are matched by name, a
field it lacks takes the record's default, one the record no longer has is dropped.

Why protobuf: it is the binary encoding Foxglove decodes natively (plots, raw messages) and the
one its own schemas use; MessagePack, the bus encoding, has no schema a viewer understands.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Callable

import msgspec
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from spl.records import RecordError

PACKAGE = "spl"

_F = descriptor_pb2.FieldDescriptorProto


def _unwrap(info: Any) -> Any:
    while isinstance(info, msgspec.inspect.Metadata):
        info = info.type
    return info


def _scalar(info: Any, where: str) -> tuple[int, str]:
    """(protobuf field type, message name or "") of one non-list field type."""
    info = _unwrap(info)
    if isinstance(info, msgspec.inspect.FloatType):
        return _F.TYPE_DOUBLE, ""
    if isinstance(info, msgspec.inspect.BoolType):
        return _F.TYPE_BOOL, ""
    if isinstance(info, msgspec.inspect.IntType):
        return _F.TYPE_SINT64, ""
    if isinstance(info, msgspec.inspect.StrType):
        return _F.TYPE_STRING, ""
    if isinstance(info, msgspec.inspect.BytesType):
        return _F.TYPE_BYTES, ""
    if isinstance(info, msgspec.inspect.EnumType):
        return (_F.TYPE_STRING if issubclass(info.cls, str) else _F.TYPE_SINT64), ""
    if isinstance(info, msgspec.inspect.StructType):
        return _F.TYPE_MESSAGE, info.cls.__name__
    raise TypeError(f"{where}: no protobuf mapping for {info!r}")


def _collect(cls: type, out: dict[str, descriptor_pb2.DescriptorProto]) -> None:
    """Add the message of `cls` and of every record nested in it to `out` (by name)."""
    name = cls.__name__
    if name in out:
        return
    msg = descriptor_pb2.DescriptorProto(name=name)
    out[name] = msg
    info = msgspec.inspect.type_info(cls)
    for number, f in enumerate(info.fields, start=1):
        t = _unwrap(f.type)
        repeated = isinstance(t, msgspec.inspect.ListType)
        kind, nested = _scalar(t.item_type if repeated else t, f"{name}.{f.name}")
        field = msg.field.add(name=f.encode_name, number=number, type=kind,
                              label=_F.LABEL_REPEATED if repeated else _F.LABEL_OPTIONAL)
        if nested:
            field.type_name = f".{PACKAGE}.{nested}"
            _collect(_unwrap(t.item_type if repeated else t).cls, out)


@lru_cache(maxsize=None)
def _file(cls: type) -> descriptor_pb2.FileDescriptorProto:
    messages: dict[str, descriptor_pb2.DescriptorProto] = {}
    _collect(cls, messages)
    fd = descriptor_pb2.FileDescriptorProto(name=f"{PACKAGE}/{cls.__name__}.proto", package=PACKAGE, syntax="proto3")
    fd.message_type.extend(messages.values())
    return fd


def full_name(cls: type) -> str:
    """The protobuf name of a record type, the MCAP schema name of its channels (`spl.RobotPose`)."""
    return f"{PACKAGE}.{cls.__name__}"


@lru_cache(maxsize=None)
def schema(cls: type) -> bytes:
    """The serialized `FileDescriptorSet` describing `cls` (and the records nested in it)."""
    return descriptor_pb2.FileDescriptorSet(file=[_file(cls)]).SerializeToString()


@lru_cache(maxsize=None)
def _message_class(cls: type) -> type:
    pool = descriptor_pool.DescriptorPool()
    pool.Add(_file(cls))
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(full_name(cls)))


def _numpy_scalar(obj: Any) -> Any:
    """A numpy float or integer stored in a field encodes as its Python value."""
    if type(obj).__module__ == "numpy" and getattr(obj, "ndim", None) == 0:
        return obj.item()
    raise TypeError(f"a record field holds a {type(obj).__name__}, which has no encoding")


def encode(obj: Any) -> bytes:
    """The protobuf bytes of a record."""
    try:
        plain = msgspec.to_builtins(obj, builtin_types=(bytes,), enc_hook=_numpy_scalar)
        return _message_class(type(obj))(**plain).SerializeToString()
    except (TypeError, ValueError) as exc:
        raise RecordError(f"{type(obj).__name__}: cannot encode ({exc})") from None


@lru_cache(maxsize=None)
def _reader(cls: type) -> Callable[[Any], dict]:
    """A function turning a protobuf message of `cls` into the plain data of the record."""
    info = msgspec.inspect.type_info(cls)
    steps: list[tuple[str, Callable[[Any], Any] | None, bool]] = []
    for f in info.fields:
        t = _unwrap(f.type)
        repeated = isinstance(t, msgspec.inspect.ListType)
        item = _unwrap(t.item_type) if repeated else t
        sub = _reader(item.cls) if isinstance(item, msgspec.inspect.StructType) else None
        steps.append((f.encode_name, sub, repeated))

    def read(m: Any) -> dict:
        out = {}
        for name, sub, repeated in steps:
            v = getattr(m, name)
            if repeated:
                out[name] = [sub(x) for x in v] if sub else list(v)
            else:
                out[name] = sub(v) if sub else v
        return out

    return read


@lru_cache(maxsize=256)
def _stored_message_class(schema_data: bytes, name: str) -> type:
    """The message class of `name` in a log's stored `FileDescriptorSet`."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _by_name(m: Any) -> dict:
    """Every field of a protobuf message (nested ones too) as plain data, keyed by field name."""
    out = {}
    for fd in m.DESCRIPTOR.fields:
        v = getattr(m, fd.name)
        repeated = fd.is_repeated if hasattr(fd, "is_repeated") else fd.label == _F.LABEL_REPEATED
        if fd.type == _F.TYPE_MESSAGE:
            out[fd.name] = [_by_name(x) for x in v] if repeated else _by_name(v)
        else:
            out[fd.name] = list(v) if repeated else v
    return out


def decode(cls: type, data: bytes | memoryview, schema_data: bytes = b"") -> Any:
    """Parse protobuf bytes of `cls`; malformed bytes or values outside an enum raise `RecordError`.
    `schema_data`: the `FileDescriptorSet` the bytes were written with (a log channel's schema),
    when it is not the record's own, decodes by it and matches fields by name."""
    try:
        if schema_data and schema_data != schema(cls):
            m = _stored_message_class(bytes(schema_data), full_name(cls)).FromString(bytes(data))
            return msgspec.convert(_by_name(m), cls)
        m = _message_class(cls).FromString(bytes(data))
        return msgspec.convert(_reader(cls)(m), cls)
    except RecordError:
        raise
    except Exception as exc:  # protobuf's DecodeError, msgspec's ValidationError, ...
        raise RecordError(f"{cls.__name__}: {exc or type(exc).__name__}") from None

