"""`spl referee-log`: the referee's decisions of a field log, as lines and as JSON."""

import json

from logs.recorder import Recorder
from spl.protocol import RefereeEvent
from tools import referee_log


def _field_log(path):
    rec = Recorder(str(path), prefix="/field")
    rec.write("referee", RefereeEvent(kind="penalty", team="blue", player=3, penalty="player_pushing", x=120.0, y=-40.0,
                                      evidence="pushed red-2 for 2.1 s", sim_time=12.5), 12.5)
    rec.write("referee", RefereeEvent(kind="robot_removed", team="blue", player=3, penalty="player_pushing", sim_time=12.5), 12.5)
    rec.write("referee", RefereeEvent(kind="goal", goal_colour="yellow", last_touch_team="red", last_touch_player=1, sim_time=30.0), 30.0)
    rec.close()


def test_the_decisions_are_listed_in_time_order_with_their_evidence(tmp_path, capsys):
    _field_log(tmp_path / "field.mcap")
    assert referee_log.command([str(tmp_path / "field.mcap")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3
    assert "blue-3 player_pushing at (120, -40) mm: pushed red-2 for 2.1 s" in lines[0]
    assert "carried off (player_pushing)" in lines[1]
    assert "goal in the yellow goal, last touch red-1" in lines[2]


def test_json_lines_hold_every_field_and_kind_filters(tmp_path, capsys):
    _field_log(tmp_path / "field.mcap")
    assert referee_log.command([str(tmp_path / "field.mcap"), "--json", "--kind", "penalty"]) == 0
    rows = [json.loads(ln) for ln in capsys.readouterr().out.splitlines()]
    assert len(rows) == 1
    assert rows[0]["log_time"] == 12.5 and rows[0]["penalty"] == "player_pushing" and rows[0]["evidence"].startswith("pushed")


def test_a_file_that_is_not_a_log_gets_one_line(tmp_path, capsys):
    bad = tmp_path / "field.mcap"
    bad.write_bytes(b"not a log")
    assert referee_log.command([str(bad)]) == 1
    err = capsys.readouterr().err
    assert "not an MCAP file" in err and err.count("\n") == 1
