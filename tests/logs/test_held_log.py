"""A tick's log held while the agent answers and written afterwards is the same log."""

from __future__ import annotations

from mcap.reader import make_reader

TICKS = 300


def _messages(path: str) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as fh:
        return [(ch.topic, m.log_time, bytes(m.data)) for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]


def test_held_writes_make_the_same_log(tmp_path, agent_log):
    plain, held = str(tmp_path / "plain.mcap"), str(tmp_path / "held.mcap")
    agent_log(plain, TICKS, held=False, closing_write=True)
    agent_log(held, TICKS, held=True, closing_write=True)
    a, b = _messages(plain), _messages(held)
    assert len(a) > TICKS
    assert a == b
