"""The match summary's CPU figures: per process kind, cores used, shares, per-tick figures."""

from __future__ import annotations

from tools.launcher import cpu_summary


def test_cpu_summary_adds_up_per_kind():
    field = {"cpu_seconds": 6.0, "serial_ms_per_tick": 4.2, "serial_cpu_ms_per_tick": 2.1}
    gc = {"cpu_seconds": 0.5}
    agents = {"blue-1": {"cpu_seconds": 2.0, "cpu_ms_per_tick": 1.0, "answer_cpu_ms_per_tick": 0.5},
              "red-1": {"cpu_seconds": 1.5, "cpu_ms_per_tick": 0.8, "answer_cpu_ms_per_tick": 0.3}}
    c = cpu_summary(field, gc, agents, wall=10.0)
    assert c["seconds"] == {"field-server": 6.0, "gamecontroller": 0.5, "agents": 3.5}
    assert c["total_seconds"] == 10.0 and c["cores_used"] == 1.0
    assert c["share"] == {"field-server": 0.6, "gamecontroller": 0.05, "agents": 0.35}
    assert c["agent_ms_per_tick"] == 0.9 and c["agent_answer_cpu_ms_per_tick"] == 0.4
    assert c["field_server_serial_ms_per_tick"] == 4.2 and c["field_server_serial_cpu_ms_per_tick"] == 2.1


def test_cpu_summary_of_processes_that_wrote_no_summary():
    c = cpu_summary({}, {}, {"blue-1": {}}, wall=0.0)
    assert c["total_seconds"] == 0.0 and c["cores_used"] == 0.0 and c["agent_ms_per_tick"] == 0.0
