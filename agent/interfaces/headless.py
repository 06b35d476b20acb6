"""The headless interface: fills a robot's memory in a one-process game, the way the simulator
interface does in a match.

A headless game (`tools.sim`) owns the light world, the game controller and the referee, and calls
`tick(...)` on every robot's interface each 10 ms tick with what the field server would have sent:
the robot's sensor readings (on camera ticks), the truth of the tick (camera ticks, only used when a
configured provider requires it), and the game controller's state. As in a match:

- `FrameInfo`, `SensorReadings`, the truth and the modules' run happen on camera ticks (30 Hz); the
  configured motion modules, if any run on the motion thread, run every tick;
- `GameState` is written when its sequence number changes, with the tick it arrived;
- team messages go through the robot's `TeamEndpoint` (the real codec and seeded radio): the
  endpoint hands over each message at its delivery tick, and cognition gets every message
  delivered since its previous frame in `TeamMessagesIn`; `TeamMessageOut` is offered to the send
  policy every tick;
- the `MotionCommand` the modules wrote is returned for the world to carry out.
"""

from __future__ import annotations

from typing import Callable

from agent.memory.blocks import FrameInfo, GameState, MotionCommand, SensorReadings, TeamMessageOut, TeamMessagesIn
from agent.runtime import AgentRuntime
from spl.messages import GroundTruth
from spl.records import decode, encode
from teamcomm.endpoint import TeamEndpoint


class HeadlessInterface:
    """One robot of a headless game: its runtime, its team endpoint, what it has been told."""

    def __init__(self, runtime: AgentRuntime, team: TeamEndpoint | None = None) -> None:
        self.runtime = runtime
        self.team = team
        self.memory = runtime.memory
        self.needs_truth = runtime.needs_truth
        self.runs_every_tick = runtime.has_motion_modules
        self.game_sequence = -1
        self.team_pending: list = []
        self.team_events = 0
        self.command = MotionCommand()
        self.frames = 0

    def set_game_state(self, game_state: GameState, tick: int) -> None:
        """The game controller's current state; the robot keeps its own copy, as if it had received it."""
        if game_state.sequence != self.game_sequence:
            self.game_sequence = game_state.sequence
            own = decode(GameState, encode(game_state))
            own.received_tick = tick
            self.memory.set(own)

    def _receive(self, tick: int, sim_time: float, camera_frame: bool) -> None:
        received, events = self.team.receive(tick, sim_time)
        self.team_events += len(events)
        self.team_pending.extend(received.messages)
        if camera_frame:
            self.memory.set(TeamMessagesIn(messages=self.team_pending, latest=received.latest))
            self.team_pending = []

    def tick(self, tick: int, sim_time: float, camera_frame: bool, camera_index: int,
             sensors: Callable[[], SensorReadings], truth: GroundTruth | None) -> MotionCommand | None:
        """One tick; returns a new motion command when the modules ran, else None (keep the last one)."""
        mem = self.memory
        team = self.team
        if not camera_frame and not self.runs_every_tick:
            # between camera frames with no motion-thread modules: the team messages alone
            if team is not None:
                if team.due_by(tick):
                    self._receive(tick, sim_time, False)
                if team.policy.may_send_at(sim_time) and mem.has(TeamMessageOut):
                    self.team_events += len(team.send(mem.get(TeamMessageOut), tick, sim_time))
            return None
        if team is not None and (camera_frame or team.due_by(tick)):
            self._receive(tick, sim_time, camera_frame)
        mem.set(FrameInfo(tick=tick, sim_time=sim_time, camera_frame=camera_frame, camera_index=camera_index))
        mem.set(sensors())
        if camera_frame and self.needs_truth and truth is not None:
            mem.set(truth)
        self.runtime.step()
        cmd = mem.get(MotionCommand)
        cmd.tick = tick
        self.command = cmd
        if camera_frame:
            self.frames += 1
        if team is not None and team.policy.may_send_at(sim_time) and mem.has(TeamMessageOut):
            self.team_events += len(team.send(mem.get(TeamMessageOut), tick, sim_time))
        return cmd
