"""The team message: a compact, versioned, bit-packed binary record of at most 128 bytes.

Layout (one definition, `SECTIONS`, gives the encoder, the decoder and the schema):

    magic (2 bytes, b"TC") | version (1 byte) | bit-packed body | CRC-32 (4 bytes, little-endian)

The body is a sequence of fields packed most significant bit first, padded with zero bits to a
whole byte. Its sections are, in order:

* `header` (always): team, player, sequence number, send tick, simulated send time, role, fallen,
  penalized, whether a ball section follows, how many opponent sections follow;
* `pose` (always): the sender's field pose and position uncertainty;
* `ball` (when the sender has a ball estimate younger than `BALL_AGE_LIMIT`): position, velocity,
  position covariance (two standard deviations and a correlation), age;
* `opponent` (0..`MAX_OPPONENTS` times): the sender's most recently updated opponent models,
  state (position ~11 bits and velocity 8 bits per axis, like B-Human's team message) and
  covariance (position standard deviations and correlation, velocity standard deviations), age.

Each quantized field has a valid code range; the all-ones code is reserved for "not a number"
and codes between the range and the all-ones code are out of range. The CRC covers every byte
before it.

`TeamMessageDecoder` turns bytes into `TeamMessageIn` or a counted `RejectReason`; it never
raises on malformed input. It checks, in order: size bounds, magic, version, CRC, the size implied
by the section counts, every field's range (and zero padding), NaN codes, the sender against the
key it was published on, the team against the receiver's, and the sequence number against the
last one accepted from that sender.
"""

from __future__ import annotations

import enum
import json
import math
import zlib
from collections import Counter
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

from msgspec.structs import replace as _replace

from spl.messages import TeamMessageIn, TeamMessageOut, TrackedRobot

MAGIC = b"TC"
VERSION = 1
MAX_MESSAGE_BYTES = 128
"""The SPL limit on a team message."""
CRC_BYTES = 4
PREFIX_BYTES = len(MAGIC) + 1

TEAMS = ("blue", "red")
ROLES = ("", "keeper", "chaser", "supporter", "defender", "striker", "spotter", "searcher", "other")
"""Role codes; a role name not in this list is sent as "other"."""
MAX_PLAYER = 7
MAX_OPPONENTS = 7
BALL_AGE_LIMIT = 100.0
"""s: a ball older than this (or never seen) is not sent; the receiver then reads age `BALL_AGE_NEVER`."""
BALL_AGE_NEVER = 1e9
"""s: the age a receiver reads when the sender had no ball estimate."""
OPPONENT_AGE_LIMIT = 6.2
"""s: opponent models not updated for longer than this are not sent."""


class EncodeError(ValueError):
    """A TeamMessageOut (or identity) that cannot be encoded: NaN pose, unknown team, bad player."""


class RejectReason(str, enum.Enum):
    """Why the decoder refused a byte string (counted per reason)."""

    WRONG_SIZE = "wrong_size"
    WRONG_MAGIC = "wrong_magic"
    WRONG_VERSION = "wrong_version"
    BAD_CRC = "bad_crc"
    OUT_OF_RANGE = "out_of_range"
    NAN_VALUE = "nan_value"
    SENDER_MISMATCH = "sender_mismatch"
    WRONG_TEAM = "wrong_team"
    STALE_SEQUENCE = "stale_sequence"
    DUPLICATE_SEQUENCE = "duplicate_sequence"
    BAD_KEY = "bad_key"
    SEQUENCE_JUMP = "sequence_jump"
    FUTURE_TICK = "future_tick"
    IMPLAUSIBLE_TIME = "implausible_time"


# ---- field definitions --------------------------------------------------------------------------
_LINEAR, _ANGLE, _LOG, _INT, _CHOICE, _FLAG = range(6)
_KIND_NAMES = {_LINEAR: "linear", _ANGLE: "angle", _LOG: "log", _INT: "integer", _CHOICE: "choice", _FLAG: "flag"}


@dataclass(frozen=True)
class Field:
    """One packed field. Build with `linear`, `angle`, `log_scale`, `integer`, `choice`, `flag`."""

    name: str
    kind: int
    bits: int
    lo: float
    hi: float
    per_unit: float  # linear/angle: codes per unit; log: log(hi/lo) / max_code
    max_code: int  # highest valid code
    nan_code: int  # reserved code for NaN, -1 when the field has none
    options: tuple[str, ...] = ()
    unit: str = ""
    doc: str = ""

    # The encoder and decoder of every field are generated from these source fragments, so a
    # single field (`encode`/`decode`) and a whole section (`_SectionCodec`) compute the same codes.
    def encode_lines(self, v: str, c: str, ns: dict[str, Any]) -> list[str]:
        """Statements setting code `c` from value `v` (constants are added to `ns`)."""
        k = self.kind
        if k == _FLAG:
            return [f"{c} = 1 if {v} else 0"]
        if k == _CHOICE:
            table = f"_options_{self.name}_{id(self)}"
            ns[table] = {o: i for i, o in enumerate(self.options)}
            return [
                f"{c} = {table}.get({v})",
                f"if {c} is None: raise EncodeError('{self.name}: unknown value ' + repr({v}))",
            ]
        if k == _INT:
            return [
                f"{c} = int({v})",
                f"if not {int(self.lo)} <= {c} <= {int(self.hi)}: "
                f"raise EncodeError('{self.name}: ' + repr({v}) + ' outside {int(self.lo)}..{int(self.hi)}')",
            ]
        if k == _ANGLE:
            # Codes 0..max_code go round the circle from -pi; the code after max_code is -pi again.
            return [
                f"if {v} != {v} or {v} in (_inf, -_inf): {c} = {self.nan_code}",
                f"else: {c} = int(({v} + {math.pi!r}) % {2 * math.pi!r} * {self.per_unit!r} + 0.5) % {self.max_code + 1}",
            ]
        if k == _LOG:
            scaled = f"_log({v} / {self.lo!r}) * {1.0 / self.per_unit!r}"
        else:
            scaled = f"({v} - {self.lo!r}) * {self.per_unit!r}"
        return [
            f"if {v} != {v}: {c} = {self.nan_code}",
            f"elif {v} <= {self.lo!r}: {c} = 0",
            f"elif {v} >= {self.hi!r}: {c} = {self.max_code}",
            f"else: {c} = int({scaled} + 0.5)",  # v < hi keeps this below max_code + 0.5
        ]

    def invalid_expr(self, c: str) -> str | None:
        """Condition true when code `c` is not a valid value (out of range or NaN)."""
        if self.kind == _FLAG or (1 << self.bits) - 1 <= self.max_code and self.lo == 0:
            return None
        if self.kind == _INT and self.lo > 0:
            return f"{c} < {int(self.lo)} or {c} > {self.max_code}"
        return f"{c} > {self.max_code}"

    def decode_expr(self, c: str, ns: dict[str, Any]) -> str:
        """Expression giving the value of a valid code `c`."""
        k = self.kind
        if k == _FLAG:
            return f"{c} == 1"
        if k == _CHOICE:
            table = f"_names_{self.name}_{id(self)}"
            ns[table] = self.options
            return f"{table}[{c}]"
        if k == _INT:
            return c
        if k == _LOG:
            return f"{self.lo!r} * _exp({c} * {self.per_unit!r})"
        return f"{self.lo!r} + {c} / {self.per_unit!r}"

    def encode(self, value: Any) -> int:
        """The code of a value; finite numbers are clamped into the range, NaN gives the NaN code."""
        return _field_functions(self)[0](value)

    def decode(self, code: int) -> Any:
        """The value of a valid code (no range check; see `TeamMessageDecoder`)."""
        return _field_functions(self)[1](code)

    def describe(self) -> dict:
        d: dict[str, Any] = {"name": self.name, "kind": _KIND_NAMES[self.kind], "bits": self.bits}
        if self.kind in (_LINEAR, _ANGLE, _LOG):
            d.update(minimum=self.lo, maximum=self.hi, codes=self.max_code + 1, nan_code=self.nan_code)
            if self.kind == _LOG:
                d["ratio_per_code"] = math.exp(self.per_unit)
            else:
                d["step"] = 1.0 / self.per_unit
        elif self.kind == _INT:
            d.update(minimum=int(self.lo), maximum=int(self.hi))
        elif self.kind == _CHOICE:
            d["options"] = list(self.options)
        if self.unit:
            d["unit"] = self.unit
        if self.doc:
            d["description"] = self.doc
        return d


def _bits_for(highest_code: int) -> int:
    return max(1, highest_code.bit_length())


def linear(name: str, lo: float, hi: float, step: float, unit: str = "", doc: str = "") -> Field:
    """Uniform steps from lo to hi; the all-ones code is NaN."""
    max_code = round((hi - lo) / step)
    bits = _bits_for(max_code + 1)
    return Field(name, _LINEAR, bits, lo, hi, 1.0 / step, max_code, (1 << bits) - 1, unit=unit, doc=doc)


def angle(name: str, bits: int, unit: str = "rad", doc: str = "") -> Field:
    """An angle wrapped to [-pi, pi): 2**bits - 1 equal steps round the circle, the all-ones code is NaN."""
    steps = (1 << bits) - 1
    return Field(name, _ANGLE, bits, -math.pi, math.pi, steps / (2 * math.pi), steps - 1, steps, unit=unit, doc=doc)


def log_scale(name: str, lo: float, hi: float, bits: int, unit: str = "", doc: str = "") -> Field:
    """Geometric steps from lo to hi (for standard deviations); the all-ones code is NaN."""
    max_code = (1 << bits) - 2
    return Field(name, _LOG, bits, lo, hi, math.log(hi / lo) / max_code, max_code, (1 << bits) - 1, unit=unit, doc=doc)


def integer(name: str, bits: int, lo: int, hi: int, unit: str = "", doc: str = "") -> Field:
    """An integer stored as is; codes outside lo..hi are out of range."""
    return Field(name, _INT, bits, lo, hi, 1.0, hi, -1, unit=unit, doc=doc)


def choice(name: str, bits: int, options: tuple[str, ...], doc: str = "") -> Field:
    """One of a fixed list of names, stored as its index."""
    assert len(options) <= (1 << bits)
    return Field(name, _CHOICE, bits, 0, len(options) - 1, 1.0, len(options) - 1, -1, options=options, doc=doc)


def flag(name: str, doc: str = "") -> Field:
    return Field(name, _FLAG, 1, 0, 1, 1.0, 1, -1, doc=doc)


_GENERATED_NAMESPACE = {"_log": math.log, "_exp": math.exp, "_inf": math.inf, "EncodeError": EncodeError}


def _compile(source: str, ns: dict[str, Any], name: str) -> Any:
    scope = dict(_GENERATED_NAMESPACE)
    scope.update(ns)
    exec(compile(source, f"<teamcomm.message {name}>", "exec"), scope)  # noqa: S102 - generated from Field definitions
    return scope[name]


@lru_cache(maxsize=None)
def _field_functions(f: Field) -> tuple[Any, Any]:
    ns: dict[str, Any] = {}
    enc = "def encode_one(v):\n" + "".join(f"    {line}\n" for line in f.encode_lines("v", "c", ns)) + "    return c\n"
    dec = f"def decode_one(c):\n    return {f.decode_expr('c', ns)}\n"
    return _compile(enc, ns, "encode_one"), _compile(dec, ns, "decode_one")


@dataclass(frozen=True)
class Section:
    name: str
    fields: tuple[Field, ...]
    repeat: str  # "1", "if ball_present", "opponent_count times"
    doc: str = ""

    @cached_property
    def bits(self) -> int:
        return sum(f.bits for f in self.fields)

    def index(self, name: str) -> int:
        for i, f in enumerate(self.fields):
            if f.name == name:
                return i
        raise KeyError(name)


FIELD_RANGE_MM = 5000.0
"""mm: positions are sent within +-5 m of the centre spot (the carpet ends at 3.7 m); beyond clamp."""

HEADER = Section(
    "header",
    (
        choice("team", 2, TEAMS, "sender's team colour"),
        integer("player", 3, 1, MAX_PLAYER, doc="sender's player number"),
        integer("sequence", 32, 1, (1 << 32) - 1, doc="sender's message counter, 1 for its first message"),
        integer("tick", 28, 0, (1 << 28) - 1, "tick", "simulation tick at which the message was sent"),
        linear("send_time", 0.0, ((1 << 28) - 2) / 1000.0, 0.001, "s", "simulated send time"),
        choice("role", 4, ROLES, "sender's role"),
        flag("fallen", "sender lies on the ground"),
        flag("penalized", "sender is penalized"),
        flag("ball_present", "a ball section follows"),
        integer("opponent_count", 3, 0, MAX_OPPONENTS, doc="number of opponent sections that follow"),
    ),
    "1",
    "identity, timing and flags",
)
POSE = Section(
    "pose",
    (
        linear("x", -FIELD_RANGE_MM, FIELD_RANGE_MM, 2.5, "mm", "sender pose x (field)"),
        linear("y", -FIELD_RANGE_MM, FIELD_RANGE_MM, 2.5, "mm", "sender pose y (field)"),
        angle("theta", 10, "rad", "sender heading"),
        log_scale("pose_sigma", 1.0, 20000.0, 8, "mm", "sender position standard deviation"),
    ),
    "1",
    "the sender's belief of its own pose",
)
BALL = Section(
    "ball",
    (
        linear("x", -FIELD_RANGE_MM, FIELD_RANGE_MM, 2.5, "mm", "ball field x"),
        linear("y", -FIELD_RANGE_MM, FIELD_RANGE_MM, 2.5, "mm", "ball field y"),
        linear("vx", -5000.0, 5000.0, 10.0, "mm/s", "ball velocity x"),
        linear("vy", -5000.0, 5000.0, 10.0, "mm/s", "ball velocity y"),
        log_scale("sigma_x", 1.0, 20000.0, 8, "mm", "standard deviation of x"),
        log_scale("sigma_y", 1.0, 20000.0, 8, "mm", "standard deviation of y"),
        linear("rho", -1.0, 1.0, 2.0 / 126, "", "correlation of x and y"),
        linear("age", 0.0, BALL_AGE_LIMIT, 0.1, "s", "time since the sender saw the ball"),
    ),
    "if ball_present",
    "the sender's ball estimate",
)
OPPONENT = Section(
    "opponent",
    (
        linear("x", -FIELD_RANGE_MM, FIELD_RANGE_MM, 5.0, "mm", "opponent field x"),
        linear("y", -FIELD_RANGE_MM, FIELD_RANGE_MM, 5.0, "mm", "opponent field y"),
        linear("vx", -3000.0, 3000.0, 25.0, "mm/s", "opponent velocity x"),
        linear("vy", -3000.0, 3000.0, 25.0, "mm/s", "opponent velocity y"),
        log_scale("sigma_x", 1.0, 20000.0, 7, "mm", "standard deviation of x"),
        log_scale("sigma_y", 1.0, 20000.0, 7, "mm", "standard deviation of y"),
        linear("rho", -1.0, 1.0, 2.0 / 62, "", "correlation of x and y"),
        log_scale("sigma_vx", 1.0, 10000.0, 6, "mm/s", "standard deviation of vx"),
        log_scale("sigma_vy", 1.0, 10000.0, 6, "mm/s", "standard deviation of vy"),
        linear("age", 0.0, OPPONENT_AGE_LIMIT, 0.1, "s", "time since the model was last updated"),
    ),
    "opponent_count times",
    "one of the sender's recently updated opponent models",
)
SECTIONS = (HEADER, POSE, BALL, OPPONENT)


class _SectionCodec:
    """Straight-line code generated from a section's fields.

    `pack(*values) -> int` gives the section's bits (values in field order: names for choices,
    ints, bools, floats); `unpack(bits) -> list | None` gives the values, or None when a code is
    out of range or NaN (then `_check` on the raw codes tells which).
    """

    def __init__(self, section: Section):
        ns: dict[str, Any] = {}
        args = [f"v{i}" for i in range(len(section.fields))]
        lines = [f"def pack({', '.join(args)}):"]
        for i, f in enumerate(section.fields):
            lines += [f"    {line}" for line in f.encode_lines(f"v{i}", f"c{i}", ns)]
        expr = "c0"
        for i, f in enumerate(section.fields[1:], start=1):
            expr = f"(({expr}) << {f.bits}) | c{i}"
        lines.append(f"    return {expr}")
        self.pack = _compile("\n".join(lines) + "\n", ns, "pack")

        lines = ["def unpack(a):"]
        for i in range(len(section.fields) - 1, -1, -1):
            f = section.fields[i]
            lines.append(f"    c{i} = a & {(1 << f.bits) - 1}")
            if i:
                lines.append(f"    a >>= {f.bits}")
        checks = [e for i, f in enumerate(section.fields) if (e := f.invalid_expr(f"c{i}"))]
        if checks:
            lines.append(f"    if {' or '.join(checks)}:")
            lines.append("        return None")
        values = ", ".join(f.decode_expr(f"c{i}", ns) for i, f in enumerate(section.fields))
        lines.append(f"    return [{values}]")
        self.unpack = _compile("\n".join(lines) + "\n", ns, "unpack")
        self.bits = section.bits
        self.mask = (1 << section.bits) - 1


_HEADER_CODEC, _POSE_CODEC, _BALL_CODEC, _OPPONENT_CODEC = (_SectionCodec(s) for s in SECTIONS)

_H_TEAM, _H_PLAYER, _H_SEQ, _H_TICK, _H_TIME, _H_ROLE, _H_FALLEN, _H_PEN, _H_BALL, _H_NOPP = range(10)
_HEADER_BYTES = (HEADER.bits + 7) // 8
MIN_MESSAGE_BYTES = PREFIX_BYTES + (HEADER.bits + POSE.bits + 7) // 8 + CRC_BYTES


def body_bits(ball_present: bool, opponent_count: int) -> int:
    return HEADER.bits + POSE.bits + (BALL.bits if ball_present else 0) + opponent_count * OPPONENT.bits


def message_size(ball_present: bool, opponent_count: int) -> int:
    """Bytes of a message with these sections."""
    return PREFIX_BYTES + (body_bits(ball_present, opponent_count) + 7) // 8 + CRC_BYTES


assert message_size(True, MAX_OPPONENTS) <= MAX_MESSAGE_BYTES, "the largest message must fit the SPL limit"

_SEND_TIME = HEADER.fields[_H_TIME]


def send_time_ms(sim_time: float) -> int:
    """The send time exactly as it goes on the wire, in integer milliseconds."""
    return _SEND_TIME.encode(sim_time) if sim_time == sim_time else 0


# ---- packing -------------------------------------------------------------------------------------
def pack_codes(sections: list[tuple[Section, list[int]]]) -> bytes:
    """Magic, version, the codes packed in order, zero padding, CRC. No range checks (for tools/tests)."""
    acc = 0
    nbits = 0
    for section, codes in sections:
        for f, c in zip(section.fields, codes):
            acc = (acc << f.bits) | (c & ((1 << f.bits) - 1))
        nbits += section.bits
    pad = (-nbits) % 8
    body = (acc << pad).to_bytes((nbits + pad) // 8, "big")
    head = MAGIC + bytes((VERSION,)) + body
    return head + zlib.crc32(head).to_bytes(4, "little")


def with_crc(data: bytes) -> bytes:
    """`data` with its last four bytes replaced by the CRC of the rest (for crafting test input)."""
    head = bytes(data[:-CRC_BYTES])
    return head + zlib.crc32(head).to_bytes(4, "little")


def _extract(value: int, total_bits: int, offset: int, section: Section) -> list[int]:
    """Codes of one section starting `offset` bits into a body of `total_bits`."""
    bits = section.bits
    v = (value >> (total_bits - offset - bits)) & ((1 << bits) - 1)
    codes = [0] * len(section.fields)
    for i in range(len(section.fields) - 1, -1, -1):
        b = section.fields[i].bits
        codes[i] = v & ((1 << b) - 1)
        v >>= b
    return codes


def unpack_codes(data: bytes) -> list[tuple[Section, list[int]]]:
    """The raw codes of every section (no checks beyond what is needed to find the sections)."""
    body = bytes(data[PREFIX_BYTES:-CRC_BYTES])
    total = len(body) * 8
    value = int.from_bytes(body, "big")
    header = _extract(value, total, 0, HEADER)
    out = [(HEADER, header), (POSE, _extract(value, total, HEADER.bits, POSE))]
    offset = HEADER.bits + POSE.bits
    if header[_H_BALL]:
        out.append((BALL, _extract(value, total, offset, BALL)))
        offset += BALL.bits
    for _ in range(header[_H_NOPP]):
        out.append((OPPONENT, _extract(value, total, offset, OPPONENT)))
        offset += OPPONENT.bits
    return out


# ---- encoder -------------------------------------------------------------------------------------
_isfinite = math.isfinite


def _finite(a: float, b: float, c: float, d: float, e: float) -> bool:
    return _isfinite(a) and _isfinite(b) and _isfinite(c) and _isfinite(d) and _isfinite(e)


def _cov2(cxx: float, cxy: float, cyy: float) -> tuple[float, float, float]:
    """Standard deviations and correlation of a 2x2 covariance (NaN/negative variances: very uncertain)."""
    big = 1e9
    sx = math.sqrt(cxx) if math.isfinite(cxx) and cxx > 0 else (0.0 if cxx == 0 else big)
    sy = math.sqrt(cyy) if math.isfinite(cyy) and cyy > 0 else (0.0 if cyy == 0 else big)
    if sx > 0 and sy > 0 and sx < big and sy < big and math.isfinite(cxy):
        rho = max(-1.0, min(1.0, cxy / (sx * sy)))
    else:
        rho = 0.0
    return sx, sy, rho


def _sigma(variance: float) -> float:
    if math.isfinite(variance) and variance >= 0:
        return math.sqrt(variance)
    return 1e9


def encode(out: TeamMessageOut, team: str, player: int, sequence: int, tick: int, sim_time: float) -> bytes:
    """The wire bytes of what `out` says, sent by `team`/`player` as message `sequence` at `tick`.

    Finite values outside a field's range are clamped. A ball with a non-finite value, or older
    than `BALL_AGE_LIMIT`, is left out; so are opponents with a non-finite state or older than
    `OPPONENT_AGE_LIMIT` (the youngest `MAX_OPPONENTS` are kept). Non-finite covariances are sent
    as "very uncertain". Raises `EncodeError` for a non-finite pose or send time, an unknown team,
    or a player, sequence number or tick outside its range.
    """
    if not (_isfinite(out.x) and _isfinite(out.y) and _isfinite(out.theta) and _isfinite(sim_time)):
        raise EncodeError("pose or send time is not finite")
    role = out.role if out.role in _ROLE_SET else "other"
    ball_present = _finite(out.ball_x, out.ball_y, out.ball_vx, out.ball_vy, out.ball_age) and out.ball_age <= BALL_AGE_LIMIT
    opponents = [o for o in out.opponents if _finite(o.x, o.y, o.vx, o.vy, o.age) and o.age <= OPPONENT_AGE_LIMIT]
    if len(opponents) > MAX_OPPONENTS:
        opponents = sorted(opponents, key=lambda o: o.age)[:MAX_OPPONENTS]
    acc = _HEADER_CODEC.pack(
        team, player, sequence, tick, sim_time, role, out.fallen, out.penalized, ball_present, len(opponents)
    )
    sigma = out.pose_sigma if out.pose_sigma == out.pose_sigma else 1e9
    acc = (acc << _POSE_CODEC.bits) | _POSE_CODEC.pack(out.x, out.y, out.theta, sigma)
    nbits = _HEADER_CODEC.bits + _POSE_CODEC.bits
    if ball_present:
        c = out.ball_covariance
        if len(c) >= 4:
            sx, sy, rho = _cov2(c[0], 0.5 * (c[1] + c[2]), c[3])
        else:
            sx, sy, rho = 1e9, 1e9, 0.0
        acc = (acc << _BALL_CODEC.bits) | _BALL_CODEC.pack(
            out.ball_x, out.ball_y, out.ball_vx, out.ball_vy, sx, sy, rho, out.ball_age
        )
        nbits += _BALL_CODEC.bits
    pack_opponent = _OPPONENT_CODEC.pack
    obits = _OPPONENT_CODEC.bits
    for o in opponents:
        c = o.covariance
        if len(c) >= 16:
            sx, sy, rho = _cov2(c[0], 0.5 * (c[1] + c[4]), c[5])
            svx, svy = _sigma(c[10]), _sigma(c[15])
        else:
            sx, sy, rho, svx, svy = 1e9, 1e9, 0.0, 1e9, 1e9
        acc = (acc << obits) | pack_opponent(o.x, o.y, o.vx, o.vy, sx, sy, rho, svx, svy, o.age)
        nbits += obits
    pad = (-nbits) % 8
    head = _PREFIX + (acc << pad).to_bytes((nbits + pad) >> 3, "big")
    return head + zlib.crc32(head).to_bytes(4, "little")


_ROLE_SET = frozenset(ROLES)
_PREFIX = MAGIC + bytes((VERSION,))


# ---- decoder -------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Peek:
    """The header fields a receiver needs before decoding (to compute the radio's fate)."""

    team: str
    player: int
    sequence: int
    tick: int
    send_time_ms: int


class _Reject(Exception):
    def __init__(self, reason: RejectReason):
        self.reason = reason


def _check_prefix(data: bytes) -> None:
    n = len(data)
    if n < PREFIX_BYTES:
        raise _Reject(RejectReason.WRONG_SIZE)
    if data[:2] != MAGIC:
        raise _Reject(RejectReason.WRONG_MAGIC)
    if data[2] != VERSION:
        raise _Reject(RejectReason.WRONG_VERSION)
    if n < MIN_MESSAGE_BYTES or n > MAX_MESSAGE_BYTES:
        raise _Reject(RejectReason.WRONG_SIZE)
    if zlib.crc32(data[:-CRC_BYTES]) != int.from_bytes(data[-CRC_BYTES:], "little"):
        raise _Reject(RejectReason.BAD_CRC)


def _check(section: Section, codes: list[int]) -> None:
    """Out-of-range before NaN: a message with both is reported as out of range."""
    nan = False
    for f, c in zip(section.fields, codes):
        if c > f.max_code or c < f.lo and f.kind == _INT:
            if c == f.nan_code:
                nan = True
            else:
                raise _Reject(RejectReason.OUT_OF_RANGE)
    if nan:
        raise _Reject(RejectReason.NAN_VALUE)


def peek(data: bytes) -> Peek | RejectReason:
    """Check magic, version, size bounds and CRC, then read the header's identity and timing."""
    try:
        data = bytes(data)
        _check_prefix(data)
        v = int.from_bytes(data[PREFIX_BYTES : PREFIX_BYTES + _HEADER_BYTES], "big") >> (_HEADER_BYTES * 8 - HEADER.bits)
        codes = _extract(v, HEADER.bits, 0, HEADER)
        _check(HEADER, codes)
        return Peek(TEAMS[codes[_H_TEAM]], codes[_H_PLAYER], codes[_H_SEQ], codes[_H_TICK], codes[_H_TIME])
    except _Reject as r:
        return r.reason
    except Exception:  # noqa: BLE001 - a malformed message must never raise
        return RejectReason.WRONG_SIZE


def received_copy(msg: TeamMessageIn, received_time: float) -> TeamMessageIn:
    """A copy of a decoded message (its lists and opponents too) received at `received_time`:
    what `decode_unchecked(data, received_time)` gives for the bytes `msg` was decoded from."""
    return _replace(
        msg,
        received_time=received_time,
        ball_covariance=list(msg.ball_covariance),
        opponents=[_replace(o, covariance=list(o.covariance)) for o in msg.opponents],
    )


def _section_values(codec: _SectionCodec, section: Section, value: int, total: int, offset: int) -> list[Any]:
    values = codec.unpack((value >> (total - offset - codec.bits)) & codec.mask)
    if values is None:
        _check(section, _extract(value, total, offset, section))
        raise _Reject(RejectReason.OUT_OF_RANGE)  # not reached: _check raises for an invalid code
    return values


def decode_unchecked(data: bytes, received_time: float = 0.0) -> tuple[TeamMessageIn, str]:
    """The message and its sender's team, without per-sender checks; raises `_Reject` (or, for
    input that is not bytes, anything) on malformed input. Use `TeamMessageDecoder`."""
    data = bytes(data)
    _check_prefix(data)
    n = len(data)
    body = data[PREFIX_BYTES:-CRC_BYTES]
    total = len(body) << 3
    value = int.from_bytes(body, "big")
    h = _section_values(_HEADER_CODEC, HEADER, value, total, 0)
    ball_present = h[_H_BALL]
    count = h[_H_NOPP]
    used = body_bits(ball_present, count)
    if n != PREFIX_BYTES + ((used + 7) >> 3) + CRC_BYTES:
        raise _Reject(RejectReason.WRONG_SIZE)
    if value & ((1 << (total - used)) - 1):
        raise _Reject(RejectReason.OUT_OF_RANGE)
    offset = _HEADER_CODEC.bits
    p = _section_values(_POSE_CODEC, POSE, value, total, offset)
    offset += _POSE_CODEC.bits
    msg = TeamMessageIn(
        player=h[_H_PLAYER],
        sequence=h[_H_SEQ],
        sent_time=h[_H_TIME],
        received_time=received_time,
        x=p[0],
        y=p[1],
        theta=p[2],
        pose_sigma=p[3],
        role=h[_H_ROLE],
        fallen=h[_H_FALLEN],
        penalized=h[_H_PEN],
    )
    if ball_present:
        b = _section_values(_BALL_CODEC, BALL, value, total, offset)
        offset += _BALL_CODEC.bits
        sx, sy = b[4], b[5]
        cxy = b[6] * sx * sy
        msg.ball_x, msg.ball_y, msg.ball_vx, msg.ball_vy = b[0], b[1], b[2], b[3]
        msg.ball_covariance = [sx * sx, cxy, cxy, sy * sy]
        msg.ball_age = b[7]
    else:
        msg.ball_age = BALL_AGE_NEVER
    opponents = []
    for _ in range(count):
        o = _section_values(_OPPONENT_CODEC, OPPONENT, value, total, offset)
        offset += _OPPONENT_CODEC.bits
        sx, sy = o[4], o[5]
        cxy = o[6] * sx * sy
        opponents.append(
            TrackedRobot(
                x=o[0],
                y=o[1],
                vx=o[2],
                vy=o[3],
                covariance=[sx * sx, cxy, 0.0, 0.0, cxy, sy * sy, 0.0, 0.0, 0.0, 0.0, o[7] * o[7], 0.0, 0.0, 0.0, 0.0, o[8] * o[8]],
                age=o[9],
            )
        )
    msg.opponents = opponents
    return msg, h[_H_TEAM]


@dataclass(frozen=True, slots=True)
class Inspection:
    """What a receiver learns from a message's bytes before the radio sees it: its header (`peek`)
    and its body (`decode_unchecked` with receive time 0), or why either was refused."""

    peek: Peek | RejectReason
    body_reject: RejectReason | None
    """None when the body decoded (then `message` and `team` hold it)"""
    message: TeamMessageIn | None
    team: str


def inspect(data: bytes) -> Inspection:
    """`peek`, then (when the header passes) `decode_unchecked`; never raises. A pure function of
    the bytes: receivers of the same bytes in one process may share the result (never hand its
    message on; `received_copy` gives each receiver its own)."""
    pk = peek(data)
    if not isinstance(pk, Peek):
        return Inspection(pk, None, None, "")
    try:
        msg, team = decode_unchecked(data)
    except _Reject as r:
        return Inspection(pk, r.reason, None, "")
    except Exception:  # noqa: BLE001 - a malformed message must never raise
        return Inspection(pk, RejectReason.OUT_OF_RANGE, None, "")
    return Inspection(pk, None, msg, team)


@dataclass(slots=True)
class _SenderState:
    sequence: int
    send_time_ms: int


class TeamMessageDecoder:
    """Decodes team messages for one receiver, keeping per-sender sequence state and reject counts.

    A sequence number at or below the last accepted one from the same sender is rejected
    (`DUPLICATE_SEQUENCE` when equal, `STALE_SEQUENCE` when lower), unless its send time is later
    than the last accepted one's: then the sender has restarted and its state starts over.
    """

    def __init__(self, team: str):
        self.team = team
        self.accepted = 0
        self.rejected: Counter[RejectReason] = Counter()
        self._senders: dict[tuple[str, int], _SenderState] = {}

    def decode(
        self, data: bytes, key_team: str, key_player: int, received_time: float = 0.0
    ) -> tuple[TeamMessageIn | None, RejectReason | None]:
        """(message, None) when accepted, (None, reason) when rejected. Never raises."""
        try:
            msg, team = decode_unchecked(data, received_time)
        except _Reject as r:
            self.rejected[r.reason] += 1
            return None, r.reason
        except Exception:  # noqa: BLE001 - a malformed message must never raise
            self.rejected[RejectReason.OUT_OF_RANGE] += 1
            return None, RejectReason.OUT_OF_RANGE
        return self.accept(msg, team, key_team, key_player)

    def accept(
        self, msg: TeamMessageIn, team: str, key_team: str, key_player: int
    ) -> tuple[TeamMessageIn | None, RejectReason | None]:
        """`decode`'s per-sender checks of a message `decode_unchecked` gave (with its sender's team)."""
        try:
            if team != key_team or msg.player != key_player:
                raise _Reject(RejectReason.SENDER_MISMATCH)
            if team != self.team:
                raise _Reject(RejectReason.WRONG_TEAM)
            t_ms = round(msg.sent_time * 1000.0)
            state = self._senders.get((team, msg.player))
            if state is not None and msg.sequence <= state.sequence and t_ms <= state.send_time_ms:
                raise _Reject(
                    RejectReason.DUPLICATE_SEQUENCE if msg.sequence == state.sequence else RejectReason.STALE_SEQUENCE
                )
            self._senders[(team, msg.player)] = _SenderState(msg.sequence, t_ms)
        except _Reject as r:
            self.rejected[r.reason] += 1
            return None, r.reason
        except Exception:  # noqa: BLE001 - a malformed message must never raise
            self.rejected[RejectReason.OUT_OF_RANGE] += 1
            return None, RejectReason.OUT_OF_RANGE
        self.accepted += 1
        return msg, None

    def reject(self, reason: RejectReason) -> None:
        """Count a rejection decided outside the decoder (e.g. an unparsable key)."""
        self.rejected[reason] += 1

    def counts(self) -> dict[str, int]:
        return {"accepted": self.accepted, **{r.value: n for r, n in sorted(self.rejected.items())}}


# ---- schema --------------------------------------------------------------------------------------
def message_schema() -> dict:
    """A JSON-schema-like description of the wire format (for logs and documentation)."""
    return {
        "title": "TeamMessage",
        "description": " ".join(__doc__.split("\n\n")[0].split()),
        "magic": MAGIC.decode(),
        "version": VERSION,
        "max_bytes": MAX_MESSAGE_BYTES,
        "min_bytes": MIN_MESSAGE_BYTES,
        "layout": "magic (2 bytes) | version (1 byte) | body: fields packed MSB first, zero-padded to a byte | CRC-32 of all preceding bytes (zlib polynomial, 4 bytes little-endian)",
        "sections": [
            {"name": s.name, "repeat": s.repeat, "bits": s.bits, "description": s.doc, "fields": [f.describe() for f in s.fields]}
            for s in SECTIONS
        ],
        "reject_reasons": [r.value for r in RejectReason],
    }


def message_schema_json() -> str:
    return json.dumps(message_schema(), sort_keys=True)
