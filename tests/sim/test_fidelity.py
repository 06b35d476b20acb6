"""The fidelity tool's headless side plays the game `spl sim` plays for the same behaviour and seed."""

import pytest

from tools.sim.cli import build_settings, parser
from tools.sim.fidelity import command, headless_figures, play_headless
from tools.sim.game import HeadlessGame


@pytest.mark.parametrize("behaviour", ["basic", "soccer"])
def test_the_headless_games_are_spl_sims_games_of_that_behaviour(behaviour):
    args = parser().parse_args(["--seed", "1", "--half-seconds", "20", "--halves", "1", "--world-model", "ground_truth",
                                "--behaviour", behaviour])
    summary = HeadlessGame(build_settings(args)).run()
    want = headless_figures(summary, 0.0)
    got = play_headless([1], 20.0, "ground_truth", behaviour)[0]
    for key in ("goals_per_10min", "ball_in_blue_half", "falls_per_10min", "penalties_per_10min"):
        assert got[key] == pytest.approx(want[key]), key


def test_an_unknown_behaviour_is_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        command(["--behaviour", "tiki-taka"])
    assert exc.value.code == 2 and "tiki-taka" in capsys.readouterr().err
