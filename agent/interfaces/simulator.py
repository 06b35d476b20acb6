"""The simulator interface: connects an agent's core to the field server and game controller over Zenoh.

It receives the robot's sensor frame each tick (and the ground truth when a configured provider
needs it), the game state (the GameController's RGme packet, decoded by `spl.gc_packet`), and
writes them into memory; after the core has run, it sends the `MotionCommand` back, and every
0.5 s of simulated time the robot's status packet (RGrt) to the game controller (over Zenoh and,
with a `StatusSender` on UDP, to the port 3939 of whoever broadcasts the game state). Zenoh callbacks only store bytes and wake the main loop; all decoding and
logic happen in the main thread.

Lockstep: before running tick T the interface waits for the sensor frame of T, the truth of T
(if needed) and the game state the frame names, so every run sees the same inputs. Realtime: it
takes the newest sensor frame and whatever game state it has; stale frames are skipped.

Whatever arrives is checked before it is used (`spl.plausibility`): a frame that does not decode,
holds a NaN, goes back in time or leaps ahead, a game state whose score or clock jumps, a truth
frame with impossible positions, are refused, counted per key and reason (`spl.intake`), and the
loop goes on waiting for the real one. A stop frame is obeyed only when the field server then
leaves the match.
"""

from __future__ import annotations

import math
import threading
import time

import zenoh

from agent.interfaces.simulated_camera import SimulatedCamera
from agent.memory.blocks import BallModel, FrameInfo, GameState, MotionCommand, RobotIdentity, RobotPose, SensorReadings, TeamMessageOut, TeamMessagesIn
from agent.runtime import AgentRuntime
from agent.interfaces.log_view import AgentLog
from teamcomm.channel import TeamChannel
from spl import gc_packet
from spl.bus import FIELD_SERVER_ROLE, Keys, Waker, agent_role, undeclare_all
from spl.rules import attack_sign
from spl.udp import drain, receiver, sender
from spl.intake import Rejections
from spl.plausibility import (
    TICK_SECONDS,
    check_frame_sequences,
    check_frame_time,
    check_game_state_step,
    check_sensor_readings,
    check_tick_order,
    check_truth,
)
from spl.protocol import CommandFrame, FrameTick, SensorFrame, TruthFrame
from spl.records import RecordError, pack, unpack


STOP_TICK = -1
"""A sensor frame with this tick ends the match for the agent."""
WAKE_TICK = -2
"""A sensor frame with this tick only wakes the loop (the field server left, or nothing came)."""
STATUS_PERIOD_TICKS = 50
"""Ticks between robot status packets (2 Hz)."""
PACKET_WINDOW = 128
"""Packet numbers this far behind the one taken are old (8-bit numbers wrap)."""
STAGES = ("receive", "inputs", "modules", "answer", "log")
"""The stages of a tick whose main-thread CPU the interface counts: receiving and checking the
sensor frame, the other inputs (game state, team messages, truth, camera), the modules, composing
and sending the answer (team message included), writing the tick's log after the answer."""


class StatusSender:
    """UDP side of the status packets: listens to the game-state broadcasts to learn who sends
    them, and answers that address on the return port."""

    def __init__(self, data_port: int = gc_packet.GAMECONTROLLER_DATA_PORT, return_port: int = gc_packet.GAMECONTROLLER_RETURN_PORT) -> None:
        self.listen = receiver(data_port)
        self.out = sender(broadcast=False)
        self.return_port = return_port
        self.gc_address: str | None = None
        self.sent = 0

    def send(self, data: bytes) -> None:
        for _, addr in drain(self.listen):
            self.gc_address = addr[0]
        if self.gc_address is not None:
            try:
                self.out.sendto(data, (self.gc_address, self.return_port))
                self.sent += 1
            except OSError:
                pass

    def close(self) -> None:
        self.listen.close()
        self.out.close()
CANDIDATES = 4
"""Game-state packets kept per packet number (the game controller's, and whatever else came)."""
STOP_CONFIRM_SECONDS = 3.0
"""Wall s within which the field server must leave after a stop frame for the stop to count."""
TRUTH_AHEAD_TICKS = 100
"""Truth frames kept this many ticks ahead of the sensor frame in use (further ones are refused)."""


class SimulatorLink:
    """Zenoh side of the interface (subscriptions, publications, waiting).

    Sensor frames and truth frames arrive on channel receivers read by the main thread; the game
    state and liveliness arrive on callbacks that only store and notify.
    """

    def __init__(self, session: zenoh.Session, keys: Keys, identity: RobotIdentity, want_truth: bool, frame_timeout: float = 60.0,
                 rejections: Rejections | None = None) -> None:
        self.session = session
        self.keys = keys
        self.identity = identity
        self.rejections = rejections or Rejections(f"spl agent {identity.team}-{identity.player}")
        self.cv = threading.Condition()
        self.game_states: dict[int, list[tuple[GameState, bytes]]] = {}
        """Game states received, per sequence number (candidates in order of arrival)."""
        self.floor_gc_seq = 0
        """Lowest sequence number still kept (the one in use)."""
        self.current_game_state: GameState | None = None
        self.latest_gc_seq = -1
        self.latest_packet: bytes | None = None
        self.packets = gc_packet.PacketFilter((identity.team_number,) if identity.team_number else None)
        self.server_alive = False
        self.server_seen = False
        team, player = identity.team, identity.player
        self.sensor_key = keys.sensors(team, player)
        self.sensor_sub = session.declare_subscriber(self.sensor_key, zenoh.handlers.FifoChannel(100000))
        self.truth_sub = session.declare_subscriber(keys.truth, zenoh.handlers.FifoChannel(100000)) if want_truth else None
        self._subs = [
            session.declare_subscriber(keys.game_state, self._on_game_state),
            session.liveliness().declare_subscriber(keys.alive(FIELD_SERVER_ROLE), self._on_server_alive, history=True),
        ]
        self.waker = Waker(session)
        self.waker.watch(frame_timeout, self.sensor_key, pack(SensorFrame(tick=WAKE_TICK)))
        self.command_pub = session.declare_publisher(keys.command(team, player), express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.status_pub = session.declare_publisher(keys.gc_return(team, player))
        self.token = session.liveliness().declare_token(keys.alive(agent_role(team, player)))

    def _on_game_state(self, sample: zenoh.Sample) -> None:
        data = sample.payload.to_bytes()
        with self.cv:
            gs = self.packets.decode(data)
            if gs is None:
                self.rejections.refuse(self.keys.game_state, "malformed", data, self.packets.last_error)
                return
            # kept by 8-bit packet number; the main thread unwraps it against the frame's sequence
            # and takes the first candidate that may follow the state in use
            kept = self.game_states.setdefault(gs.sequence, [])
            if data in kept:
                return
            if len(kept) >= CANDIDATES:
                self.rejections.refuse(self.keys.game_state, RecordError(f"more than {CANDIDATES} game states with packet number {gs.sequence}", "flood"), data)
                return
            kept.append(data)
            self.latest_packet = data
            self.latest_gc_seq = gs.sequence
            self.cv.notify_all()

    def plausible_game_state(self, key: int, number: int, prev: GameState, elapsed: float | None) -> tuple[GameState, bytes] | None:
        """The first game state received under packet number `key` that, numbered `number`, may
        follow `prev` (the others are refused and dropped), or None. Call with `cv` held."""
        kept = self.game_states.get(key)
        while kept:
            data = kept[0]
            gs = gc_packet.decode_game_state(data)
            gs.sequence = number
            try:
                check_game_state_step(prev if prev.teams else None, gs, elapsed)
                return gs, data
            except RecordError as exc:
                kept.pop(0)
                if self.latest_packet is data:
                    self.latest_packet = kept[-1] if kept else None
                self.rejections.refuse(self.keys.game_state, exc, data)
        return None

    def _on_server_alive(self, sample: zenoh.Sample) -> None:
        alive = sample.kind == zenoh.SampleKind.PUT
        with self.cv:
            self.server_alive = alive
            self.server_seen = self.server_seen or alive
            self.cv.notify_all()
        if not alive:
            self.waker.wake(self.sensor_key, pack(SensorFrame(tick=WAKE_TICK)))

    def wait(self, predicate, timeout: float) -> bool:
        with self.cv:
            return self.cv.wait_for(predicate, timeout)

    def send(self, cmd: CommandFrame) -> None:
        self.command_pub.put(pack(cmd))
        self.waker.progress()

    def send_status(self, data: bytes) -> None:
        self.status_pub.put(data)

    def close(self) -> None:
        self.waker.close()
        undeclare_all(*self._subs, self.sensor_sub, self.truth_sub, self.status_pub, self.token)


def _peek_tick(data: bytes) -> int:
    """The tick of a packed frame, without building the rest of it."""
    try:
        return unpack(FrameTick, data).tick
    except RecordError:
        return -1


class SimulatorInterface:
    """Runs an `AgentRuntime` against the simulator, one tick at a time."""

    def __init__(
        self,
        runtime: AgentRuntime,
        link: SimulatorLink,
        mode: str = "lockstep",
        frame_timeout: float = 60.0,
        camera: SimulatedCamera | None = None,
        team: TeamChannel | None = None,
        recorder: AgentLog | None = None,
        status_udp: StatusSender | None = None,
    ) -> None:
        self.runtime = runtime
        self.link = link
        self.rejections = link.rejections
        self.mode = mode
        self.frame_timeout = frame_timeout
        self.camera = camera
        self.team = team
        self.recorder = recorder
        """The robot's log: it is handed the camera images and the team-communication events and
        decides, by its policy, what to write."""
        self.game_state = GameState()
        self.last_tick = -1
        self.last_command: CommandFrame | None = None
        """The answer to `last_tick`, sent again when the field server repeats that tick."""
        self.last_frame: SensorFrame | None = None
        self.skipped_frames = 0
        self.camera_name = "top"
        self.team_ready = team is None
        self.team_events = 0
        self.team_pending: list = []
        self.joined_late = False
        """This process joined a match already running (a restart): it cannot wait for what was
        published before it subscribed, so it takes game states, truth and team messages as they come."""
        self.status_udp = status_udp
        self.status_sent = 0
        self._truth: dict[int, TruthFrame] = {}
        self._last_progress = time.monotonic()
        self.answer_cpu = 0.0
        """CPU seconds of the main thread from a frame's arrival to its answer (the agent's part of a lockstep tick)."""
        self.answered = 0
        self.stage_cpu = dict.fromkeys(STAGES, 0.0)
        """CPU seconds of the main thread in each stage of a tick (see `STAGES`)."""

    # ---- sensor frames ------------------------------------------------------------------------------
    def _check_frame(self, frame: SensorFrame) -> None:
        check_frame_time(frame.tick, frame.sim_time)
        check_tick_order(frame.tick, self.last_tick, self.mode == "lockstep")
        last = self.last_frame
        check_frame_sequences(frame.gc_sequence, frame.team_sequences, frame.tick,
                              last.gc_sequence if last else -1, last.team_sequences if last else None, self.last_tick)
        check_sensor_readings(frame.sensors)

    def _decode_frame(self, data: bytes) -> SensorFrame | None:
        """The sensor frame in `data` (markers pass unchecked), or None: refused and counted."""
        try:
            frame = unpack(SensorFrame, data)
            if frame.tick not in (STOP_TICK, WAKE_TICK) and not (self.mode == "lockstep" and frame == self.last_frame):
                # (the field server repeats an unanswered lockstep tick as it was: answered again)
                self._check_frame(frame)
            return frame
        except RecordError as exc:
            self.rejections.refuse(self.link.sensor_key, exc, data)
            return None

    def _server_left(self) -> bool:
        return self.link.server_seen and not self.link.server_alive

    def _stop_confirmed(self) -> bool:
        """A stop frame ends the match only if the field server then leaves (it does right after
        sending one); a stop while it stays is refused."""
        link = self.link
        if link.wait(lambda: link.server_seen and not link.server_alive, STOP_CONFIRM_SECONDS):
            return True
        self.rejections.refuse(link.sensor_key, RecordError("a stop frame while the field server stays in the match", "implausible"),
                               pack(SensorFrame(tick=STOP_TICK)))
        return False

    def _next_frame(self) -> SensorFrame | None:
        link = self.link
        while True:
            data = link.sensor_sub.recv().payload.to_bytes()
            if self.mode == "realtime":
                # take the newest frame; a slow agent misses the ones in between
                while True:
                    more = link.sensor_sub.try_recv()
                    if more is None:
                        break
                    self.skipped_frames += 1
                    data = more.payload.to_bytes()
            frame = self._decode_frame(data)
            if frame is None:
                continue
            if frame.tick == STOP_TICK:
                if self._stop_confirmed():
                    return None
                continue
            if frame.tick == WAKE_TICK:
                if self._server_left():
                    # a stop frame sent just before the server left may still be queued
                    while True:
                        more = link.sensor_sub.try_recv()
                        if more is None:
                            break
                        if _peek_tick(more.payload.to_bytes()) == STOP_TICK:
                            return None
                    raise ConnectionError("the field server left the match")
                if time.monotonic() - self._last_progress >= self.frame_timeout:
                    raise TimeoutError(f"no sensor frame from the field server for {self.frame_timeout:.0f} s")
                continue
            self._last_progress = time.monotonic()
            return frame

    # ---- game state ---------------------------------------------------------------------------------
    def _game_state_for(self, seq: int, tick: int) -> None:
        """The game state the frame names by its (unwrapped) packet number `seq`."""
        link = self.link
        key = seq & 0xFF
        prev = self.game_state
        if seq == prev.sequence and prev.received_tick >= 0 and (self.mode == "lockstep" or link.latest_gc_seq == key):
            return  # the state in use
        elapsed = (tick - prev.received_tick) * TICK_SECONDS if prev.received_tick >= 0 else None
        found = None
        if self.mode == "lockstep" and not (self.joined_late and key not in link.game_states):
            if seq == 0:
                return
            with link.cv:
                if not link.cv.wait_for(lambda: link.plausible_game_state(key, seq, prev, elapsed) is not None, self.frame_timeout):
                    raise TimeoutError(f"game state {seq} never arrived")
                found = link.plausible_game_state(key, seq, prev, elapsed)
                for back in range(1, PACKET_WINDOW):
                    link.game_states.pop((seq - back) & 0xFF, None)
        else:
            with link.cv:
                if link.latest_packet is None:
                    return
                packet = link.latest_gc_seq
                number = prev.sequence + ((packet - prev.sequence) & 0xFF) if prev.received_tick >= 0 else packet
                if number == prev.sequence and prev.received_tick >= 0:
                    return
                found = link.plausible_game_state(packet, number, prev, elapsed)
        if found is None:
            return
        gs, data = found
        gs.received_tick = tick
        self.game_state = gs
        self.runtime.memory.set(gs)
        self._observe_budget(gs, data)

    def _observe_budget(self, gs: GameState, data: bytes) -> None:
        """The GameController's message budget drives the team-message budget policy."""
        policy = getattr(self.team, "policy", None)
        if policy is None or not hasattr(policy, "observe_team_budget") or len(data) != gc_packet.PACKET.size:
            return
        own = gs.team_info(self.runtime.identity.team)
        if own.team_number:
            policy.observe_team_budget(own.message_budget, players=len(self.team.teammates) + 1)

    def _status(self, frame: SensorFrame) -> None:
        """The robot status packet (RGrt), pose in the frame of the goal the robot attacks."""
        mem = self.runtime.memory
        ident = self.runtime.identity
        sign = attack_sign(self.game_state, ident.team)
        pose = mem.get(RobotPose) if mem.has(RobotPose) else RobotPose()
        ball = mem.get(BallModel) if mem.has(BallModel) else BallModel()
        fallen = mem.get(SensorReadings).fallen if mem.has(SensorReadings) else False
        seen = ball.valid and math.isfinite(ball.age) and ball.age < 1e6
        st = gc_packet.RobotStatus(player=ident.player, team_number=ident.team_number, fallen=1 if fallen else 0,
                                   x=pose.x * sign, y=pose.y * sign, theta=math.remainder(pose.theta + (0.0 if sign > 0 else math.pi), 2 * math.pi),
                                   ball_age=ball.age if seen else -1.0, ball_x=ball.rel_x if seen else 0.0, ball_y=ball.rel_y if seen else 0.0)
        data = gc_packet.pack_status(st)
        self.link.send_status(data)
        if self.status_udp is not None:
            self.status_udp.send(data)
        self.status_sent += 1

    # ---- truth --------------------------------------------------------------------------------------
    def _take_truth(self, raw: bytes, tick: int) -> None:
        """Keep a received truth frame for its tick, if it is plausible and not too far ahead."""
        key = self.link.keys.truth
        try:
            tf = unpack(TruthFrame, raw)
            check_frame_time(tf.tick, tf.truth.sim_time)
            if tf.tick > tick + TRUTH_AHEAD_TICKS:
                raise RecordError(f"truth for tick {tf.tick} while at tick {tick}", "jump")
            check_truth(tf.truth)
        except RecordError as exc:
            self.rejections.refuse(key, exc, raw)
            return
        if tf.tick < tick:
            return  # a frame this agent no longer needs (it joined late, or skipped ahead)
        if tf.tick in self._truth:
            if self._truth[tf.tick] == tf:
                return  # the field server repeated an unanswered tick
            self.rejections.refuse(key, RecordError(f"a second truth frame for tick {tf.tick}", "duplicate"), raw)
            return
        self._truth[tf.tick] = tf

    def _truth_for(self, tick: int):
        sub = self.link.truth_sub
        deadline = time.monotonic() + self.frame_timeout
        while True:
            while True:
                sample = sub.try_recv()
                if sample is None:
                    break
                self._take_truth(sample.payload.to_bytes(), tick)
            for t in [t for t in self._truth if t < tick]:
                del self._truth[t]
            if self.mode != "lockstep":
                # realtime: the newest truth up to this tick
                best = max((t for t in self._truth if t <= tick), default=None)
                return self._truth.pop(best).truth if best is not None else None
            tf = self._truth.pop(tick, None)
            if tf is not None:
                return tf.truth
            if self.joined_late:
                return None  # it was published before this process subscribed
            # the truth of a tick is published before its sensor frames: it is here or on its way
            if time.monotonic() > deadline:
                raise TimeoutError(f"ground truth for tick {tick} never arrived")
            time.sleep(0.0002)

    def _team_messages(self, frame: SensorFrame) -> None:
        """Receive what teammates sent, at the ticks the radio delivers it."""
        team = self.team
        if not self.team_ready:
            # before the first message: the teammates' channels must be up to hear it
            team.wait_for_teammates(timeout=self.frame_timeout)
            self.team_ready = True
        if self.mode == "lockstep" and not self.joined_late:
            seqs = {p: s for p, s in enumerate(frame.team_sequences, start=1) if p != self.runtime.identity.player}
            if not team.wait_for(seqs, self.frame_timeout, tick=frame.tick):
                raise TimeoutError(f"team messages {team.last_wait_missing} never arrived")
        received, events = team.receive(frame.tick, frame.sim_time)
        self._log_team_events(events, frame.sim_time)
        # cognition runs on camera frames: it gets every message delivered since the last one
        self.team_pending.extend(received.messages)
        if frame.camera_frame:
            self.runtime.memory.set(TeamMessagesIn(messages=self.team_pending, latest=received.latest))
            self.team_pending = []

    def _log_team_events(self, events, t: float) -> None:
        self.team_events += len(events)
        if self.recorder is not None:
            for ev in events:
                self.recorder.write("/teamcomm", ev, t)

    def run_tick(self) -> bool:
        """Wait for and process one tick; False when the match is over."""
        r0 = time.thread_time()
        frame = self._next_frame()
        if frame is None:
            return False
        if frame.tick <= self.last_tick and self.mode == "lockstep":
            # the field server sent a tick again (it had no answer yet): the same answer again
            if frame.tick == self.last_tick and self.last_command is not None:
                self.link.send(self.last_command)
            return True
        if self.last_tick < 0 and frame.tick > 0:
            self.joined_late = True
        c0 = time.thread_time()
        stages = self.stage_cpu
        stages["receive"] += c0 - r0
        hold = getattr(self.recorder, "hold", None)
        if hold is not None:
            hold()  # the tick's log is written after the answer is out (`AgentLog.hold`)
        mem = self.runtime.memory
        mem.set(FrameInfo(tick=frame.tick, sim_time=frame.sim_time, camera_frame=frame.camera_frame, camera_index=frame.camera_index))
        mem.set(frame.sensors)
        self._game_state_for(frame.gc_sequence, frame.tick)
        if self.team is not None:
            self._team_messages(frame)
        if frame.camera_frame and (self.runtime.needs_truth or self.camera is not None):
            truth = self._truth_for(frame.tick)
            if truth is not None:
                if self.runtime.needs_truth:
                    mem.set(truth)
                if self.camera is not None:
                    image = self.camera.capture(truth, frame.sensors, self.camera_name, frame.camera_index, frame.sim_time)
                    mem.set(image)
                    if self.recorder is not None:
                        self.recorder.image(image)
        c1 = time.thread_time()
        self.runtime.step()
        if self.recorder is not None:
            self.recorder.frame_done(mem)
        c2 = time.thread_time()
        cmd = mem.get(MotionCommand)
        if cmd.tick != frame.tick and hold is not None:
            self.recorder.release()  # what is held was written before the command got its tick
        cmd.tick = frame.tick
        self.camera_name = cmd.camera or "top"
        team_seq = 0
        if self.team is not None:
            if mem.has(TeamMessageOut):
                self._log_team_events(self.team.send(mem.get(TeamMessageOut), frame.tick, frame.sim_time), frame.sim_time)
            team_seq = self.team.last_sent_seq
        self.last_command = CommandFrame(tick=frame.tick, command=cmd, team_sequence=team_seq)
        self.link.send(self.last_command)
        c3 = time.thread_time()
        self.answer_cpu += c3 - c0
        self.answered += 1
        if hold is not None:
            self.recorder.release()
        c4 = time.thread_time()
        stages["inputs"] += c1 - c0
        stages["modules"] += c2 - c1
        stages["answer"] += c3 - c2
        stages["log"] += c4 - c3
        if frame.tick % STATUS_PERIOD_TICKS == 0:
            self._status(frame)
        self.last_tick = frame.tick
        self.last_frame = frame
        return True

    def run(self, max_wall: float | None = None) -> None:
        start = time.monotonic()
        while self.run_tick():
            if max_wall is not None and time.monotonic() - start > max_wall:
                break
