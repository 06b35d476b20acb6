"""The field server: owns simulated time, runs the physics and the automatic referee.

Per tick (10 ms), see `spl.protocol` for the exchange. The server logs the ground truth, the
referee's events, the placements and the game states it received to `field.mcap`, and writes
`field.summary.json` at the end (goals, ticks, ball trajectory hash, agents).
"""

from __future__ import annotations

import hashlib
import math
import struct
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import zenoh

from spl.rules import attack_sign, initial_position, ready_position
from spl.messages import GameState
from field_server.referee import AutoReferee
from field_server.world import TICK_SECONDS, FieldWorld, WalkNoise
from logs.recorder import Recorder
from spl.cliutil import InjectedFault
from spl.bus import FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, Keys, Waker, agent_role, undeclare_all
from spl.intake import Rejections
from spl.messages import MotionCommand
from spl.plausibility import check_game_state_step, check_motion_command, check_placement, check_team_sequence
from spl.protocol import GC_PERIOD_TICKS, ClockFrame, CommandFrame, ControllerReply, FrameTick, MatchStatus, PlacementCommand, RefereeEvent, SensorFrame, TruthFrame
from spl.records import RecordError, pack, unpack

CAMERA_HZ = 30.0
STOP_TICK = -1
"""Tick of the sensor frame that ends the match for an agent."""
WAKE_TICK = -2
"""Tick of the marker messages that wake the main loop (see `spl.bus.Waker`)."""


def _split(name: str) -> tuple[str, int]:
    team, player = name.split("-")
    return team, int(player)


def camera_due(tick: int) -> tuple[bool, int]:
    """Whether a 30 Hz camera frame falls on this 10 ms tick, and its running number."""
    idx = math.floor(tick * TICK_SECONDS * CAMERA_HZ + 1e-9)
    prev = math.floor((tick - 1) * TICK_SECONDS * CAMERA_HZ + 1e-9) if tick > 0 else -1
    return idx != prev, idx


@dataclass
class ServerConfig:
    match_id: str
    seed: int = 0
    mode: str = "lockstep"
    agents: list[str] = field(default_factory=lambda: [f"{t}-{p}" for t in ("blue", "red") for p in (1, 2, 3, 4)])
    gc_period_ticks: int = GC_PERIOD_TICKS
    """Ticks between clock frames to the game controller (100 ms)."""
    start_timeout: float = 60.0
    """s to wait for every participant before kick-off."""
    command_timeout: float = 30.0
    """s a live agent may take to answer one tick before it is dropped."""
    readmit: bool = True
    """Let an agent that left come back (its process was restarted)."""
    max_sim_seconds: float = 7200.0
    """Safety limit of simulated time."""
    team_lost_timeout: float = 10.0
    """Wall s a team that started with robots may have none active (a restart may bring one
    back) before the match ends as lost."""
    out_dir: str = "runs"
    raise_at_tick: int = -1
    """Fault injection: die of an exception at this tick (-1: never)."""


class ParticipantMissing(RuntimeError):
    """A process the match needs never joined, or left, or stopped answering."""


class TeamLost(RuntimeError):
    """Every robot of a team that started the match has stopped: the match cannot go on."""


class MatchStopped(RuntimeError):
    """A stop request (`control/stop`) ended the match before its end."""


class FieldServer:
    def __init__(self, session: zenoh.Session, config: ServerConfig, recorder: Recorder) -> None:
        self.session = session
        self.config = config
        self.keys = Keys(config.match_id)
        self.recorder = recorder
        ss = np.random.SeedSequence(config.seed, spawn_key=(100,))
        self.rng = np.random.default_rng(ss)
        self.world = FieldWorld(self.rng)
        self.referee = AutoReferee(self.world.geometry)
        self.cv = threading.Condition()
        self.rejections = Rejections("spl field-server", sink=recorder, clock=lambda: self.world.sim_time)
        self.command_ticks: dict[str, int] = {a: -1 for a in config.agents}
        """Tick of the last command accepted from each agent (its team sequence is checked against it)."""
        self.stop_requested = threading.Event()
        self.team_empty_since: dict[str, float] = {}
        self.alive: set[str] = set()
        self.lost: list[str] = []
        self.readmitted: list[str] = []
        self.departed: set[str] = set()
        """Agents whose liveliness token went away (their process stopped)."""
        self.active: list[str] = []
        self.game = GameState()
        self.gc_sequence = 0
        self.game_over = False
        self.tick = 0
        self.goals: list[dict] = []
        self.events_pending: list[RefereeEvent] = []
        self.frames_sent: dict[str, int] = {a: 0 for a in config.agents}
        self.frames_answered: dict[str, int] = {a: 0 for a in config.agents}
        self.team_sequences: dict[str, int] = {a: 0 for a in config.agents}
        self.ball_hash = hashlib.sha256()
        self.wall_start = 0.0
        self.timing = {"controller": 0.0, "publish": 0.0, "wait_agents": 0.0, "physics": 0.0}
        """Wall seconds spent in each phase of the tick loop."""
        self._add_robots()
        # per-tick traffic arrives on channel receivers read by the main thread (no callback per
        # message); liveliness changes arrive on a callback, which wakes a blocked receive
        self.command_sub = session.declare_subscriber(self.keys.all_commands(), zenoh.handlers.FifoChannel(100000))
        self.reply_sub = session.declare_subscriber(self.keys.gc_reply, zenoh.handlers.FifoChannel(10000))
        self.waker = Waker(session)
        self._wake_command = pack(CommandFrame(tick=WAKE_TICK))
        self._wake_key = self.keys.command("wake", 0)
        self._subs = [session.liveliness().declare_subscriber(self.keys.alive_all, self._on_alive, history=True),
                      session.declare_subscriber(self.keys.stop, self._on_stop)]
        self.truth_pub = session.declare_publisher(self.keys.truth, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.clock_pub = session.declare_publisher(self.keys.gc_clock, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.status_pub = session.declare_publisher(self.keys.status)
        self.sensor_pubs = {}
        for a in config.agents:
            team, player = a.split("-")
            self.sensor_pubs[a] = session.declare_publisher(self.keys.sensors(team, int(player)), express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.token = session.liveliness().declare_token(self.keys.alive(FIELD_SERVER_ROLE))

    # ---- setup ------------------------------------------------------------------------------------
    def _add_robots(self) -> None:
        for team in ("blue", "red"):
            sign = 1 if team == "blue" else -1
            for player in (1, 2, 3, 4):
                x, y, th = initial_position(player, sign)
                noise = WalkNoise(
                    bias_x=float(self.rng.normal(0, 0.04)), bias_y=float(self.rng.normal(0, 0.04)),
                    bias_omega=float(self.rng.normal(0, 0.04)),
                )
                self.world.add_robot(team, player, x, y, th, noise)
                if f"{team}-{player}" not in self.config.agents:
                    self.world.robots[f"{team}-{player}"].active = False
                    self.world.remove_robot_from_field(f"{team}-{player}")

    # ---- callbacks (store and notify only) ----------------------------------------------------------
    def _on_alive(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        role = key.split("/alive/", 1)[-1]
        with self.cv:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(role)
            else:
                self.alive.discard(role)
                parts = role.split("/")
                if len(parts) == 3 and parts[0] == "agent" and f"{parts[1]}-{parts[2]}" in self.frames_sent:
                    self.departed.add(f"{parts[1]}-{parts[2]}")
            self.cv.notify_all()
        if sample.kind != zenoh.SampleKind.PUT:
            # wake the main loop in case it is waiting for this participant
            self.waker.wake(self._wake_key, self._wake_command)
            self.waker.wake(self.keys.gc_reply, pack(ControllerReply(tick=WAKE_TICK)))

    def _on_stop(self, sample: zenoh.Sample) -> None:
        self.stop_requested.set()
        self.waker.wake(self._wake_key, self._wake_command)
        self.waker.wake(self.keys.gc_reply, pack(ControllerReply(tick=WAKE_TICK)))

    # ---- start ----------------------------------------------------------------------------------------
    def expected_roles(self) -> list[str]:
        roles = [GAMECONTROLLER_ROLE]
        for a in self.config.agents:
            team, player = a.split("-")
            roles.append(agent_role(team, int(player)))
        return roles

    def wait_for_participants(self) -> None:
        roles = self.expected_roles()
        with self.cv:
            ok = self.cv.wait_for(lambda: all(r in self.alive for r in roles), self.config.start_timeout)
            if not ok:
                missing = [r for r in roles if r not in self.alive]
                raise ParticipantMissing("never joined: " + ", ".join(missing))
        self.active = list(self.config.agents)

    # ---- per tick ---------------------------------------------------------------------------------------
    def _check_reply(self, r: ControllerReply) -> None:
        """A controller reply that could be the game controller's (raises RecordError otherwise)."""
        if r.sequence != r.state.sequence:
            raise RecordError(f"reply sequence {r.sequence} but its state says {r.state.sequence}", "implausible")
        if r.game_over and r.state.state != "finished":
            raise RecordError(f"game over in state {r.state.state}", "implausible")
        if r.freeze_ball != (r.state.state != "playing"):
            raise RecordError(f"ball {'frozen' if r.freeze_ball else 'free'} in state {r.state.state}", "implausible")
        check_game_state_step(self.game if self.game.teams else None, r.state)
        if self.config.mode == "lockstep" and self.game.teams and r.sequence > self.gc_sequence + 1:
            raise RecordError(f"game state sequence {r.sequence} after {self.gc_sequence} in one exchange", "jump")
        for pc in r.placements:
            check_placement(pc)

    def _decode_reply(self, data: bytes) -> ControllerReply | None:
        """The reply in `data`, or None (refused and counted); wake-up markers pass unchecked."""
        try:
            r = unpack(ControllerReply, data)
            if r.tick == WAKE_TICK:
                return r
            self._check_reply(r)
            return r
        except RecordError as exc:
            self.rejections.refuse(self.keys.gc_reply, exc, data)
            return None

    def _apply_reply(self, reply: ControllerReply) -> None:
        prev_state = self.game.state
        self.game = reply.state
        self.gc_sequence = reply.sequence
        self.game_over = self.game_over or reply.game_over
        if not reply.freeze_ball:
            self.world.freeze_ball(None)
        elif self.world.ball_frozen_at is None:
            self.world.freeze_ball((0.0, 0.0))  # outside play the ball waits on the kick-off spot
        if self.game.state != prev_state:
            self.recorder.write("/game_state", self.game, self.world.sim_time)
        for pc in reply.placements:
            self._place(pc)
            self.recorder.write("/placements", pc, self.world.sim_time)

    def _place(self, pc: PlacementCommand) -> None:
        w = self.world
        if pc.kind == "ball":
            if w.ball_frozen_at is not None:
                w.freeze_ball((pc.x, pc.y))
            else:
                w.place_ball(pc.x, pc.y)
            self.referee.ball_placed()
        elif pc.kind == "robot":
            key = f"{pc.team}-{pc.player}"
            if key in w.robots and w.robots[key].active:
                w.place_robot(key, pc.x, pc.y, pc.theta)
        elif pc.kind == "kickoff_positions":
            # the referees' manual placement: robots far from a legal kick-off spot are put there
            for key, r in w.robots.items():
                if not r.active:
                    continue
                sign = attack_sign(self.game, r.team)
                rx, ry, rth = ready_position(r.player, r.team == pc.team, sign)
                x, y, th = w.robot_pose(key)
                in_own_half = x * sign <= 0.0
                in_circle = math.hypot(x, y) < w.geometry.centre_circle_radius + 100.0 and r.team != pc.team
                if not in_own_half or in_circle or math.hypot(x - rx, y - ry) > 700.0:
                    w.place_robot(key, rx, ry, rth)
        elif pc.kind == "sideline_positions":
            for key, r in w.robots.items():
                if r.active:
                    x, y, th = initial_position(r.player, attack_sign(self.game, r.team))
                    w.place_robot(key, x, y, th)

    def _exchange_with_controller(self) -> None:
        lockstep = self.config.mode == "lockstep"
        clock = ClockFrame(tick=self.tick, sim_time=self.world.sim_time, events=self.events_pending)
        self.events_pending = []
        self.clock_pub.put(pack(clock))
        reply = None
        if lockstep:
            self.waker.watch(self.config.command_timeout, self.keys.gc_reply, pack(ControllerReply(tick=WAKE_TICK)))
            started = time.monotonic()
            while reply is None:
                r = self._decode_reply(self.reply_sub.recv().payload.to_bytes())
                if r is not None and r.tick == self.tick:
                    reply = r
                elif r is not None and r.tick == WAKE_TICK:
                    if self.stop_requested.is_set():
                        raise MatchStopped("stopped by a control/stop request")
                    with self.cv:
                        gone = GAMECONTROLLER_ROLE not in self.alive
                    if gone:
                        raise ParticipantMissing("the game controller left the match")
                    if time.monotonic() - started >= self.config.command_timeout:
                        raise ParticipantMissing(f"the game controller did not answer within {self.config.command_timeout:.0f} s")
                    # a wake-up for someone else (an agent left): keep waiting
            self.waker.progress()
        else:
            while True:
                sample = self.reply_sub.try_recv()
                if sample is None:
                    break
                r = self._decode_reply(sample.payload.to_bytes())
                if r is not None and r.tick >= 0:
                    reply = r
        if reply is not None:
            self._apply_reply(reply)

    def _check_command(self, name: str, cf: CommandFrame) -> None:
        check_motion_command(cf.command)
        check_team_sequence(cf.team_sequence, self.team_sequences[name], cf.tick, self.command_ticks[name])

    def _take_command(self, sample: zenoh.Sample, decoded: dict[str, CommandFrame]) -> bool:
        """Store a received command; True for a wake-up marker.

        A command that does not decode, is not finite or is beyond the robot's limits is refused
        and counted. If its tick is the one being collected it still answers that tick (the agent
        did answer, with nonsense): the robot then stands still for the tick, so lockstep goes on
        and nothing of the command reaches the physics.
        """
        key = str(sample.key_expr)
        parts = key.split("/")
        name = f"{parts[-3]}-{parts[-2]}" if len(parts) >= 3 else ""
        data = sample.payload.to_bytes()
        try:
            cf = unpack(CommandFrame, data)
            if cf.tick == WAKE_TICK:
                return True
            if name not in self.frames_sent:
                raise RecordError(f"a command for robot {name!r}, which is not in this match", "unknown_key")
            if self.config.mode == "lockstep" and cf.tick != self.tick:
                if cf.tick > self.tick:
                    raise RecordError(f"command for tick {cf.tick} while collecting tick {self.tick}", "out_of_order")
                return False  # an answer that came too late for its tick (after a drop or a refusal)
            self._check_command(name, cf)
        except RecordError as exc:
            self.rejections.refuse(key, exc, data)
            if name in self.frames_sent and self._tick_of(data) == self.tick:
                decoded[name] = CommandFrame(tick=self.tick, command=MotionCommand(tick=self.tick), team_sequence=self.team_sequences[name])
            return False
        if self.config.mode == "lockstep":
            decoded[name] = cf
        elif cf.tick >= decoded.get(name, cf).tick:
            decoded[name] = cf
        return False

    @staticmethod
    def _tick_of(data: bytes) -> int | None:
        try:
            return unpack(FrameTick, data).tick
        except RecordError:
            return None

    def _collect_commands(self) -> None:
        lockstep = self.config.mode == "lockstep"
        decoded: dict[str, CommandFrame] = {}
        if lockstep:
            self.waker.watch(self.config.command_timeout, self._wake_key, self._wake_command)
            started = time.monotonic()
            while True:
                with self.cv:
                    alive = set(self.alive)
                waiting = [a for a in self.active if a not in decoded and agent_role(*_split(a)) in alive]
                if not waiting:
                    break
                woken = self._take_command(self.command_sub.recv(), decoded)
                if woken and self.stop_requested.is_set():
                    raise MatchStopped("stopped by a control/stop request")
                if woken and time.monotonic() - started >= self.config.command_timeout:
                    # alive but silent for the whole timeout: treated as crashed
                    for a in waiting:
                        if a not in decoded:
                            self._drop_agent(a)
            self.waker.progress()
        else:
            while True:
                sample = self.command_sub.try_recv()
                if sample is None:
                    break
                self._take_command(sample, decoded)
        with self.cv:
            alive = set(self.alive)
        for a in list(self.active):
            cf = decoded.get(a)
            if cf is None:
                if agent_role(*_split(a)) not in alive:
                    self._drop_agent(a)
                continue
            self.frames_answered[a] += 1
            c = cf.command
            self.world.set_command(a, c.walk_vx, c.walk_vy, c.walk_omega, c.joint_targets or None, c.kick_active, c.camera)
            self.team_sequences[a] = cf.team_sequence
            self.command_ticks[a] = cf.tick

    def _drop_agent(self, a: str) -> None:
        if a not in self.active:
            return
        self.active.remove(a)
        self.lost.append(a)
        r = self.world.robots[a]
        r.active = False
        self.world.remove_robot_from_field(a)
        ev = RefereeEvent(kind="robot_inactive", team=r.team, player=r.player, sim_time=self.world.sim_time)
        self.events_pending.append(ev)
        self.recorder.write("/referee", ev, self.world.sim_time)

    def _ball_touches(self) -> None:
        w = self.world
        bodies = {r.body: r for r in w.robots.values()}
        for c in w.p.getContactPoints(bodyA=w.ball):
            r = bodies.get(c[2])
            if r is not None:
                self.referee.touched(r.team, r.player)

    def _publish_frames(self) -> None:
        t = self.world.sim_time
        cam, idx = camera_due(self.tick)
        if cam:
            # the truth is what cognition-rate providers (oracle, renderer) need: one per camera frame
            truth = self.world.truth()
            frame = TruthFrame(tick=self.tick, truth=truth)
            self.truth_pub.put(pack(frame))
            self.recorder.write("/truth", frame, t)
        for a in self.active:
            team = a.split("-")[0]
            seqs = [self.team_sequences.get(f"{team}-{p}", 0) for p in (1, 2, 3, 4)]
            sf = SensorFrame(tick=self.tick, sim_time=t, camera_frame=cam, camera_index=idx, sensors=self.world.sensors(a),
                             gc_sequence=self.gc_sequence, team_sequences=seqs)
            self.sensor_pubs[a].put(pack(sf))
            self.frames_sent[a] += 1

    def _readmit(self) -> None:
        """A dropped agent whose process is back (restarted) re-enters from its sideline."""
        with self.cv:
            back = [a for a in self.lost if a not in self.active and a in self.departed and agent_role(*_split(a)) in self.alive]
            for a in back:
                self.departed.discard(a)
        for a in back:
            r = self.world.robots[a]
            r.active = True
            sign = attack_sign(self.game, r.team)
            x, y, th = initial_position(r.player, sign)
            self.world.place_robot(a, x, y, th)
            self.world.set_command(a, 0.0, 0.0, 0.0, None, False)
            self.active.append(a)
            self.readmitted.append(a)
            self.team_sequences[a] = 0  # its team channel starts again from the first message
            self.command_ticks[a] = self.tick - 1
            ev = RefereeEvent(kind="robot_active", team=r.team, player=r.player, sim_time=self.world.sim_time)
            self.events_pending.append(ev)
            self.recorder.write("/referee", ev, self.world.sim_time)

    def _check_teams(self) -> None:
        """End the match when a team that started with robots has had none active for a while."""
        now = time.monotonic()
        for team in ("blue", "red"):
            started = [a for a in self.config.agents if a.startswith(team + "-")]
            if not started or any(a in self.active for a in started):
                self.team_empty_since.pop(team, None)
                continue
            since = self.team_empty_since.setdefault(team, now)
            if now - since >= (self.config.team_lost_timeout if self.config.readmit else 0.0):
                raise TeamLost(f"every robot of team {team} stopped ({', '.join(started)})")

    def step_tick(self) -> None:
        tm = self.timing
        t0 = time.perf_counter()
        if self.stop_requested.is_set():
            raise MatchStopped("stopped by a control/stop request")
        if self.tick == self.config.raise_at_tick:
            raise InjectedFault(f"fault injection at tick {self.tick}")
        if self.lost:
            self._check_teams()
        if self.lost and self.config.readmit:
            self._readmit()
        if self.tick % self.config.gc_period_ticks == 0:
            self._exchange_with_controller()
        t1 = time.perf_counter()
        self._publish_frames()
        t2 = time.perf_counter()
        self._collect_commands()
        t3 = time.perf_counter()
        self.world.step()
        self._ball_touches()
        t4 = time.perf_counter()
        tm["controller"] += t1 - t0
        tm["publish"] += t2 - t1
        tm["wait_agents"] += t3 - t2
        tm["physics"] += t4 - t3
        bx, by, _, _ = self.world.ball_state()
        self.ball_hash.update(struct.pack("<2d", round(bx, 3), round(by, 3)))
        if self.game.state == "playing" and self.world.ball_frozen_at is None:
            for ev in self.referee.observe(bx, by, self.world.sim_time):
                self.events_pending.append(ev)
                self.recorder.write("/referee", ev, self.world.sim_time)
                if ev.kind == "goal":
                    scorer = "red" if next((t.team for t in self.game.teams if t.goal_colour == ev.goal_colour), "blue") == "blue" else "blue"
                    self.goals.append({"team": scorer, "player": ev.last_touch_player if ev.last_touch_team == scorer else 0,
                                       "sim_time": round(ev.sim_time, 3)})
        self.tick += 1
        if self.tick % 100 == 0:
            self.status_pub.put(pack(self.status()))

    def status(self) -> MatchStatus:
        return MatchStatus(tick=self.tick, sim_time=self.world.sim_time, wall_time=time.monotonic() - self.wall_start,
                           finished=self.game_over, active_agents=list(self.active), lost_agents=list(self.lost))

    def run(self) -> None:
        self.wait_for_participants()
        self.wall_start = time.monotonic()
        realtime = self.config.mode == "realtime"
        while not self.game_over and self.world.sim_time < self.config.max_sim_seconds:
            self.step_tick()
            if realtime:
                ahead = self.tick * TICK_SECONDS - (time.monotonic() - self.wall_start)
                if ahead > 0:
                    time.sleep(ahead)
        # one last exchange so the controller's final state is logged
        self.status_pub.put(pack(self.status()))

    def summary(self) -> dict:
        wall = time.monotonic() - self.wall_start if self.wall_start else 0.0
        return {
            "ticks": self.tick, "sim_seconds": round(self.world.sim_time, 3), "wall_seconds": round(wall, 3),
            "goals": self.goals, "ball_trajectory_sha256": self.ball_hash.hexdigest(),
            "frames_sent": self.frames_sent, "frames_answered": self.frames_answered,
            "falls": {k: r.falls for k, r in self.world.robots.items()}, "lost_agents": self.lost, "readmitted_agents": self.readmitted, "game_over": self.game_over,
            "tick_ms": {k: round(v / max(1, self.tick) * 1000.0, 4) for k, v in self.timing.items()},
            "rejected": self.rejections.summary(),
        }

    def stop_everyone(self) -> None:
        """End the match for every agent (a stop frame each); the game controller ends when this
        server's liveliness token goes."""
        for a in self.active:
            self.sensor_pubs[a].put(pack(SensorFrame(tick=STOP_TICK)))
        time.sleep(0.3)  # let the stop frames arrive before the liveliness token goes

    def close(self) -> None:
        self.waker.close()
        undeclare_all(*self._subs, self.command_sub, self.reply_sub, self.token)
        self.world.close()
