"""The agents' simulator interface takes the game state from GameController packets."""

import io
import threading

from agent.interfaces.simulator import SimulatorInterface, SimulatorLink
from agent.memory.blocks import GameState, RobotIdentity, TeamInfo
from agent.memory.memory import Memory
from spl import gc_packet
from spl.bus import Keys
from spl.intake import Rejections
from teamcomm.budget import BudgetPolicy


class FakeLink:
    """What the interface reads of its Zenoh link: packets by 8-bit number (candidates in order of
    arrival), the first plausible one taken."""

    plausible_game_state = SimulatorLink.plausible_game_state

    def __init__(self):
        self.cv = threading.Condition()
        self.keys = Keys("m")
        self.rejections = Rejections("spl agent red-2", stream=io.StringIO())
        self.game_states = {}
        self.latest_packet = None
        self.latest_gc_seq = -1

    def put(self, data):
        gs = gc_packet.decode_game_state(data)
        self.game_states.setdefault(gs.sequence, []).append(data)
        self.latest_packet, self.latest_gc_seq = data, gs.sequence

    def wait(self, predicate, timeout):
        return predicate()


class FakeRuntime:
    def __init__(self):
        self.memory = Memory()
        self.identity = RobotIdentity(team="red", player=2, team_number=2)


class FakeTeam:
    def __init__(self):
        self.policy = BudgetPolicy(team_budget=1200, players=4)
        self.teammates = (1, 3, 4)


def state(score, budget):
    return GameState(state="playing", kicking_team="red", secs_remaining=50, teams=[
        TeamInfo(team="blue", team_number=1, goal_colour="blue", penalties=[0] * 4, secs_till_unpenalised=[0] * 4, message_budget=1200),
        TeamInfo(team="red", team_number=2, goal_colour="yellow", score=score, penalties=[0, 2, 0, 0], secs_till_unpenalised=[0, 12, 0, 0],
                 message_budget=budget)])


def test_the_packet_the_frame_names_becomes_the_game_state_block_and_drives_the_budget():
    link, runtime, team = FakeLink(), FakeRuntime(), FakeTeam()
    iface = SimulatorInterface(runtime, link, team=team)
    iface.team_ready = True
    link.put(gc_packet.encode_game_state(state(0, 1200), 44))
    iface._game_state_for(44, tick=10)
    assert runtime.memory.get(GameState).sequence == 44
    link.put(gc_packet.encode_game_state(state(1, 1200), 150))
    iface._game_state_for(150, tick=15)
    # packet 44 is behind: gone, so that packet 300 (the same 8-bit number) is never mistaken for it
    assert 44 not in link.game_states and runtime.memory.get(GameState).team_info("red").score == 1
    link.put(gc_packet.encode_game_state(state(2, 1200), 250))
    iface._game_state_for(250, tick=18)
    link.put(gc_packet.encode_game_state(state(3, 400), 300))
    iface._game_state_for(300, tick=20)
    gs = runtime.memory.get(GameState)
    assert gs.sequence == 300 and gs.received_tick == 20 and gs.team_info("red").score == 3
    assert gs.team_info("red").penalties == [0, 2, 0, 0] and gs.team_info("red").secs_till_unpenalised == [0, 12, 0, 0]
    assert team.policy.remaining == 100  # 400 left for the team, a quarter for this robot
    assert link.rejections.count() == 0
