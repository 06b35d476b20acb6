"""The kick engine's state machine as logic: order, timing, leg choice, bounds, aborts."""

from __future__ import annotations

import math

import pytest

from agent.motion.kick_engine import (
    KICK_STATES,
    BallObservation,
    KickDistanceModel,
    KickEngine,
    KickGeometry,
    KickRequest,
    KickTiming,
    bounded_heading,
    fast_kick_timing,
    plan_kick,
)

TICK = 0.01


def run_kick(engine: KickEngine, ball: tuple[float, float] | None, every: int = 3, limit: int = 1000) -> list[str]:
    """Tick the engine with a camera-frame ball every `every` ticks; the states seen per tick."""
    seen = []
    for i in range(limit):
        obs = BallObservation(*ball) if ball is not None and i % every == 0 else None
        out = engine.step(TICK, obs)
        if not out.active:
            break
        seen.append(out.state)
        assert out.joint_targets is not None and len(out.joint_targets) == 18
    return seen


def test_states_run_in_table_2_order_with_their_durations():
    model = KickDistanceModel.load()
    timing = KickTiming()
    engine = KickEngine(model, timing=timing)
    assert engine.start(KickRequest(leg="left", heading=0.0, distance=1500.0))
    assert not engine.start(KickRequest())  # one kick at a time
    seen = run_kick(engine, (150.0, 50.0))
    order = [s for i, s in enumerate(seen) if i == 0 or seen[i - 1] != s]
    assert tuple(order) == KICK_STATES
    record = engine.last_record
    assert record is not None and record.aborted == ""
    assert [s for s, _ in record.state_log] == list(KICK_STATES)
    entered = dict(record.state_log)
    t_kick = model.interpolation_time(1500.0)
    assert record.plan.interpolation_time == pytest.approx(t_kick)
    spans = {s: entered[KICK_STATES[i + 1]] - entered[s] for i, s in enumerate(KICK_STATES[:-1])}
    assert spans["kick"] == pytest.approx(t_kick + timing.hold_after_kick, abs=0.011)
    for state, dur in (("shift_weight", timing.shift_weight), ("align_1", timing.align_1), ("align_2", timing.align_2),
                       ("move_foot_back", timing.move_foot_back), ("place_foot_down", timing.place_foot_down)):
        assert spans[state] == pytest.approx(dur, abs=0.011)
    # check ball: head settle, then three camera frames
    assert timing.head_settle <= spans["check_ball"] <= timing.head_settle + 0.1
    assert 2.0 <= record.duration <= 3.0


def test_a_fast_request_runs_the_same_states_with_the_fast_durations():
    model = KickDistanceModel.load()
    fast = fast_kick_timing()
    engine = KickEngine(model, timing=KickTiming(), fast_timing=fast)
    assert engine.start(KickRequest(leg="right", heading=0.0, distance=1500.0, fast=True))
    run_kick(engine, (150.0, -50.0))
    record = engine.last_record
    assert record is not None and record.aborted == ""
    assert [s for s, _ in record.state_log] == list(KICK_STATES)
    entered = dict(record.state_log)
    spans = {s: entered[KICK_STATES[i + 1]] - entered[s] for i, s in enumerate(KICK_STATES[:-1])}
    for state in ("shift_weight", "align_1", "align_2", "move_foot_back", "place_foot_down"):
        assert spans[state] == pytest.approx(getattr(fast, state), abs=0.011)
    # one camera frame after the head settles; the Kick state (the foot path) is the full kick's
    assert fast.head_settle <= spans["check_ball"] <= fast.head_settle + 0.04
    assert record.plan.interpolation_time == pytest.approx(model.interpolation_time(1500.0))
    assert 1.0 <= record.duration <= 1.4
    # the next kick without the flag is the full one again
    assert engine.start(KickRequest(leg="right", heading=0.0, distance=1500.0))
    run_kick(engine, (150.0, -50.0))
    assert 2.0 <= engine.last_record.duration <= 3.0


def test_check_ball_fixes_the_head_and_uses_the_bottom_camera():
    engine = KickEngine(KickDistanceModel.load(), check_ball_head=(0.0, 0.4))
    engine.start(KickRequest(leg="right"))
    out = engine.step(TICK, None)
    assert out.state == "check_ball" and out.head_fixed == (0.0, 0.4) and out.camera == "bottom"


def test_leg_is_chosen_from_the_ball_side_when_not_given():
    for ball_y, leg in ((45.0, "left"), (-55.0, "right")):
        engine = KickEngine(KickDistanceModel.load())
        engine.start(KickRequest(leg="", heading=0.0, distance=1000.0))
        run_kick(engine, (150.0, ball_y))
        assert engine.last_record.plan.leg == leg


@pytest.mark.parametrize("ball", [(330.0, 50.0), (150.0, 190.0), (40.0, 50.0)])
def test_ball_out_of_reach_aborts_in_check_ball(ball):
    engine = KickEngine(KickDistanceModel.load())
    engine.start(KickRequest(leg="left", distance=1000.0))
    seen = run_kick(engine, ball)
    assert set(seen) == {"check_ball"}
    record = engine.last_record
    assert record.plan is None and "out of reach" in record.aborted
    assert not engine.active


def test_no_ball_seen_aborts_after_the_check_ball_window():
    timing = KickTiming()
    engine = KickEngine(KickDistanceModel.load(), timing=timing)
    engine.start(KickRequest(leg="left"))
    seen = run_kick(engine, None)
    assert len(seen) * TICK == pytest.approx(timing.check_ball_max, abs=0.02)
    assert engine.last_record.aborted == "no ball seen in Check Ball"


def test_kick_angles_are_bounded_to_the_legs_range():
    g = KickGeometry()
    assert bounded_heading("left", math.radians(-50), g) == pytest.approx(math.radians(-30))
    assert bounded_heading("left", math.radians(20), g) == pytest.approx(math.radians(5))
    assert bounded_heading("right", math.radians(50), g) == pytest.approx(math.radians(30))
    assert bounded_heading("right", math.radians(-20), g) == pytest.approx(math.radians(-5))


def test_interpolation_time_is_bounded_and_falls_with_distance():
    model = KickDistanceModel.load()
    times = [model.interpolation_time(d) for d in (100.0, 500.0, 1000.0, 2000.0, 4000.0, 20000.0)]
    assert all(model.t_min <= t <= model.t_max for t in times)
    assert times == sorted(times, reverse=True)
    assert times[0] == model.t_max and times[-1] == model.t_min


def test_only_align_2_and_kick_depend_on_the_ball_angle_and_distance():
    model = KickDistanceModel.load()
    a, _ = plan_kick(150.0, 50.0, "left", 0.0, 1000.0, model.interpolation_time(1000.0), model)
    b, _ = plan_kick(165.0, 62.0, "left", math.radians(-20.0), 3000.0, model.interpolation_time(3000.0), model)
    assert a is not None and b is not None
    ea, eb = KickEngine(model), KickEngine(model)
    for engine, plan in ((ea, a), (eb, b)):
        engine.plan = plan
    for state in ("shift_weight", "move_foot_back", "place_foot_down", "shift_weight_back"):
        for side in ("L", "R"):
            pa, pb = ea._targets_for(state)[side], eb._targets_for(state)[side]
            assert (pa.position == pb.position).all(), state
    assert (ea._targets_for("align_2")["L"].position != eb._targets_for("align_2")["L"].position).any()


def test_the_kick_line_passes_through_the_ball_centred_on_the_toe():
    model = KickDistanceModel.load()
    for heading in (math.radians(-25.0), 0.0, math.radians(5.0)):
        plan, reason = plan_kick(155.0, 55.0, "left", heading, 2000.0, 0.25, model)
        assert plan is not None, reason
        contact = plan.path.pose(0.5)
        toe = contact.position[:2] + (30.0 + 80.0) * (contact.rotation[:2, 0])
        d = (math.cos(heading), math.sin(heading))
        # toe face centre one ball radius behind the ball along the kick direction (within the side bounds)
        offset = (155.0 - toe[0], 55.0 - toe[1])
        along = offset[0] * d[0] + offset[1] * d[1]
        across = -offset[0] * d[1] + offset[1] * d[0]
        assert along == pytest.approx(32.5, abs=1.0)
        assert abs(across) <= KickGeometry().reach_margin
        assert plan.path.pose(0.0).position[0] < contact.position[0] < plan.path.pose(1.0).position[0] + 1e-9 or heading < 0
