"""`spl agent`: one robot's process: simulator interface + agent core + MCAP recording."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
import traceback

import numpy as np

from agent.config import COLOUR_TABLE_ATTACHMENT, HEADLESS_ONLY, AgentConfig
from agent.framework.scheduler import SchedulerError
from agent.interfaces.log_view import AgentLog, LogPolicy
from agent.interfaces.simulated_camera import SimulatedCamera
from agent.interfaces.simulator import SimulatorInterface, SimulatorLink
from agent.memory.blocks import RobotIdentity
from agent.parameters import ParameterError, as_tree, parse_param_spec, provider_groups
from agent.runtime import AgentRuntime
from agent.vision.module import VisionPerception
from logs.live import LiveTap, live_topics
from logs.recorder import Recorder, Shutdown, finishing, install_shutdown
from spl import __version__
from spl.bus import BusError, Endpoints, Keys, MissingReport, check_endpoint, check_match_id, check_team_link_endpoint, open_session, open_team_link
from spl.cliutil import ArgumentParser, InjectedFault, fail, non_negative_int, positive_float, prepare_out_dir
from spl.intake import Rejections
from spl.security import Credentials, TeamLinkCredentials
from teamcomm.budget import make_policy
from teamcomm.channel import TeamChannel
from teamcomm.netem import add_radio_arguments, radio_config_from_args
from agent.interfaces.simulator import StatusSender
from spl.gc_packet import GAMECONTROLLER_DATA_PORT, GAMECONTROLLER_RETURN_PORT
from spl.udp import check_port


LIVE_CAMERA_EVERY = 3
"""camera frames between the images the live view's robot sends (10 Hz)."""


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="spl agent", description="Run one robot's agent (connects to a field server over Zenoh).")
    p.add_argument("--team", required=True, choices=("blue", "red"))
    p.add_argument("--player", required=True, type=int, choices=(1, 2, 3, 4))
    p.add_argument("--match-id", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    add_provider_arguments(p)
    p.add_argument("--team-config", default=None, metavar="DIR",
                   help="the team's config folder: <Module>.toml files overriding defaults, robots/<player>/<Module>.toml")
    p.add_argument("--out", default="runs", help="folder for this match's logs (default: runs/<match-id>)")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on (repeatable)")
    p.add_argument("--crash-at-tick", default="", help="fault injection: exit abruptly at this tick (or 'start': before joining)")
    p.add_argument("--raise-at-tick", type=int, default=-1, help="fault injection: die of an exception at this tick")
    p.add_argument("--credentials", default="", metavar="FILE",
                   help="secure mode: this process's user, password and certificate (JSON) for the match's router (--connect)")
    p.add_argument("--frame-timeout", type=positive_float, default=60.0, help="s to wait for a frame before giving up")
    p.add_argument("--teammates", default="1,2,3,4", help="players of this team taking part (team messages)")
    p.add_argument("--team-policy", choices=("rate", "budget", "off"), default="rate",
                   help="team messages: fixed 5 Hz rate, the SPL message budget, or no team communication")
    add_log_arguments(p)
    p.add_argument("--live", action="store_true", help="publish the belief scene and log lines for the live view (spl match --live)")
    p.add_argument("--live-camera", action="store_true", help="with --live: this robot's camera is the one shown live")
    p.add_argument("--log-name", default="", help="name of this agent's log file (default <team>-<player>)")
    p.add_argument("--param", action="append", default=[], metavar="MODULE.NAME=VALUE",
                   help="override a module parameter, applied after every file, e.g. OraclePerception.robot_rate=0 (repeatable)")
    p.add_argument("--team-number", type=int, default=0, help="GameController team number (default 1 for blue, 2 for red)")
    p.add_argument("--udp", action="store_true", help="also send the robot status packet (RGrt) on UDP to the GameController")
    p.add_argument("--udp-port", type=int, default=GAMECONTROLLER_DATA_PORT, help="where the GameController's broadcasts arrive")
    p.add_argument("--udp-return-port", type=int, default=GAMECONTROLLER_RETURN_PORT, help="where the GameController hears robots")
    add_radio_arguments(p)
    p.add_argument("--team-listen", default="", metavar="ENDPOINT",
                   help="team messages over a team link of their own: this robot's UDP endpoint (e.g. udp/10.77.0.2:7461; spl match --hosts)")
    p.add_argument("--team-connect", action="append", default=[], metavar="ENDPOINT", help="with --team-listen: a teammate's team-link endpoint (repeatable)")
    p.add_argument("--team-credentials", default="", metavar="FILE",
                   help="with --team-listen: this robot's team-link user and password and its team's table (JSON)")
    return p


def add_provider_arguments(p: argparse.ArgumentParser, default: bool = True) -> None:
    """--perception, --world-model, --motion: choices and defaults from config/providers.toml."""
    groups = provider_groups()
    helps = {"perception": "percept provider set", "world_model": "pose/ball/opponent provider set", "motion": "MotionCommand provider set",
             "behaviour": "behaviour provider set"}
    for group, g in groups.items():
        p.add_argument("--" + group.replace("_", "-"), choices=sorted(set(g.sets) - HEADLESS_ONLY.get(group, set())),
                       default=g.default if default else None,
                       help=f"{helps.get(group, group)} of config/providers.toml (default {g.default})")


def positive_int(text: str) -> int:
    n = non_negative_int(text)
    if n == 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def add_log_arguments(p: argparse.ArgumentParser) -> None:
    """The options of what a robot logs (`agent.interfaces.log_view.LogPolicy`); `spl match` passes them on."""
    d = LogPolicy()
    p.add_argument("--log-images", type=non_negative_int, default=d.images_every, metavar="N",
                   help=f"log every Nth camera image as JPEG (0: none; default {d.images_every})")
    p.add_argument("--log-raw-images", action="store_true", help="also log the raw YUYV images (for spl replay --from images, with --log-images 1)")
    p.add_argument("--jpeg-quality", type=non_negative_int, default=d.jpeg_quality, metavar="Q", help=f"JPEG quality 0..100 (default {d.jpeg_quality})")
    p.add_argument("--log-motion-every", type=positive_int, default=d.motion_every, metavar="TICKS",
                   help=f"ticks between full sensor readings and motion commands (default {d.motion_every}; 1: all)")
    p.add_argument("--log-beliefs-every", type=positive_int, default=d.beliefs_every, metavar="FRAMES",
                   help=f"camera frames between the filters' full state (default {d.beliefs_every}; 1: all)")
    p.add_argument("--log-scene-every", type=non_negative_int, default=d.scene_every, metavar="FRAMES",
                   help=f"camera frames between belief scenes (0: none; default {d.scene_every})")


def log_policy_from_args(args: argparse.Namespace) -> LogPolicy:
    if args.jpeg_quality > 100:
        raise ValueError(f"--jpeg-quality must be 0..100, got {args.jpeg_quality}")
    return LogPolicy(images_every=args.log_images, raw_images=args.log_raw_images, jpeg_quality=args.jpeg_quality,
                     motion_every=args.log_motion_every, beliefs_every=args.log_beliefs_every, scene_every=args.log_scene_every)


def log_policy_argv(args: argparse.Namespace) -> list[str]:
    """The log options to hand on to an agent process."""
    out = ["--log-images", str(args.log_images), "--jpeg-quality", str(args.jpeg_quality), "--log-motion-every", str(args.log_motion_every),
           "--log-beliefs-every", str(args.log_beliefs_every), "--log-scene-every", str(args.log_scene_every)]
    return out + (["--log-raw-images"] if args.log_raw_images else [])


def effective_parameters(runtime: AgentRuntime) -> dict[str, dict]:
    """Every module's parameters as it runs them (files, calibration and command line applied)."""
    return {m.name(): as_tree(m.params) for m in runtime.scheduler.modules}


def attach_configuration(recorder: Recorder, args: argparse.Namespace, runtime: AgentRuntime, policy: LogPolicy) -> None:
    """The robot's configuration, its modules' effective parameters and its colour table, as attachments."""
    config = {"team": args.team, "player": args.player, "seed": args.seed, "mode": args.mode, "perception": args.perception,
              "world_model": args.world_model, "motion": args.motion, "behaviour": args.behaviour, "team_config": args.team_config or "",
              "team_policy": args.team_policy, "teammates": args.teammates, "modules": runtime.module_names(),
              "parameter_overrides": list(args.param), "log_policy": dataclasses.asdict(policy)}
    recorder.attach("configuration.json", "application/json", json.dumps(config, indent=1, default=str).encode())
    params = effective_parameters(runtime)
    recorder.attach("parameters.json", "application/json", json.dumps(params, indent=1, sort_keys=True, default=str).encode())
    vision = next((m for m in runtime.scheduler.modules if isinstance(m, VisionPerception)), None)
    if vision is not None:
        # the colour table this robot sees with (replay checks it against the recorded digest)
        recorder.attach(COLOUR_TABLE_ATTACHMENT, "application/x-npz", vision.pipeline.table.to_bytes(compressed=True))
        recorder.add_metadata("colortable", {"path": str(vision.params.colortable), "sha256": vision.pipeline.table.sha256})


def command(argv: list[str]) -> int:
    try:
        args = parser().parse_args(argv)
    except ParameterError as exc:
        return fail("spl agent", str(exc))
    try:
        check_match_id(args.match_id)
        for e in args.connect + args.listen:
            check_endpoint(e)
        for e in ([args.team_listen] if args.team_listen else []) + args.team_connect:
            check_team_link_endpoint(e)
        if (args.team_connect or args.team_credentials) and not args.team_listen:
            raise ValueError("--team-connect and --team-credentials need --team-listen (this robot's own team-link endpoint)")
        team_credentials = TeamLinkCredentials.load(args.team_credentials) if args.team_credentials else None
        check_port(args.udp_port, "--udp-port")
        check_port(args.udp_return_port, "--udp-return-port")
        if not 0 <= args.team_number <= 255:
            raise ValueError(f"--team-number must be 1..255, got {args.team_number}")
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
    identity = RobotIdentity(team=args.team, player=args.player, team_number=args.team_number or (1 if args.team == "blue" else 2))
    try:
        param_modules = sorted({parse_param_spec(spec)[0] for spec in args.param})
    except ParameterError as exc:
        return fail(f"spl agent {name}", str(exc))
    team_config = os.path.abspath(args.team_config) if args.team_config else None
    config = AgentConfig(perception=args.perception, world_model=args.world_model, motion=args.motion, behaviour=args.behaviour,
                         team_config=team_config, params=list(args.param))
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
    try:
        policy = log_policy_from_args(args)
    except ValueError as exc:
        return fail(f"spl agent {name}", str(exc))
    install_shutdown()
    recorder = None
    agent_log = None
    session = None
    team_session = None
    report = None
    link = None
    status = "finished"
    runtime = None
    interface = None
    team = None
    team_summary = None
    status_udp = None
    rejections = None
    error = ""
    cpu_first = cpu_last = 0.0
    cpu_ticks = 0
    try:
        log_name = args.log_name or name
        recorder = Recorder(os.path.join(out_dir, f"{log_name}.mcap"), prefix=f"/{args.team}/{args.player}", metadata={
            "match_id": args.match_id, "seed": args.seed, "team": args.team, "player": args.player,
            "perception": args.perception, "world_model": args.world_model, "motion": args.motion, "behaviour": args.behaviour,
            "mode": args.mode,
            "team_config": team_config or "", "software_version": __version__,
        })
        # the interface's own random streams: the match seed, this robot, then a purpose
        team_key = 0 if args.team == "blue" else 1
        camera = None
        if args.perception == "vision":
            camera = SimulatedCamera(args.team, args.player, np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(team_key, args.player, 900))))
            # the robot's camera was calibrated before the match: a robot parameter of its own
            cal_rng = np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(team_key, args.player, 901)))
            config.calibration = {"CameraMatrixProvider": camera.calibrated_offsets(cal_rng)}
        try:
            agent_log = AgentLog(recorder, identity, policy)
            runtime = AgentRuntime(identity, config, args.seed, agent_log)
        except ParameterError as exc:
            return fail(f"spl agent {name}", str(exc))
        except (SchedulerError, ValueError) as exc:
            return fail("spl agent", f"cannot build the module graph: {exc}")
        unknown = sorted(set(param_modules) - set(runtime.module_names()))
        if unknown:
            return fail("spl agent", f"--param names module(s) not in this configuration: {', '.join(unknown)}")
        recorder.add_metadata("modules", {"order": ",".join(runtime.module_names())})
        for record_name, data in runtime.parameter_metadata().items():
            recorder.add_metadata(record_name, data)
        attach_configuration(recorder, args, runtime, policy)
        rejections = Rejections(f"spl agent {name}", sink=recorder,
                                clock=lambda: interface.last_frame.sim_time if interface is not None and interface.last_frame else 0.0)
        session = open_session(Endpoints(listen=args.listen, connect=args.connect), credentials=credentials)
        if args.live:
            if args.live_camera:
                policy.live_camera_every = LIVE_CAMERA_EVERY
            recorder.set_tap(LiveTap(session, args.match_id), live_topics(recorder.prefix, camera=args.live_camera))
        team = None
        if args.team_policy != "off":
            if args.team_listen:
                team_session = open_team_link(args.team_listen, args.team_connect, credentials=team_credentials)
            team = TeamChannel(team_session or session, args.match_id, args.team, args.player, radio=radio, policy=make_policy(args.team_policy),
                               teammates=teammates, rejections=rejections)
        link = SimulatorLink(session, Keys(args.match_id), identity, runtime.needs_truth or camera is not None, args.frame_timeout,
                             rejections=rejections)
        mates_missing = (lambda: [f"teammate {p}" for p in team.teammates if p not in team.teammates_present()]) if team else (lambda: [])
        report = MissingReport(f"spl agent {name}", session, lambda: ([] if link.server_seen else ["field-server"]) + mates_missing(),
                               args.connect + ([f"team link {args.team_listen}"] if args.team_listen else []))
        if args.udp:
            try:
                status_udp = StatusSender(args.udp_port, args.udp_return_port)
            except OSError as exc:
                return fail(f"spl agent {name}", f"cannot listen on UDP port {args.udp_port}: {exc.strerror or exc}", code=1)
        interface = SimulatorInterface(runtime, link, args.mode, args.frame_timeout, camera=camera, team=team, recorder=agent_log,
                                       status_udp=status_udp)
        while interface.run_tick():
            if cpu_ticks == 0:
                cpu_first = time.process_time()  # CPU from the first frame on: the match, not the start-up
            cpu_ticks += 1
            cpu_last = time.process_time()
            if interface.last_tick == args.raise_at_tick:
                raise InjectedFault(f"fault injection at tick {interface.last_tick}")
            if crash_tick >= 0 and interface.last_tick >= crash_tick:
                agent_log.close()  # the log so far stays readable; the process then dies abruptly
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
        finishing()
        if agent_log is not None:
            agent_log.close()
        elif recorder is not None:
            recorder.close()
        if link is not None:
            link.close()
        if team is not None:
            team_summary = team.summary()
            team.close()
        if report is not None:
            report.close()
        if status_udp is not None:
            status_udp.close()
        if team_session is not None:
            try:
                team_session.close()
            except Exception:
                pass
        if session is not None:
            try:
                session.close()
            except Exception:
                pass
        if runtime is not None:
            summary = {"agent": name, "frames": runtime.frames, "status": status, "error": error,
                       "skipped_frames": interface.skipped_frames if interface else 0, "time": time.time(),
                       "teamcomm": team_summary, "status_packets": interface.status_sent if interface else 0,
                       "status_packets_udp": status_udp.sent if status_udp else 0,
                       "game_state_packets": link.packets.summary() if link else None,
                       "rejected": rejections.summary() if rejections else {"total": 0, "by_key": {}},
                       # process CPU (all threads) between the first and the last tick, and per tick after the first
                       "cpu_seconds": round(cpu_last - cpu_first, 3),
                       "cpu_ms_per_tick": round((cpu_last - cpu_first) / max(1, cpu_ticks - 1) * 1000.0, 4),
                       "answer_cpu_ms_per_tick": round(interface.answer_cpu / max(1, interface.answered) * 1000.0, 4) if interface else 0.0,
                       # main-thread CPU per answered tick in each stage of the tick (SimulatorInterface.stage_cpu)
                       "stage_cpu_ms_per_tick": {k: round(v / max(1, interface.answered) * 1000.0, 4) for k, v in interface.stage_cpu.items()}
                       if interface else {}}
            try:
                with open(os.path.join(out_dir, f"{args.log_name or name}.summary.json"), "w") as fh:
                    json.dump(summary, fh)
            except OSError as exc:
                print(f"spl agent {name}: error: cannot write its summary: {exc.strerror}", file=sys.stderr)
    return 0 if status in ("finished", "interrupted") else 1
