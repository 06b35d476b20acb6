"""The field server: owns simulated time, runs the physics and the automatic referee.

Per tick (10 ms), see `spl.protocol` for the exchange. The server logs the ground truth, the
referee's events, the placements and the game states it received to `field.mcap` (with the
Foxglove views of them, see `field_server.log_view`), and writes
`field.summary.json` at the end (goals, ticks, ball trajectory hash, agents).
"""

from __future__ import annotations

import hashlib
import struct
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import zenoh

from spl import gc_packet
from spl.rules import attack_sign, initial_position
from spl.messages import GameState
from spl.udp import drain, receiver
from field_server.officiating import Officials
from field_server.referee import RefereeParams
from field_server.body_model import camera_due, fall_event_records
from field_server.world import TICK_SECONDS, FieldWorld, WalkNoise
from field_server.log_view import FieldLog
from spl.cliutil import InjectedFault
from spl.bus import FIELD_SERVER_ROLE, GAMECONTROLLER_ROLE, Keys, MissingReport, Waker, agent_role, undeclare_all
from spl.intake import Rejections
from spl.messages import MotionCommand
from spl.plausibility import check_game_state_step, check_motion_command, check_placement, check_team_sequence
from spl.protocol import GC_PERIOD_TICKS, ClockFrame, CommandFrame, ControllerReply, FrameTick, MatchStatus, RefereeEvent, SensorFrame, TruthFrame
from spl.records import RecordError, pack, unpack

STOP_TICK = -1
"""Tick of the sensor frame that ends the match for an agent."""
WAKE_TICK = -2
"""Tick of the marker messages that wake the main loop (see `spl.bus.Waker`)."""


def _split(name: str) -> tuple[str, int]:
    team, player = name.split("-")
    return team, int(player)


_ROLES: dict[str, str] = {}
_TEAMS: dict[str, str] = {}


def _team(name: str) -> str:
    """The team of an agent named `team-player` (computed once per name)."""
    team = _TEAMS.get(name)
    if team is None:
        team = _TEAMS[name] = _split(name)[0]
    return team


def _role(name: str) -> str:
    """The liveliness role of an agent named `team-player` (computed once per name)."""
    role = _ROLES.get(name)
    if role is None:
        role = _ROLES[name] = agent_role(*_split(name))
    return role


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
    resend_seconds: float = 2.0
    """s (wall clock) after which a lockstep tick's frames go again to the agents that have not
    answered: a frame lost while a new subscriber's route was still being set up does not stall
    the match until the agent is dropped (agents answer a repeated tick with the same command)."""
    readmit: bool = True
    """Let an agent that left come back (its process was restarted)."""
    max_sim_seconds: float = 7200.0
    """Safety limit of simulated time."""
    team_lost_timeout: float = 10.0
    """Wall s a team that started with robots may have none active (a restart may bring one
    back) before the match ends as lost."""
    out_dir: str = "runs"
    referee: RefereeParams = field(default_factory=RefereeParams)
    """The penalty rules' thresholds (config/referee.toml)."""
    external_gc: bool = False
    """Follow a GameController broadcasting on UDP instead of our game controller process."""
    udp_port: int = gc_packet.GAMECONTROLLER_DATA_PORT
    """External GameController: the UDP port its packets arrive on."""
    team_numbers: tuple[int, int] = (1, 2)
    """GameController team numbers of blue and red."""
    halves: int = 2
    """External GameController: the game is over when this half finishes."""
    raise_at_tick: int = -1
    """Fault injection: die of an exception at this tick (-1: never)."""


class ParticipantMissing(RuntimeError):
    """A process the match needs never joined, or left, or stopped answering."""


class TeamLost(RuntimeError):
    """Every robot of a team that started the match has stopped: the match cannot go on."""


class MatchStopped(RuntimeError):
    """A stop request (`control/stop`) ended the match before its end."""


class FieldServer:
    def __init__(self, session: zenoh.Session, config: ServerConfig, recorder: FieldLog) -> None:
        self.session = session
        self.endpoints: list[str] = []
        """Where its session listens or connects (named when a participant is missing)."""
        self.config = config
        self.keys = Keys(config.match_id)
        self.recorder = recorder
        ss = np.random.SeedSequence(config.seed, spawn_key=(100,))
        self.rng = np.random.default_rng(ss)
        self.world = FieldWorld(self.rng)
        self.officials = Officials(self.world, config.referee, advisory=config.external_gc)
        self.team_sent = {"blue": 0, "red": 0}
        """team messages each team has sent (the GameController's message budget counts them)"""
        self.external = None
        if config.external_gc:
            self.external = receiver(config.udp_port)
            self.packet_filter = gc_packet.PacketFilter(config.team_numbers)
            self.unwrapper = gc_packet.SequenceUnwrapper()
            self.state_pub = session.declare_publisher(self.keys.game_state, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.cv = threading.Condition()
        self.rejections = Rejections("spl field-server", sink=recorder, clock=lambda: self.world.sim_time)
        self.command_ticks: dict[str, int] = {a: -1 for a in config.agents}
        """Tick of the last command accepted from each agent (its team sequence is checked against it)."""
        self.stop_requested = threading.Event()
        self.team_empty_since: dict[str, float] = {}
        self.alive: set[str] = set()
        self.alive_changes = 0
        """Changes of `alive` so far (a loop that copied `alive` looks again when this moved)."""
        self._command_names: dict[str, str] = {}
        """Command key -> robot name, for the robots of this match."""
        self.lost: list[str] = []
        self.readmitted: list[str] = []
        self.departed: set[str] = set()
        """Agents whose liveliness token went away (their process stopped)."""
        self.active: list[str] = []
        self.game = GameState()
        self.gc_sequence = 0
        self.game_over = False
        self.tick = 0
        self.events_pending: list[RefereeEvent] = []
        self.frames_sent: dict[str, int] = {a: 0 for a in config.agents}
        self.frames_answered: dict[str, int] = {a: 0 for a in config.agents}
        self.frames_resent = 0
        """Frames sent again because an agent had not answered its tick (lockstep)."""
        self._last_truth: bytes | None = None
        self._last_frames: dict[str, bytes] = {}
        self.team_sequences: dict[str, int] = {a: 0 for a in config.agents}
        self.ball_hash = hashlib.sha256()
        self.wall_start = 0.0
        self.cpu_start = 0.0
        """Process CPU time (all threads) when the first tick started."""
        self.timing = {"controller": 0.0, "publish": 0.0, "log_truth": 0.0, "wait_agents": 0.0, "physics": 0.0}
        """Wall seconds spent in each phase of the tick loop (log_truth: writing the truth frame and its
        views to the log, after the frames are out, while the agents compute)."""
        self.timing_cpu = dict.fromkeys(self.timing, 0.0)
        """CPU seconds of the main thread in each phase (wait_agents: decoding and checking the commands)."""
        self._truth_to_log: TruthFrame | None = None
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
                self.world.add_robot(team, player, x, y, th, WalkNoise.draw(self.rng))
                if f"{team}-{player}" not in self.config.agents:
                    self.world.robots[f"{team}-{player}"].active = False
                    self.world.remove_robot_from_field(f"{team}-{player}")

    # ---- callbacks (store and notify only) ----------------------------------------------------------
    def _on_alive(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        role = key.split("/alive/", 1)[-1]
        with self.cv:
            self.alive_changes += 1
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
        roles = [] if self.config.external_gc else [GAMECONTROLLER_ROLE]
        for a in self.config.agents:
            team, player = a.split("-")
            roles.append(agent_role(team, int(player)))
        return roles

    def wait_for_participants(self) -> None:
        roles = self.expected_roles()
        report = MissingReport("spl field-server", self.session, lambda: [r for r in roles if r not in self.alive], self.endpoints)
        try:
            with self.cv:
                ok = self.cv.wait_for(lambda: all(r in self.alive for r in roles), self.config.start_timeout)
                if not ok:
                    missing = [r for r in roles if r not in self.alive]
                    raise ParticipantMissing("never joined: " + ", ".join(missing))
        finally:
            report.close()
        self.active = list(self.config.agents)
        if self.external is not None:
            print(f"spl field-server: every robot joined; waiting for GameController packets on UDP port {self.config.udp_port}",
                  file=sys.stderr, flush=True)
            deadline = time.monotonic() + self.config.start_timeout
            while self.gc_sequence == 0 and not self._follow_external():
                if time.monotonic() > deadline:
                    raise ParticipantMissing(f"no GameController packet on UDP port {self.config.udp_port} within {self.config.start_timeout:.0f} s")
                time.sleep(0.05)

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
        placements = self.officials.apply_reply(reply)
        if self.game.state != prev_state:
            self.recorder.write("/game_state", self.game, self.world.sim_time)
        self._record_officials()
        for pc in placements:
            self.recorder.write("/placements", pc, self.world.sim_time)

    def _record_officials(self) -> None:
        for ev in self.officials.take_records():
            self.recorder.write("/referee", ev, self.world.sim_time)

    # ---- following an external GameController --------------------------------------------------------
    def _follow_external(self) -> bool:
        """Take the GameController packets that arrived; True when one was accepted."""
        took = False
        for data, sender in drain(self.external):
            gs = self.packet_filter.decode(data)
            if gs is None:
                why = self.packet_filter.last_error
                if sum(self.packet_filter.rejected.values()) <= 5:
                    print(f"spl field-server: rejected a GameController packet from {sender[0]}:{sender[1]} ({why})", file=sys.stderr)
                self.recorder.write("/referee", RefereeEvent(kind="packet_rejected", evidence=why, sim_time=self.world.sim_time), self.world.sim_time)
                continue
            full = self.unwrapper.unwrap(gs.sequence, hint=self.gc_sequence)
            gs.sequence = full
            self.state_pub.put(data)  # the agents decode the same bytes
            self.gc_sequence = full
            self._follow_state(gs)
            took = True
        return took

    def _follow_state(self, gs: GameState) -> None:
        """The external GameController's state: the officials place the ball and robots."""
        prev = self.game
        w = self.world
        placements = self.officials.follow(gs)
        self.game = gs
        if gs.state != prev.state or not prev.teams:
            self.recorder.write("/game_state", gs, w.sim_time)
        self._record_officials()
        for pc in placements:
            self.recorder.write("/placements", pc, w.sim_time)
        if gs.state == "finished" and (self.config.halves == 1 or not gs.first_half):
            self.game_over = True

    def _exchange_with_controller(self) -> None:
        if self.external is not None:
            self._follow_external()
            self.events_pending = []
            return
        lockstep = self.config.mode == "lockstep"
        clock = ClockFrame(tick=self.tick, sim_time=self.world.sim_time, events=self.events_pending,
                           team_messages=[self.team_sent["blue"], self.team_sent["red"]])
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
        name = self._command_names.get(key)
        if name is None:
            parts = key.split("/")
            name = f"{parts[-3]}-{parts[-2]}" if len(parts) >= 3 else ""
            if name in self.frames_sent:
                self._command_names[key] = name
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
            resend = min(self.config.resend_seconds, self.config.command_timeout)
            self.waker.watch(resend, self._wake_key, self._wake_command)
            started = time.monotonic()
            resent = 0
            seen_changes = -1
            waiting: list[str] = []
            while True:
                if seen_changes != self.alive_changes:
                    # who is alive is looked at again only when it changed
                    with self.cv:
                        alive = set(self.alive)
                        seen_changes = self.alive_changes
                    waiting = [a for a in self.active if a not in decoded and _role(a) in alive]
                elif waiting:
                    waiting = [a for a in waiting if a not in decoded]
                if not waiting:
                    break
                woken = self._take_command(self.command_sub.recv(), decoded)
                if woken and self.stop_requested.is_set():
                    raise MatchStopped("stopped by a control/stop request")
                if not woken:
                    continue
                seen_changes = -1  # woken (someone left, a drop, a resend): everything looked at again
                waited = time.monotonic() - started
                if waited >= self.config.command_timeout:
                    # alive but silent for the whole timeout: treated as crashed
                    for a in waiting:
                        if a not in decoded:
                            self._drop_agent(a)
                elif waited >= resend * (resent + 1):
                    resent += 1
                    self._resend_frames([a for a in waiting if a not in decoded])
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
                if _role(a) not in alive:
                    self._drop_agent(a)
                continue
            self.frames_answered[a] += 1
            c = cf.command
            self.world.set_command(a, c.walk_vx, c.walk_vy, c.walk_omega, c.joint_targets or None, c.kick_active, c.camera)
            old = self.team_sequences[a]
            self.team_sent[a.split("-")[0]] += cf.team_sequence - old if cf.team_sequence >= old else cf.team_sequence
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

    def _publish_frames(self) -> None:
        t = self.world.sim_time
        cam, idx = camera_due(self.tick)
        if cam:
            # the truth is what cognition-rate providers (oracle, renderer) need: one per camera frame
            truth = self.world.truth()
            frame = TruthFrame(tick=self.tick, truth=truth)
            self._last_truth = pack(frame)
            self.truth_pub.put(self._last_truth)
            self._truth_to_log = frame
        else:
            self._last_truth = None
        active = self.active
        ts = self.team_sequences
        team_seqs = {team: [ts.get(f"{team}-{p}", 0) for p in (1, 2, 3, 4)] for team in ("blue", "red")}
        tick, gc_sequence = self.tick, self.gc_sequence
        for a, sensors in zip(active, self.world.sensors_of(active)):
            sf = SensorFrame(tick=tick, sim_time=t, camera_frame=cam, camera_index=idx, sensors=sensors,
                             gc_sequence=gc_sequence, team_sequences=team_seqs[_team(a)])
            data = pack(sf)
            self._last_frames[a] = data
            self.sensor_pubs[a].put(data)
            self.frames_sent[a] += 1

    def _resend_frames(self, agents: list[str]) -> None:
        """The current tick's truth and sensor frames again, for agents that have not answered."""
        self.frames_resent += len(agents)
        if self._last_truth is not None:
            self.truth_pub.put(self._last_truth)
        for a in agents:
            data = self._last_frames.get(a)
            if data is not None:
                self.sensor_pubs[a].put(data)

    def _readmit(self) -> None:
        """A dropped agent whose process is back (restarted) re-enters from its sideline."""
        with self.cv:
            back = [a for a in self.lost if a not in self.active and a in self.departed and _role(a) in self.alive]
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
        c0 = time.thread_time()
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
        c1 = time.thread_time()
        self._publish_frames()
        t2 = time.perf_counter()
        c2 = time.thread_time()
        if self._truth_to_log is not None:
            # logged once every frame is out: the agents compute meanwhile
            self.recorder.write("/truth", self._truth_to_log, self._truth_to_log.truth.sim_time)
            self._truth_to_log = None
        t2b = time.perf_counter()
        c2b = time.thread_time()
        self._collect_commands()
        t3 = time.perf_counter()
        c3 = time.thread_time()
        self.world.step()
        events = self.officials.observe(self.world.sim_time, self.tick)
        t4 = time.perf_counter()
        c4 = time.thread_time()
        tm["controller"] += t1 - t0
        tm["publish"] += t2 - t1
        tm["log_truth"] += t2b - t2
        tm["wait_agents"] += t3 - t2b
        tm["physics"] += t4 - t3
        cm = self.timing_cpu
        cm["controller"] += c1 - c0
        cm["publish"] += c2 - c1
        cm["log_truth"] += c2b - c2
        cm["wait_agents"] += c3 - c2b
        cm["physics"] += c4 - c3
        bx, by, _, _ = self.world.ball_state()
        self.ball_hash.update(struct.pack("<2d", round(bx, 3), round(by, 3)))
        for ev in events:
            self.events_pending.append(ev)
            self.recorder.write("/referee", ev, self.world.sim_time)
        self._record_officials()
        self.tick += 1
        if self.tick % 100 == 0:
            self.status_pub.put(pack(self.status()))

    def status(self) -> MatchStatus:
        return MatchStatus(tick=self.tick, sim_time=self.world.sim_time, wall_time=time.monotonic() - self.wall_start,
                           finished=self.game_over, active_agents=list(self.active), lost_agents=list(self.lost))

    def run(self) -> None:
        self.wait_for_participants()
        self.wall_start = time.monotonic()
        self.cpu_start = time.process_time()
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
        cpu = time.process_time() - self.cpu_start if self.wall_start else 0.0
        serial = sum(v for k, v in self.timing.items() if k not in ("wait_agents", "log_truth"))
        serial_cpu = sum(v for k, v in self.timing_cpu.items() if k not in ("wait_agents", "log_truth"))
        return {
            "ticks": self.tick, "sim_seconds": round(self.world.sim_time, 3), "wall_seconds": round(wall, 3),
            "goals": self.officials.goals, "ball_trajectory_sha256": self.ball_hash.hexdigest(),
            "frames_sent": self.frames_sent, "frames_answered": self.frames_answered, "frames_resent": self.frames_resent,
            "falls": {k: r.falls for k, r in self.world.robots.items()},
            "fall_events": fall_event_records(self.world.fall_events), "lost_agents": self.lost, "readmitted_agents": self.readmitted, "game_over": self.game_over,
            "penalties": {k: dict(sorted(v.items())) for k, v in self.officials.penalty_counts.items()}, "penalty_calls": self.officials.penalty_calls,
            "score": {t.team: t.score for t in self.game.teams}, "team_messages": dict(self.team_sent),
            "external_gc_packets": self.packet_filter.summary() if self.external is not None else None,
            "tick_ms": {k: round(v / max(1, self.tick) * 1000.0, 4) for k, v in self.timing.items()},
            "serial_ms_per_tick": round(serial / max(1, self.tick) * 1000.0, 4),
            "tick_cpu_ms": {k: round(v / max(1, self.tick) * 1000.0, 4) for k, v in self.timing_cpu.items()},
            "serial_cpu_ms_per_tick": round(serial_cpu / max(1, self.tick) * 1000.0, 4),
            "cpu_seconds": round(cpu, 3),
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
        if self.external is not None:
            self.external.close()
        self.world.close()
