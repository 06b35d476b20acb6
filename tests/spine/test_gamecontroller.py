import pytest

from gamecontroller.state_machine import GameController, MatchRules
from spl.protocol import RefereeEvent


def run(gc, t0, t1, dt=0.1, events=None):
    out = []
    t = t0
    while t < t1 - 1e-9:
        t = round(t + dt, 6)
        out.append(gc.step(t, events.pop(0) if events else []))
    return out


def rules(**kw):
    base = dict(half_seconds=10.0, halves=2, initial_seconds=1.0, ready_seconds=2.0, set_seconds=1.0, half_time_seconds=1.0)
    base.update(kw)
    return MatchRules(**base)


def test_states_follow_simulated_time_through_two_halves():
    gc = GameController(rules())
    seen = []
    t = 0.0
    while not gc.game_over and t < 100:
        t = round(t + 0.1, 6)
        gc.step(t, [])
        if not seen or seen[-1] != (gc.state.state, gc.half):
            seen.append((gc.state.state, gc.half))
    assert [s for s, _ in seen] == ["initial", "ready", "set", "playing", "finished", "initial", "ready", "set", "playing", "finished"]
    assert gc.game_over and gc.half == 2
    # playing time only counts in playing: 1 + 2 + 1 + 10 per half, plus the half-time break
    assert t == pytest.approx(2 * (1 + 2 + 1 + 10) + 1, abs=0.15)


def test_kickoff_alternates_and_sides_swap_at_half_time():
    gc = GameController(rules(first_kickoff="red"))
    assert gc.state.kicking_team == "red"
    goals_first = {t.team: t.goal_colour for t in gc.state.teams}
    t = 0.0
    while gc.half == 1:
        t = round(t + 0.1, 6)
        gc.step(t, [])
    assert gc.state.kicking_team == "blue"
    assert {t.team: t.goal_colour for t in gc.state.teams} == {k: ("yellow" if v == "blue" else "blue") for k, v in goals_first.items()}


def test_goal_scores_for_the_attacker_and_gives_kickoff_to_the_conceding_team():
    gc = GameController(rules(first_kickoff="blue"))
    run(gc, 0, 4.5)
    assert gc.state.state == "playing"
    seq = gc.sequence
    changed, placements = gc.step(4.6, [RefereeEvent(kind="goal", goal_colour="yellow", last_touch_team="blue", last_touch_player=4, sim_time=4.55)])
    assert changed and gc.sequence == seq + 1
    assert gc.score() == {"blue": 1, "red": 0}
    assert gc.state.state == "ready" and gc.state.kicking_team == "red"
    assert [(g.team, g.player) for g in gc.goals] == [("blue", 4)]
    assert any(p.kind == "ball" and (p.x, p.y) == (0.0, 0.0) for p in placements)


def test_own_goal_counts_for_the_other_team_without_a_scorer():
    gc = GameController(rules())
    run(gc, 0, 4.5)
    gc.step(4.6, [RefereeEvent(kind="goal", goal_colour="blue", last_touch_team="blue", last_touch_player=2)])
    assert gc.score() == {"blue": 0, "red": 1} and gc.goals[0].player == 0


def test_events_outside_playing_are_ignored():
    gc = GameController(rules())
    gc.step(0.5, [RefereeEvent(kind="goal", goal_colour="yellow", last_touch_team="blue")])
    assert gc.score() == {"blue": 0, "red": 0}


def test_ball_out_is_placed_back_towards_the_kickers_own_goal():
    gc = GameController(rules())
    run(gc, 0, 4.5)
    # blue defends the blue goal (-x) in the first half
    _, placements = gc.step(4.6, [RefereeEvent(kind="ball_out", out_side="sideline", x=500, y=2100, last_touch_team="blue")])
    (p,) = placements
    assert p.kind == "ball" and p.x == pytest.approx(-500) and 0 < p.y < 2000
    _, placements = gc.step(4.7, [RefereeEvent(kind="ball_out", out_side="goal_line", x=3100, y=-1500, last_touch_team="red")])
    (p,) = placements  # red defends yellow (+x): a defender's ball out goes to the corner area
    assert p.x == pytest.approx(2000) and p.y < 0
    assert gc.state.state == "playing"


def test_a_robot_that_stops_is_penalized_for_pickup():
    gc = GameController(rules())
    changed, _ = gc.step(0.1, [RefereeEvent(kind="robot_inactive", team="red", player=3)])
    assert changed and gc.team("red").penalties == [0, 0, 8, 0]


@pytest.mark.parametrize("bad", [dict(half_seconds=-1), dict(halves=3), dict(ready_seconds=-2), dict(first_kickoff="green")])
def test_impossible_rules_are_refused(bad):
    with pytest.raises(ValueError):
        GameController(rules(**bad))


from spl.protocol import RefereeCommand  # noqa: E402


def playing(**kw):
    gc = GameController(rules(**kw))
    run(gc, 0, 4.5)
    assert gc.state.state == "playing"
    return gc


def test_a_called_penalty_takes_the_robot_out_for_the_removal_time():
    gc = playing(half_seconds=100.0)
    changed, _ = gc.step(4.6, [RefereeEvent(kind="penalty", penalty="player_pushing", team="blue", player=3, penalty_seconds=30.0)])
    assert changed and gc.team("blue").penalties == [0, 0, 2, 0] and gc.team("blue").secs_till_unpenalised[2] == 30
    run(gc, 4.6, 20.0)
    assert gc.team("blue").secs_till_unpenalised[2] == 15
    # a second call on a robot already out changes nothing
    gc.step(20.1, [RefereeEvent(kind="penalty", penalty="ball_holding", team="blue", player=3, penalty_seconds=30.0)])
    assert gc.team("blue").penalties[2] == 2
    run(gc, 20.1, 34.5)
    assert gc.team("blue").penalties[2] == 2
    seq = gc.sequence
    run(gc, 34.5, 34.7)
    assert gc.team("blue").penalties == [0, 0, 0, 0] and gc.team("blue").secs_till_unpenalised == [0, 0, 0, 0]
    assert gc.sequence == seq + 1
    assert [(p[1], p[2], p[3], p[4]) for p in gc.penalty_log] == [("blue", 3, "player_pushing", "referee")]


def test_the_removal_time_stands_still_outside_play_and_half_time_releases():
    gc = playing(half_seconds=10.0, half_time_seconds=1.0)
    gc.step(4.6, [RefereeEvent(kind="penalty", penalty="illegal_defender", team="red", player=2, penalty_seconds=30.0)])
    run(gc, 4.6, 14.5)  # the half ends after 10 s of play (at 14 s)
    assert gc.state.state == "finished" and gc.team("red").secs_till_unpenalised[1] == 21
    run(gc, 14.5, 14.9)
    assert gc.state.state == "finished" and gc.team("red").secs_till_unpenalised[1] == 21
    run(gc, 14.9, 15.5)
    assert gc.half == 2 and gc.team("red").penalties == [0, 0, 0, 0]


def command(gc, t, **kw):
    gc.commands.append(RefereeCommand(**kw))
    gc.answers.clear()
    changed, placements = gc.step(t, [])
    (cmd, why), = gc.answers
    return why, placements


def test_the_manual_referee_penalizes_and_releases():
    gc = playing()
    assert command(gc, 4.6, kind="penalize", team="blue", player=3, penalty="pushing")[0] == ""
    assert gc.team("blue").penalties[2] == 2 and gc.team("blue").secs_till_unpenalised[2] == 30
    assert "already penalized (player_pushing)" in command(gc, 4.7, kind="penalize", team="blue", player=3, penalty="holding")[0]
    assert command(gc, 4.8, kind="unpenalize", team="blue", player=3)[0] == ""
    assert gc.team("blue").penalties[2] == 0
    assert "not penalized" in command(gc, 4.9, kind="unpenalize", team="blue", player=3)[0]
    assert "unknown robot blue-7" in command(gc, 5.0, kind="penalize", team="blue", player=7, penalty="pushing")[0]
    assert "unknown penalty 'kicking'" in command(gc, 5.1, kind="penalize", team="red", player=1, penalty="kicking")[0]


def test_the_manual_referee_scores_and_moves_the_game_on():
    gc = GameController(rules(ready_seconds=100.0))
    assert "only while playing" in command(gc, 0.1, kind="goal", team="blue")[0]
    assert "cannot go from initial to playing" in command(gc, 0.2, kind="state", state="playing")[0]
    assert command(gc, 0.3, kind="kickoff", team="red")[0] == "" and gc.state.kicking_team == "red"
    assert command(gc, 0.4, kind="state", state="ready")[0] == "" and gc.state.state == "ready"
    why, placements = command(gc, 0.5, kind="state", state="set")
    assert why == "" and gc.state.state == "set" and any(p.kind == "kickoff_positions" and p.team == "red" for p in placements)
    assert command(gc, 0.6, kind="state", state="playing")[0] == "" and gc.state.state == "playing"
    assert "change before play starts" in command(gc, 0.7, kind="kickoff", team="blue")[0]
    why, placements = command(gc, 0.8, kind="goal", team="blue")
    assert why == "" and gc.score() == {"blue": 1, "red": 0} and gc.state.state == "ready" and gc.state.kicking_team == "red"
    assert [(g.team, g.player) for g in gc.goals] == [("blue", 0)]
    assert command(gc, 0.9, kind="state", state="finished")[0] == "" and gc.state.state == "finished" and not gc.game_over
    assert command(gc, 1.0, kind="state", state="initial")[0] == "" and gc.half == 2
    assert "unknown state 'halftime'" in command(gc, 1.1, kind="state", state="halftime")[0]


def test_the_message_budget_counts_down_with_the_messages_sent():
    gc = GameController(rules())
    gc.step(0.1, [], {"blue": 30, "red": 2})
    assert (gc.team("blue").message_budget, gc.team("red").message_budget) == (1170, 1198)


def test_a_standing_match_hears_the_last_game_state_again_so_a_late_subscriber_gets_it():
    """An agent whose subscription reaches the game controller after the packet its first frame
    names went out would wait for it for ever in lockstep: while no clock frame comes, the game
    controller publishes its last packet again (same bytes) every second."""
    import threading
    import time

    from gamecontroller import process as gcp
    from gamecontroller.state_machine import GameController
    from spl.bus import Endpoints, Keys, free_port, open_session

    class Sink:
        def write(self, *a, **k):
            pass

    port = free_port()
    home = open_session(Endpoints(listen=[f"tcp/127.0.0.1:{port}"]))
    late = None
    node = gcp.ControllerNode(home, Keys("late"), GameController(rules()), Sink())
    runner = threading.Thread(target=node.run, args=(30.0,), daemon=True)
    try:
        runner.start()
        time.sleep(0.3)  # packet 1 is out, nobody heard it
        late = open_session(Endpoints(connect=[f"tcp/127.0.0.1:{port}"]))
        heard = []
        sub = late.declare_subscriber(Keys("late").game_state, lambda s: heard.append(s.payload.to_bytes()))
        deadline = time.monotonic() + 5.0
        while not heard and time.monotonic() < deadline:
            time.sleep(0.05)
        assert heard and heard[0] == node.last_packet and node.packets == 1 and node.repeated >= 1
        sub.undeclare()
    finally:
        node.inbox.put(gcp.SERVER_LEFT)
        runner.join(5.0)
        if late is not None:
            late.close()
        home.close()
