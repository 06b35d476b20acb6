"""Whole matches with the real stack: vision, the multi-model UKF, team communication and its radio."""

import math
from collections import Counter

import numpy as np
import pytest

from agent.config import COLOUR_TABLE_ATTACHMENT
from agent.vision.colortable import Colour, ColourTable
from logs.reader import read_attachments, read_metadata, read_records
from tools.accuracy import agent_accuracy
from tools.vision.colortable_build import fit_frames, log_frames
from field_server.rendering.geometry import Label
from tools.vision.labels import erode_regions

pytestmark = pytest.mark.match

BALL_ONLY = [f"blue-4:OraclePerception.{k}_rate=0" for k in ("post", "intersection", "line", "circle")]


def match(spl_match, repeat=0, **options):
    return spl_match(repeat=repeat, **options).summary


def run_dir(summary):
    import os

    return os.path.dirname(summary["logs"]["field"])


def test_vision_and_ukf_match_sees_the_ball_where_it_is(spl_match, tmp_path):
    # red-1 sees with its own colour table (the shipped one with a colour no camera shows reclassed)
    shipped = ColourTable.load()
    venue = shipped.vuy.copy()
    venue[0, 0, 0] = Colour.GREEN
    venue_path = tmp_path / "venue.npy"
    ColourTable(venue).save(venue_path)
    s = match(spl_match, agents="blue-4,blue-2,red-1", perception="vision", world_model="ukf", halves=1, half_seconds=15,
              ready_seconds=5, seed=9, log_raw_images=True, agent_param=[f"red-1:VisionPerception.colortable={venue_path}"])
    # every robot's log holds the table it saw with
    for agent, table in (("blue-4", shipped), ("blue-2", shipped), ("red-1", ColourTable(venue))):
        attached = ColourTable.from_bytes(read_attachments(s["logs"][agent])[COLOUR_TABLE_ATTACHMENT])
        assert attached.sha256 == table.sha256, agent
        assert read_metadata(s["logs"][agent])["colortable"]["sha256"] == table.sha256
    assert read_metadata(s["logs"]["red-1"])["colortable"]["path"] == str(venue_path)
    # a table calibrated from a robot's own logged frames, labelled automatically from the match truth
    frames, counts = log_frames(s["logs"]["blue-4"], None, margin=2)
    assert counts["pose_from"] == "truth" and counts["used"] >= 5
    table = fit_frames(frames, widen=True).table()
    for f in frames:
        regions = erode_regions(f.regions, 2)
        seen = table.segment_paired(f.yuyv.reshape(480, 1280).view("<u4"))
        for region, c in ((Label.CARPET, Colour.GREEN), (Label.LINE, Colour.WHITE)):
            if (regions == region).sum() > 200:
                assert (seen[regions == region] == c).mean() > 0.9, (f.name, c)
    d = run_dir(s)
    truth = {round(t, 3): f.truth for t, f in read_records(s["logs"]["field"], "truth")}
    rel_errors = []
    for agent in ("blue-4", "blue-2", "red-1"):
        team, player = agent.split("-")
        for t, p in read_records(s["logs"][agent], "BallPercept"):
            gt = truth.get(round(t, 3))
            if not p.seen or gt is None:
                continue
            me = next(r for r in gt.robots if r.team == team and r.player == int(player))
            c, sn = math.cos(me.theta), math.sin(me.theta)
            dx, dy = gt.ball_x - me.x, gt.ball_y - me.y
            rx, ry = c * dx + sn * dy, -sn * dx + c * dy
            rel_errors.append(math.hypot(p.rel_x - rx, p.rel_y - ry) / max(200.0, math.hypot(rx, ry)))
    assert len(rel_errors) > 200
    assert np.median(rel_errors) < 0.05  # ball percepts within 5 % of the distance
    assert np.percentile(rel_errors, 95) < 0.25  # and no wild false positives
    for agent in ("blue-4", "blue-2", "red-1"):
        acc = agent_accuracy(d, agent)
        assert acc["pose_error_mm"]["median"] <= 100.0, acc
        assert acc["pose_error_mm"]["p90"] <= 250.0, acc
        assert acc["heading_error_deg"]["median"] <= 5.0, acc
        assert acc["heading_error_deg"]["p90"] <= 10.0, acc
    # the filter logs all its models every frame
    models = read_records(s["logs"]["blue-4"], "LocalizationModels")
    assert models and all(len(m.hypotheses) >= 1 for _, m in models[::50])


NO_PENALTIES = "".join(f"[{rule}]\nenabled = false\n" for rule in (
    "player_pushing", "illegal_defender", "leaving_the_field", "ball_holding", "inactive_player", "request_for_pickup"))
"""A referee that calls no penalty: a robot that sees only the ball cannot find itself again after a
re-entry from the sideline, which is not what these matches measure."""


@pytest.fixture
def sharing(spl_match, tmp_path_factory):
    referee = tmp_path_factory.getbasetemp() / "no-penalties.toml"  # one path per session: the matches stay cached
    referee.write_text(NO_PENALTIES)
    common = dict(agents="blue-4,blue-2,blue-3,red-4", perception="oracle", world_model="ukf", halves=1, half_seconds=30,
                  ready_seconds=5, seed=4, agent_param=BALL_ONLY + ["blue-4:OraclePerception.robot_rate=0"],
                  referee_config=str(referee),
                  log_beliefs_every=1)  # the opponent model in every frame's log (by default every 10th)
    on = match(spl_match, **common, team_policy="rate")
    off = match(spl_match, **common, team_policy="off")
    return on, off


def test_a_robot_that_only_sees_the_ball_is_better_localized_with_sharing(sharing):
    on, off = sharing
    with_sharing = agent_accuracy(run_dir(on), "blue-4")["pose_error_mm"]
    without = agent_accuracy(run_dir(off), "blue-4")["pose_error_mm"]
    assert with_sharing["median"] < without["median"]
    assert with_sharing["p90"] < without["p90"]


def test_a_spotters_opponents_reach_a_teammate_that_never_sees_them(sharing):
    on, off = sharing
    # blue-4 never detects robots itself (robot_rate=0): what it knows of red-1 came from teammates
    assert all(not p.robots for _, p in read_records(on["logs"]["blue-4"], "RobotPercept"))
    truth = {round(t, 3): f.truth for t, f in read_records(on["logs"]["field"], "truth")}
    near = total = 0
    for t, om in read_records(on["logs"]["blue-4"], "OpponentModel")[300:]:
        gt = truth.get(round(t, 3))
        red = next((r for r in gt.robots if r.team == "red" and r.active), None) if gt else None
        if red is None:
            continue
        total += 1
        if any(math.hypot(o.x - red.x, o.y - red.y) < 400.0 for o in om.opponents):
            near += 1
    assert total > 100 and near / total > 0.5
    assert all(not om.opponents for _, om in read_records(off["logs"]["blue-4"], "OpponentModel"))


def teamcomm_events(path):
    return [e for _, e in read_records(path, "teamcomm")]


@pytest.fixture
def lossy(spl_match):
    common = dict(halves=1, half_seconds=12, ready_seconds=3, seed=21, perception="oracle", world_model="simple")
    a = match(spl_match, **common, loss=0.3)
    b = match(spl_match, repeat=1, **common, loss=0.3)
    burst = match(spl_match, **common, burst=True)
    return a, b, burst


def delivery_ratio(summary):
    agents = summary["agents"]
    delivered = sum(a["teamcomm"]["delivered"] for a in agents.values())
    sent = sum(a["teamcomm"]["sent"] for a in agents.values())
    return delivered / (3 * sent)  # every message goes to three teammates


def test_matches_complete_under_loss_and_bursts_at_the_configured_ratio(lossy):
    a, _, burst = lossy
    for s in (a, burst):
        assert s["game_over"] and not any(x["crashed"] for x in s["agents"].values())
    assert abs(delivery_ratio(a) - 0.7) < 0.05
    assert abs(delivery_ratio(burst) - 0.5) < 0.05


def test_logged_radio_records_reconcile_with_the_counts(lossy):
    for s in lossy:
        tx_fates, rx_fates = {}, {}
        for name, agent in s["agents"].items():
            events = teamcomm_events(s["logs"][name])
            tx = Counter(e.kind for e in events if e.side == "tx")
            rx = Counter(e.kind for e in events if e.side == "rx")
            counts = agent["teamcomm"]
            assert tx["sent"] == counts["sent"], name
            assert rx["delivered"] == counts["delivered"], name
            assert rx["dropped"] == counts["dropped"], name
            assert rx["rejected"] == counts["rejected"], name
            for e in events:
                if e.kind in ("delivered", "dropped") and e.copy == 0:
                    (tx_fates if e.side == "tx" else rx_fates)[(e.sender, e.receiver, e.sequence)] = e.kind
        # what the sender logged the radio would do is what its teammates logged it did
        common = set(tx_fates) & set(rx_fates)
        assert len(common) > 0.9 * len(rx_fates)
        assert all(tx_fates[k] == rx_fates[k] for k in common)


def test_loss_keeps_lockstep_matches_deterministic(lossy):
    a, b, _ = lossy
    keep = lambda s: {k: v for k, v in s.items() if k not in ("match_id", "wall_seconds", "real_time_factor", "cpu", "logs")}
    assert keep(a) == keep(b)
    ev_a = [(e.kind, e.sender, e.receiver, e.sequence, e.tick) for e in teamcomm_events(a["logs"]["red-2"])]
    ev_b = [(e.kind, e.sender, e.receiver, e.sequence, e.tick) for e in teamcomm_events(b["logs"]["red-2"])]
    assert ev_a == ev_b and len(ev_a) > 100
