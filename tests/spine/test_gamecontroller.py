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
