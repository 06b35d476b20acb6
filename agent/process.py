"""`spl agent`: one robot's process: simulator interface + agent core + MCAP recording."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import traceback

from agent.config import MOTION_PROVIDERS, PERCEPTION_PROVIDERS, WORLD_MODEL_PROVIDERS, AgentConfig
from agent.framework.scheduler import SchedulerError
import numpy as np

from agent.interfaces.simulated_camera import SimulatedCamera
from agent.interfaces.simulator import SimulatorInterface, SimulatorLink
from agent.memory.blocks import RobotIdentity
from agent.runtime import AgentRuntime
from logs.recorder import Recorder, Shutdown, install_shutdown
from spl import __version__
from spl.bus import BusError, Endpoints, Keys, check_endpoint, check_match_id, open_session
from spl.cliutil import ArgumentParser, InjectedFault, fail, positive_float, prepare_out_dir
from spl.intake import Rejections
from spl.security import Credentials
from teamcomm.budget import make_policy
from teamcomm.channel import TeamChannel
from teamcomm.netem import add_radio_arguments, radio_config_from_args


CALIBRATION_RESIDUAL = math.radians(0.05)
"""rad: what remains of a camera's mounting error after the robot's calibration (per axis)."""


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl agent", description="Run one robot's agent (connects to a field server over Zenoh).")
    p.add_argument("--team", required=True, choices=("blue", "red"))
    p.add_argument("--player", required=True, type=int, choices=(1, 2, 3, 4))
    p.add_argument("--match-id", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--perception", choices=sorted(PERCEPTION_PROVIDERS), default="vision")
    p.add_argument("--world-model", choices=sorted(WORLD_MODEL_PROVIDERS), default="ukf")
    p.add_argument("--motion", choices=sorted(MOTION_PROVIDERS), default="engine")
    p.add_argument("--out", default="runs", help="folder for this match's logs (default: runs/<match-id>)")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    p.add_argument("--crash-at-tick", default="", help="fault injection: exit abruptly at this tick (or 'start': before joining)")
    p.add_argument("--raise-at-tick", type=int, default=-1, help="fault injection: die of an exception at this tick")
    p.add_argument("--credentials", default="", metavar="FILE",
                   help="secure mode: this process's user and password (JSON) for the match's router (--connect)")
    p.add_argument("--frame-timeout", type=positive_float, default=60.0, help="s to wait for a frame before giving up")
    p.add_argument("--teammates", default="1,2,3,4", help="players of this team taking part (team messages)")
    p.add_argument("--team-policy", choices=("rate", "budget", "off"), default="rate",
                   help="team messages: fixed 5 Hz rate, the SPL message budget, or no team communication")
    p.add_argument("--log-images", type=int, default=30, metavar="N", help="log every Nth camera image (0: none; 1: all, for replay)")
    p.add_argument("--log-name", default="", help="name of this agent's log file (default <team>-<player>)")
    p.add_argument("--param", action="append", default=[], metavar="MODULE.NAME=VALUE",
                   help="override a module parameter, e.g. OraclePerception.robot_rate=0 (repeatable)")
    add_radio_arguments(p)
    return p


def parse_params(specs: list[str]) -> dict[str, dict]:
    """MODULE.NAME=VALUE items (VALUE as JSON, else a string) -> {module: {name: value}}."""
    out: dict[str, dict] = {}
    for spec in specs:
        key, sep, value = spec.partition("=")
        module, dot, name = key.partition(".")
        if not sep or not dot or not module or not name:
            raise ValueError(f"bad --param {spec!r} (expected MODULE.NAME=VALUE)")
        try:
            v = json.loads(value)
        except ValueError:
            v = value
        out.setdefault(module, {})[name] = v
    return out


def command(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        check_match_id(args.match_id)
        for e in args.connect + args.listen:
            check_endpoint(e)
        credentials = Credentials.load(args.credentials) if args.credentials else None
    except ValueError as exc:
        return fail("spl agent", str(exc))
    name = f"{args.team}-{args.player}"
    if args.crash_at_tick == "start":
        return fail(f"spl agent {name}", "fault injection: exiting before joining the match", code=3)
    if args.crash_at_tick and not args.crash_at_tick.isdigit():
        return fail(f"spl agent {name}", f"--crash-at-tick must be a tick number or 'start', got {args.crash_at_tick!r}")
    crash_tick = int(args.crash_at_tick) if args.crash_at_tick else -1
    try:
        out_dir = prepare_out_dir(args.out, args.match_id)
    except ValueError as exc:
        return fail(f"spl agent {name}", str(exc))
    identity = RobotIdentity(team=args.team, player=args.player, team_number=1 if args.team == "blue" else 2)
    try:
        params = parse_params(args.param)
    except ValueError as exc:
        return fail(f"spl agent {name}", str(exc))
    config = AgentConfig(perception=args.perception, world_model=args.world_model, motion=args.motion, parameters=params)
    try:
        teammates = [int(x) for x in args.teammates.split(",") if x.strip()]
        if any(not 1 <= t <= 4 for t in teammates):
            raise ValueError
    except ValueError:
        return fail(f"spl agent {name}", f"--teammates must list players 1..4, got {args.teammates!r}")
    try:
        radio = radio_config_from_args(args, seed=args.seed)
    except (ValueError, OSError) as exc:
        return fail(f"spl agent {name}", f"bad radio settings: {exc}")
    install_shutdown()
    recorder = None
    session = None
    link = None
    status = "finished"
    runtime = None
    interface = None
    team = None
    team_summary = None
    rejections = None
    error = ""
    try:
        log_name = args.log_name or name
        recorder = Recorder(os.path.join(out_dir, f"{log_name}.mcap"), metadata={
            "match_id": args.match_id, "seed": args.seed, "team": args.team, "player": args.player,
            "perception": args.perception, "world_model": args.world_model, "motion": args.motion, "mode": args.mode,
            "software_version": __version__,
        })
        # the interface's own random streams: the match seed, this robot, then a purpose
        team_key = 0 if args.team == "blue" else 1
        camera = None
        if args.perception == "vision":
            camera = SimulatedCamera(args.team, args.player, np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(team_key, args.player, 900))))
            # the robot's camera was calibrated before the match (the report's per-robot head
            # offsets): the vision knows its mounting error up to a small residual
            cal_rng = np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(team_key, args.player, 901)))
            residual = cal_rng.normal(0.0, CALIBRATION_RESIDUAL, 3)
            c = camera.calibration
            config.parameters.setdefault("CameraMatrixProvider", {}).update(
                calibration_roll=c.roll + residual[0], calibration_pitch=c.pitch + residual[1], calibration_yaw=c.yaw + residual[2])
        try:
            runtime = AgentRuntime(identity, config, args.seed, recorder)
        except (SchedulerError, ValueError) as exc:
            return fail("spl agent", f"cannot build the module graph: {exc}")
        unknown = sorted(set(params) - set(runtime.module_names()))
        if unknown:
            return fail("spl agent", f"--param names module(s) not in this configuration: {', '.join(unknown)}")
        recorder.add_metadata("modules", {"order": ",".join(runtime.module_names())})
        if params:
            recorder.add_metadata("parameters", {"overrides": json.dumps(params, sort_keys=True)})
        rejections = Rejections(f"spl agent {name}", sink=recorder,
                                clock=lambda: interface.last_frame.sim_time if interface is not None and interface.last_frame else 0.0)
        session = open_session(Endpoints(listen=args.listen, connect=args.connect), credentials=credentials)
        team = None
        if args.team_policy != "off":
            team = TeamChannel(session, args.match_id, args.team, args.player, radio=radio, policy=make_policy(args.team_policy),
                               teammates=teammates, rejections=rejections)
        link = SimulatorLink(session, Keys(args.match_id), identity, runtime.needs_truth or camera is not None, args.frame_timeout,
                             rejections=rejections)
        interface = SimulatorInterface(runtime, link, args.mode, args.frame_timeout, camera=camera, team=team, recorder=recorder,
                                       image_log_period=args.log_images)
        while interface.run_tick():
            if interface.last_tick == args.raise_at_tick:
                raise InjectedFault(f"fault injection at tick {interface.last_tick}")
            if crash_tick >= 0 and interface.last_tick >= crash_tick:
                recorder.close()  # the log so far stays readable; the process then dies abruptly
                os._exit(3)
    except (KeyboardInterrupt, Shutdown):
        status = "interrupted"
    except (TimeoutError, ConnectionError) as exc:
        print(f"spl agent {name}: {exc}", file=sys.stderr)
        status = "timeout" if isinstance(exc, TimeoutError) else "server_left"
    except BusError as exc:
        return fail(f"spl agent {name}", str(exc))
    except OSError as exc:
        status, error = "error", f"{exc.filename or ''}: {exc.strerror or exc}"
        print(f"spl agent {name}: error: {error}", file=sys.stderr)
    except Exception as exc:  # noqa: BLE001 - a crash is reported as one, with its traceback in the log
        status, error = "crashed", f"{type(exc).__name__}: {exc}"
        traceback.print_exc()
        print(f"spl agent {name}: error: crashed: {error}", file=sys.stderr)
    finally:
        if recorder is not None:
            recorder.close()
        if link is not None:
            link.close()
        if team is not None:
            team_summary = team.summary()
            team.close()
        if session is not None:
            try:
                session.close()
            except Exception:
                pass
        if runtime is not None:
            summary = {"agent": name, "frames": runtime.frames, "status": status, "error": error,
                       "skipped_frames": interface.skipped_frames if interface else 0, "time": time.time(),
                       "teamcomm": team_summary, "rejected": rejections.summary() if rejections else {"total": 0, "by_key": {}}}
            try:
                with open(os.path.join(out_dir, f"{args.log_name or name}.summary.json"), "w") as fh:
                    json.dump(summary, fh)
            except OSError as exc:
                print(f"spl agent {name}: error: cannot write its summary: {exc.strerror}", file=sys.stderr)
    return 0 if status in ("finished", "interrupted") else 1
