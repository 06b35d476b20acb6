"""`spl replay LOG`: run a recorded agent log back through the robot's logic.

The log replay interface fills memory from the log, tick by tick, with what the environment
interface wrote during the match (frame info, sensor readings, game state, team messages) and,
by default, the percepts (ball, goals, field features, robots) — the report's "a log of percepts
alone regenerates the rest". The configured modules then run exactly as in the match. With the
configuration of the recording (read from the log's metadata) the regenerated commands must equal
the recorded ones; with another configuration (`--world-model ukf`, ...) the differences show
what the change does. `--from images` re-runs vision too, from camera images logged at every
frame (`spl match --log-images 1 --log-raw-images`).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field

from agent.config import INTERFACE_BLOCKS, AgentConfig
from agent.memory.blocks import (
    BallPercept,
    FieldFeaturePercept,
    FrameInfo,
    GoalPercept,
    MotionCommand,
    RobotIdentity,
    RobotPercept,
)
from agent.memory.vision_blocks import CameraImage
from agent.interfaces.log_view import AgentLog, LogPolicy, MotionCommandDigests, command_digest
from agent.parameters import ParameterError, provider_groups
from agent.runtime import AgentRuntime
from logs.reader import LogError, LogFile
from logs.recorder import Recorder
from spl.cliutil import ArgumentParser, fail
from spl.records import RecordError, to_dict

PERCEPT_BLOCKS = (BallPercept, GoalPercept, FieldFeaturePercept, RobotPercept)


@dataclass
class ReplayReport:
    ticks: int = 0
    compared: int = 0
    identical: int = 0
    first_difference: dict = field(default_factory=dict)
    modules: list[str] = field(default_factory=list)
    source: str = "percepts"
    damage: list[str] = field(default_factory=list)
    """What the reader stepped over (corrupt chunks, a truncation); warned about as it happened."""

    def as_dict(self) -> dict:
        return {"ticks": self.ticks, "commands_compared": self.compared, "commands_identical": self.identical,
                "first_difference": self.first_difference, "modules": self.modules, "source": self.source, "damage": self.damage}


def _diff(a: dict, b: dict, tol: float = 0.0) -> dict:
    out = {}
    for k in a:
        x, y = a[k], b.get(k)
        if isinstance(x, list) and isinstance(y, list) and len(x) == len(y) and all(isinstance(v, (int, float)) for v in x + y):
            worst = max((abs(p - q) for p, q in zip(x, y)), default=0.0)
            if worst > tol:
                out[k] = f"max difference {worst:.6g}"
        elif x != y and not (isinstance(x, (int, float)) and isinstance(y, (int, float)) and abs(x - y) <= tol):
            out[k] = {"recorded": y, "replayed": x}
    return out


class _Commands:
    """Compares replayed commands with the recorded ones tick by tick: by digest (a log has one
    for every tick, in batches that may come after the ticks they cover), and by the full command
    where one was logged (a log without digests is compared on its full commands only)."""

    def __init__(self, report: ReplayReport) -> None:
        self.report = report
        self.digests: dict[int, int] = {}
        self.full: dict[int, dict] = {}
        self.done: dict[int, tuple[int, dict]] = {}
        self.any_digest = False

    def recorded_command(self, cmd: dict) -> None:
        self.full[int(cmd.get("tick", -1))] = cmd

    def recorded_digests(self, batch: MotionCommandDigests) -> None:
        self.any_digest = True
        for i, d in enumerate(batch.digests):
            self.digests[batch.first_tick + i] = d
        for tick in [t for t in self.done if t in self.digests]:
            self._compare(tick)

    def replayed(self, cmd: MotionCommand) -> None:
        self.done[cmd.tick] = (command_digest(cmd), to_dict(cmd))
        if cmd.tick in self.digests or (not self.any_digest and cmd.tick in self.full):
            self._compare(cmd.tick)

    def _compare(self, tick: int) -> None:
        digest, cmd = self.done.pop(tick)
        recorded = self.digests.pop(tick, None)
        full = self.full.pop(tick, None)
        r = self.report
        r.compared += 1
        same = digest == recorded if recorded is not None else not _diff(cmd, full)
        if same:
            r.identical += 1
        elif not r.first_difference:
            fields = _diff(cmd, full) if full is not None else {"replayed": cmd, "recorded": "another command (its digest differs)"}
            r.first_difference = {"tick": tick, "fields": fields}
        for t in [t for t in self.full if t < tick]:
            del self.full[t]

    def finish(self) -> None:
        """Ticks still waiting: compared on their full command when the log has no digests."""
        for tick in sorted(self.done):
            if tick in self.digests or (not self.any_digest and tick in self.full):
                self._compare(tick)


def replay(path: str, source: str = "percepts", overrides: dict | None = None, out: str | None = None,
           params: list[str] | None = None, recorded_parameters: bool = True) -> ReplayReport:
    """Run a log through the logic; every tick's command is compared with the recorded one (its
    digest, logged for every tick, and the full command where it was logged). The modules get the
    parameters the log recorded (unless `recorded_parameters` is False: then the default files),
    then `params` (`Module.key=value` items)."""
    log = LogFile(path).read_headers()
    metadata = log.metadata
    meta = metadata.get("match", {})
    if "team" not in meta:
        raise LogError(f"{path}: not an agent log (no team in its metadata)")
    identity = RobotIdentity(team=meta["team"], player=int(meta["player"]), team_number=1 if meta["team"] == "blue" else 2)
    overrides = overrides or {}
    config = AgentConfig(
        perception=overrides.get("perception", meta.get("perception", "oracle")),
        world_model=overrides.get("world_model", meta.get("world_model", "simple")),
        motion=overrides.get("motion", meta.get("motion", "engine")),
        behaviour=overrides.get("behaviour", meta.get("behaviour", "basic")),
        params=list(params or []),
        recorded=metadata.get("parameters") if recorded_parameters else None,
        recorded_from=path,
    )
    seed = int(meta.get("seed", 0))
    if source == "percepts":
        inputs = tuple(b for b in INTERFACE_BLOCKS if b is not CameraImage) + PERCEPT_BLOCKS
    elif source == "images":
        if log.topic("CameraImage") not in log.scan().channels:
            raise LogError(f"{path}: no raw camera images to replay vision from (record with --log-images 1 --log-raw-images)")
        inputs = INTERFACE_BLOCKS
        if config.perception != "vision":
            config.perception = "vision"
    else:
        raise ValueError(f"unknown replay source {source!r} (percepts or images)")
    input_names = {b.__name__ for b in inputs}
    runtime = AgentRuntime(identity, config, seed, interface_blocks=inputs)
    recorder = None
    sink = None
    if out:
        recorder = Recorder(out, prefix=log.prefix, metadata={**meta, "replay_of": path, "replay_source": source})
        recorder.add_metadata("modules", {"order": ",".join(runtime.module_names())})
        for record_name, data in runtime.parameter_metadata().items():
            recorder.add_metadata(record_name, data)
        sink = AgentLog(recorder, identity, LogPolicy.everything())
        runtime.recorder = sink
    report = ReplayReport(modules=runtime.module_names(), source=source)
    mem = runtime.memory
    commands = _Commands(report)
    pending = False

    def finish_tick() -> None:
        runtime.step()
        if sink is not None:
            sink.frame_done(mem)
        report.ticks += 1
        commands.replayed(mem.get(MotionCommand))

    try:
        for m in log.messages():
            name = m.block
            if name == "FrameInfo":
                if pending:
                    finish_tick()
                pending = True
            if name == "MotionCommand":
                commands.recorded_command(to_dict(m.record()))
                continue
            if name == "MotionCommandDigests":
                commands.recorded_digests(m.record())
                continue
            if name in input_names and name != "RobotIdentity":
                try:
                    block = m.record()
                except RecordError as exc:
                    raise LogError(f"{path}: bad {name} at {m.sim_time:.3f}s ({exc})") from None
                if source == "images" and name == "CameraImage" and not block.data:
                    continue
                mem.set(block)
        if pending:
            finish_tick()
        commands.finish()
    finally:
        if sink is not None:
            sink.close()
    if log.damage:
        report.damage = [d.text for d in log.damage]
    return report


def command(argv: list[str]) -> int:
    p = ArgumentParser(prog="spl replay", description="Run a recorded agent log back through the robot's logic.")
    p.add_argument("log", help="an agent's MCAP file (runs/<match>/<team>-<player>.mcap)")
    p.add_argument("--from", dest="source", choices=("percepts", "images"), default="percepts",
                   help="feed the logged percepts (default), or the logged raw camera images (needs --log-images 1 --log-raw-images)")
    groups = provider_groups()
    p.add_argument("--world-model", choices=sorted(groups["world_model"].sets), default=None, help="replay with another world model")
    p.add_argument("--motion", choices=sorted(groups["motion"].sets), default=None, help="replay with another motion provider set")
    p.add_argument("--behaviour", choices=sorted(groups["behaviour"].sets), default=None, help="replay with another behaviour")
    p.add_argument("--param", action="append", default=[], metavar="MODULE.NAME=VALUE",
                   help="override a module parameter on top of the recorded ones (repeatable)")
    p.add_argument("--default-parameters", action="store_true",
                   help="run with the default parameter files instead of the parameters recorded in the log")
    p.add_argument("--out", default=None, help="write the regenerated blocks to this MCAP file")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    overrides = {k: v for k, v in (("world_model", args.world_model), ("motion", args.motion), ("behaviour", args.behaviour)) if v}
    try:
        report = replay(args.log, args.source, overrides, args.out, args.param, not args.default_parameters)
    except ParameterError as exc:
        return fail("spl replay", str(exc))
    except LogError as exc:
        return fail("spl replay", str(exc), code=1)
    except ValueError as exc:
        return fail("spl replay", str(exc))
    d = report.as_dict()
    if args.json:
        print(json.dumps(d, indent=1))
    else:
        print(f"replayed {d['ticks']} ticks through {', '.join(d['modules'])} (from {d['source']})")
        print(f"  motion commands identical to the recording: {d['commands_identical']} of {d['commands_compared']}")
        if d["first_difference"]:
            print(f"  first difference at tick {d['first_difference']['tick']}: {json.dumps(d['first_difference']['fields'])[:300]}", file=sys.stdout)
    return 0
