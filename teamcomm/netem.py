"""Radio configurations from a TOML file (`--netem FILE`) and from command-line options.

File format (see teamcomm/README.md for more examples):

    [default]                 # every link (sender -> receiver)
    loss = 0.1                # independent loss probability
    delay_ms = 20             # mean delay, simulated time
    jitter_ms = 5             # standard deviation of the delay
    burst = "burst"           # a preset name, or a table (see below), or false
    duplicate = 0.01
    reorder = 0.02            # held back by reorder_ms (default 300) so later messages overtake it
    corrupt = 0.001           # flips corrupt_bits (default 1) bits of a delivered copy
    # [default.burst]         # a Gilbert-Elliott model instead of a preset
    # p_good_to_bad = 0.05
    # p_bad_to_good = 0.2
    # loss_good = 0.0
    # loss_bad = 0.9

    [[link]]                  # overrides on matching links, in file order (later wins)
    from = "blue/1"           # robot pattern(s): "blue/1", "blue/*", ["blue/1", "blue/2"], "*"
    to = "blue/*"
    start_s = 30              # optional window of send time, [start_s, end_s)
    end_s = 45
    loss = 0.8

    [[partition]]             # robots in different groups cannot hear each other
    start_s = 60
    end_s = 90
    groups = [["blue/1", "blue/2"], ["blue/3", "blue/4"]]

Command-line options (`add_radio_arguments`) override the file's `[default]`: `--loss P`,
`--burst [PRESET]`, `--delay-ms MS`, `--jitter-ms MS`.
"""

from __future__ import annotations

import argparse
import math
import tomllib
from pathlib import Path
from typing import Any

from teamcomm.radio import BURST_PRESETS, LINK_SETTINGS, GilbertElliott, LinkImpairment, LinkRule, Partition, RadioConfig


class NetemError(ValueError):
    """A netem file or option that does not describe a radio."""


_BURST_KEYS = ("p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad")
_TOP_KEYS = ("default", "link", "partition")
_WINDOW_KEYS = ("from", "to", "start_s", "end_s")


def burst_model(value: Any, where: str = "burst") -> GilbertElliott | None:
    """A preset name, a table of Gilbert-Elliott parameters, or false/"none" for no burst model."""
    if value is False or value is None or value == "none":
        return None
    if isinstance(value, GilbertElliott):
        return value
    if isinstance(value, str):
        try:
            return BURST_PRESETS[value]
        except KeyError:
            raise NetemError(f"{where}: unknown burst preset {value!r} (choose from {', '.join(BURST_PRESETS)})") from None
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(_BURST_KEYS))
        if unknown:
            raise NetemError(f"{where}: unknown key(s) {unknown} (known: {', '.join(_BURST_KEYS)})")
        missing = [k for k in ("p_good_to_bad", "p_bad_to_good") if k not in value]
        if missing:
            raise NetemError(f"{where}: missing {', '.join(missing)}")
        model = GilbertElliott(**{k: value[k] for k in _BURST_KEYS if k in value})
        try:
            model.validate()
        except ValueError as exc:
            raise NetemError(f"{where}: {exc}") from None
        return model
    raise NetemError(f"{where}: expected a preset name, a table or false, got {value!r}")


def _settings(table: dict[str, Any], where: str, allowed_extra: tuple[str, ...] = ()) -> dict[str, Any]:
    unknown = sorted(k for k in table if k not in LINK_SETTINGS and k not in allowed_extra)
    if unknown:
        raise NetemError(f"{where}: unknown setting(s) {unknown} (known: {', '.join(LINK_SETTINGS)})")
    out = {k: v for k, v in table.items() if k in LINK_SETTINGS}
    if "burst" in out:
        out["burst"] = burst_model(out["burst"], f"{where}.burst")
    for k, v in out.items():
        if k in ("burst", "corrupt_bits"):
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise NetemError(f"{where}.{k}: expected a number, got {v!r}")
        out[k] = float(v)
    try:
        LinkImpairment(**out).validate()
    except (ValueError, TypeError) as exc:
        raise NetemError(f"{where}: {exc}") from None
    return out


def _time(table: dict[str, Any], key: str, default: float, where: str) -> float:
    v = table.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v or v < 0:
        raise NetemError(f"{where}.{key}: expected a time in seconds >= 0, got {v!r}")
    return float(v)


def netem_config(data: dict[str, Any], seed: int = 0, tick_ms: int = 10, source: str = "netem") -> RadioConfig:
    """A radio configuration from parsed TOML data."""
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise NetemError(f"{source}: unknown section(s) {unknown} (known: default, [[link]], [[partition]])")
    default_table = data.get("default", {})
    if not isinstance(default_table, dict):
        raise NetemError(f"{source}: [default] must be a table")
    default = LinkImpairment(**_settings(default_table, f"{source}: [default]"))
    rules = []
    links = data.get("link", [])
    if not isinstance(links, list):
        raise NetemError(f"{source}: links must be written [[link]]")
    for i, table in enumerate(links):
        where = f"{source}: [[link]] #{i + 1}"
        if not isinstance(table, dict):
            raise NetemError(f"{where}: must be a table")
        settings = _settings(table, where, _WINDOW_KEYS)
        start = _time(table, "start_s", 0.0, where)
        end = _time(table, "end_s", math.inf, where)
        try:
            rules.append(
                LinkRule(table.get("from", "*"), table.get("to", "*"), start, end, tuple(settings.items()))
            )
        except (ValueError, TypeError) as exc:
            raise NetemError(f"{where}: {exc}") from None
    partitions = []
    parts = data.get("partition", [])
    if not isinstance(parts, list):
        raise NetemError(f"{source}: partitions must be written [[partition]]")
    for i, table in enumerate(parts):
        where = f"{source}: [[partition]] #{i + 1}"
        if not isinstance(table, dict):
            raise NetemError(f"{where}: must be a table")
        extra = sorted(set(table) - {"start_s", "end_s", "groups"})
        if extra:
            raise NetemError(f"{where}: unknown key(s) {extra} (known: start_s, end_s, groups)")
        groups = table.get("groups")
        if not isinstance(groups, list) or not groups or not all(isinstance(g, (list, str)) for g in groups):
            raise NetemError(f"{where}: groups must be a list of robot lists, e.g. [[\"blue/1\"], [\"blue/2\"]]")
        try:
            partitions.append(
                Partition(_time(table, "start_s", 0.0, where), _time(table, "end_s", math.inf, where), tuple(groups))
            )
        except (ValueError, TypeError) as exc:
            raise NetemError(f"{where}: {exc}") from None
    try:
        return RadioConfig(seed=seed, default=default, rules=tuple(rules), partitions=tuple(partitions), tick_ms=tick_ms)
    except ValueError as exc:
        raise NetemError(f"{source}: {exc}") from None


def parse_netem(text: str, seed: int = 0, tick_ms: int = 10, source: str = "netem") -> RadioConfig:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise NetemError(f"{source}: not valid TOML ({exc})") from None
    return netem_config(data, seed, tick_ms, source)


def load_netem(path: str | Path, seed: int = 0, tick_ms: int = 10) -> RadioConfig:
    """Read a `--netem` file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise NetemError(f"--netem {path}: {exc.strerror or exc}") from None
    return parse_netem(text, seed, tick_ms, str(p))


def radio_config_from_options(
    seed: int = 0,
    *,
    loss: float | None = None,
    burst: str | bool | None = None,
    delay_ms: float | None = None,
    jitter_ms: float | None = None,
    netem: str | Path | None = None,
    tick_ms: int = 10,
) -> RadioConfig:
    """The radio for `spl match --loss P --burst [PRESET] --delay-ms MS --jitter-ms MS --netem FILE`.

    The file (if any) comes first; the options override its `[default]` settings. `burst=True`
    means the "burst" preset (~50 % average loss in bursts).
    """
    config = load_netem(netem, seed, tick_ms) if netem else RadioConfig(seed=seed, tick_ms=tick_ms)
    changes: dict[str, Any] = {}
    if loss is not None:
        changes["loss"] = loss
    if burst is not None and burst is not False:
        changes["burst"] = burst_model("burst" if burst is True else burst, "--burst")
    if delay_ms is not None:
        changes["delay_ms"] = delay_ms
    if jitter_ms is not None:
        changes["jitter_ms"] = jitter_ms
    if not changes:
        return config
    merged = {f: getattr(config.default, f) for f in LINK_SETTINGS}
    merged.update(changes)
    try:
        default = LinkImpairment(**merged)
        return RadioConfig(seed=seed, default=default, rules=config.rules, partitions=config.partitions, tick_ms=tick_ms)
    except (ValueError, TypeError) as exc:
        raise NetemError(f"radio options: {exc}") from None


def add_radio_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --loss, --burst, --delay-ms, --jitter-ms and --netem to a command's options."""
    g = parser.add_argument_group("team communication radio")
    g.add_argument("--loss", type=float, default=None, metavar="P", help="independent loss probability on every link (0..1)")
    g.add_argument(
        "--burst",
        nargs="?",
        const="burst",
        default=None,
        metavar="PRESET",
        help=f"bursty (Gilbert-Elliott) loss; preset {', '.join(BURST_PRESETS)} (default burst: ~50%% average loss)",
    )
    g.add_argument("--delay-ms", type=float, default=None, metavar="MS", help="mean team-message delay in simulated ms")
    g.add_argument("--jitter-ms", type=float, default=None, metavar="MS", help="standard deviation of the delay")
    g.add_argument("--netem", default=None, metavar="FILE", help="per-link radio schedule (TOML, see teamcomm/README.md)")


def radio_config_from_args(args: argparse.Namespace, seed: int = 0, tick_ms: int = 10) -> RadioConfig:
    return radio_config_from_options(
        seed,
        loss=args.loss,
        burst=args.burst,
        delay_ms=args.delay_ms,
        jitter_ms=args.jitter_ms,
        netem=args.netem,
        tick_ms=tick_ms,
    )
