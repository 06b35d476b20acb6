"""The simulator interface: connects an agent's core to the field server and game controller over Zenoh.

It receives the robot's sensor frame each tick (and the ground truth when a configured provider
needs it), the game state, and writes them into memory; after the core has run, it sends the
`MotionCommand` back. Zenoh callbacks only store bytes and wake the main loop; all decoding and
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

import threading
import time

import zenoh

from agent.interfaces.simulated_camera import SimulatedCamera
from agent.memory.blocks import FrameInfo, GameState, MotionCommand, RobotIdentity, TeamMessageOut, TeamMessagesIn
from agent.runtime import AgentRuntime
from logs.recorder import Recorder
from teamcomm.channel import TeamChannel
from spl.bus import FIELD_SERVER_ROLE, Keys, Waker, agent_role, undeclare_all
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
GAME_STATES_AHEAD = 64
"""Game-state sequence numbers kept ahead of the one in use (further ones are refused)."""
CANDIDATES = 4
"""Game states kept per sequence number (the game controller's, and whatever else came)."""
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
        self.token = session.liveliness().declare_token(keys.alive(agent_role(team, player)))

    def _on_game_state(self, sample: zenoh.Sample) -> None:
        data = sample.payload.to_bytes()
        try:
            gs = unpack(GameState, data)
            with self.cv:
                current = self.current_game_state
                if current is not None and gs.sequence == current.sequence:
                    # the game controller republishes the state in use (2 Hz): it must say the same
                    check_game_state_step(current, gs)
                    return
                if gs.sequence < self.floor_gc_seq:
                    raise RecordError(f"game state {gs.sequence} older than the one in use ({self.floor_gc_seq})", "out_of_order")
                if gs.sequence > self.floor_gc_seq + GAME_STATES_AHEAD:
                    raise RecordError(f"game state {gs.sequence} far ahead of the one in use ({self.floor_gc_seq})", "jump")
                kept = self.game_states.setdefault(gs.sequence, [])
                if len(kept) >= CANDIDATES:
                    raise RecordError(f"more than {CANDIDATES} game states with sequence {gs.sequence}", "flood")
                kept.append((gs, data))
                self.latest_gc_seq = max(self.latest_gc_seq, gs.sequence)
                self.cv.notify_all()
        except RecordError as exc:
            self.rejections.refuse(self.keys.game_state, exc, data)

    def plausible_game_state(self, seq: int, prev: GameState, elapsed: float | None) -> GameState | None:
        """The first game state received under `seq` that may follow `prev` (the others are
        refused and dropped), or None. Call with `cv` held."""
        kept = self.game_states.get(seq)
        while kept:
            gs, data = kept[0]
            try:
                check_game_state_step(prev if prev.teams else None, gs, elapsed)
                return gs
            except RecordError as exc:
                kept.pop(0)
                self.rejections.refuse(self.keys.game_state, exc, data)
        return None

    def use_game_state(self, gs: GameState) -> None:
        """`gs` is now in use: older sequence numbers are forgotten, republications of it checked."""
        with self.cv:
            self.current_game_state = gs
            self.floor_gc_seq = max(self.floor_gc_seq, gs.sequence)
            for s in [s for s in self.game_states if s <= gs.sequence]:
                del self.game_states[s]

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

    def close(self) -> None:
        self.waker.close()
        undeclare_all(*self._subs, self.sensor_sub, self.truth_sub, self.token)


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
        recorder: Recorder | None = None,
        image_log_period: int = 0,
    ) -> None:
        self.runtime = runtime
        self.link = link
        self.rejections = link.rejections
        self.mode = mode
        self.frame_timeout = frame_timeout
        self.camera = camera
        self.team = team
        self.recorder = recorder
        self.image_log_period = image_log_period
        """Log every Nth camera image (0: none)."""
        self.game_state = GameState()
        self.last_tick = -1
        self.last_frame: SensorFrame | None = None
        self.skipped_frames = 0
        self.camera_name = "top"
        self.team_ready = team is None
        self.team_events = 0
        self.team_pending: list = []
        self.joined_late = False
        """This process joined a match already running (a restart): it cannot wait for what was
        published before it subscribed, so it takes game states, truth and team messages as they come."""
        self._truth: dict[int, TruthFrame] = {}
        self._last_progress = time.monotonic()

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
            if frame.tick not in (STOP_TICK, WAKE_TICK):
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
        link = self.link
        prev = self.game_state
        if seq == prev.sequence and prev.received_tick >= 0:
            return  # the state in use
        elapsed = (tick - prev.received_tick) * TICK_SECONDS if prev.received_tick >= 0 else None
        gs = None
        with link.cv:
            if self.mode == "lockstep" and not (self.joined_late and seq not in link.game_states):
                if seq != 0 or seq in link.game_states:
                    found = link.cv.wait_for(lambda: link.plausible_game_state(seq, prev, elapsed) is not None or (seq == 0 and not link.game_states.get(0)),
                                             self.frame_timeout)
                    if not found:
                        raise TimeoutError(f"game state {seq} never arrived")
                gs = link.plausible_game_state(seq, prev, elapsed)
            else:
                for s in sorted((s for s in link.game_states if s >= prev.sequence), reverse=True):
                    gs = link.plausible_game_state(s, prev, elapsed)
                    if gs is not None:
                        break
        if gs is not None and (gs.sequence != prev.sequence or prev.received_tick < 0):
            link.use_game_state(gs)
            gs = unpack(GameState, pack(gs))  # memory's own copy
            gs.received_tick = tick
            self.game_state = gs
            self.runtime.memory.set(gs)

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
        frame = self._next_frame()
        if frame is None:
            return False
        if self.last_tick < 0 and frame.tick > 0:
            self.joined_late = True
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
                    if self.recorder is not None and self.image_log_period > 0 and frame.camera_index % self.image_log_period == 0:
                        self.recorder.write("/CameraImage", image, frame.sim_time)
        self.runtime.step()
        cmd = mem.get(MotionCommand)
        cmd.tick = frame.tick
        self.camera_name = cmd.camera or "top"
        team_seq = 0
        if self.team is not None:
            if mem.has(TeamMessageOut):
                self._log_team_events(self.team.send(mem.get(TeamMessageOut), frame.tick, frame.sim_time), frame.sim_time)
            team_seq = self.team.last_sent_seq
        self.link.send(CommandFrame(tick=frame.tick, command=cmd, team_sequence=team_seq))
        self.last_tick = frame.tick
        self.last_frame = frame
        return True

    def run(self, max_wall: float | None = None) -> None:
        start = time.monotonic()
        while self.run_tick():
            if max_wall is not None and time.monotonic() - start > max_wall:
                break
