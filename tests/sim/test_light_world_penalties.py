"""The penalty referee and the carrying-off of penalized robots in the light world, through `Officials`."""

import numpy as np

from field_server.body_model import WalkNoise
from field_server.light_world import LightWorld
from field_server.officiating import Officials
from gamecontroller.state_machine import GameController, MatchRules


def playing_world():
    w = LightWorld(np.random.default_rng(1))
    w.add_robot("blue", 2, -2800.0, 0.0, 0.0, WalkNoise())  # inside its own penalty area (blue defends -x)
    w.add_robot("red", 3, 1000.0, 1000.0, 0.0, WalkNoise())
    gc = GameController(MatchRules(removal_seconds=3.0))
    gc.state.state = "playing"
    off = Officials(w)
    off.apply_reply(gc.reply(0, []))
    return w, gc, off


def test_a_defender_standing_in_its_penalty_area_is_called_in_the_light_world():
    w, gc, off = playing_world()
    calls = []
    for tick in range(200):
        w.step()
        calls += [ev for ev in off.observe(w.sim_time, tick) if ev.kind == "penalty"]
    assert calls and all((ev.team, ev.player, ev.penalty) == ("blue", 2, "illegal_defender") for ev in calls[:1])
    assert 0.5 <= calls[0].sim_time <= 0.7 and calls[0].penalty_seconds == off.params.penalty.removal_seconds
    assert off.penalty_calls[0]["robot"] == "blue-2"


def test_a_penalized_robot_is_carried_off_and_comes_back_from_its_sideline():
    w, gc, off = playing_world()
    gc.penalize("blue", 2, 5, 3.0, 0.0, "manual")
    off.apply_reply(gc.reply(1, []))
    r = w.robots["blue-2"]
    assert r.penalized and abs(r.y) > w.geometry.carpet_width / 2
    assert [ev.kind for ev in off.take_records()] == ["robot_removed"]
    assert dict(off.penalty_counts["blue-2"]) == {"illegal_defender": 1}
    gc.unpenalize("blue", 2)
    off.apply_reply(gc.reply(2, []))
    assert not r.penalized and abs(abs(r.y) - w.geometry.half_width) < 1.0 and r.x < 0.0
    assert [ev.kind for ev in off.take_records()] == ["robot_returned"]
