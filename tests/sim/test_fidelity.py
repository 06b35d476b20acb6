"""The fidelity tool's headless side plays the game `spl sim` plays for the same behaviour and seed."""

import statistics

import pytest
from scipy import stats

from tools.sim.cli import build_settings, parser
from tools.sim.fidelity import command, headless_figures, play_headless, rate_interval, share_interval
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


def test_a_rate_with_no_event_has_an_upper_bound_and_none_goes_below_zero():
    rate, lo, hi = rate_interval([0, 0, 0, 0], [120.0] * 4)
    assert (rate, lo) == (0.0, 0.0)
    # exact Poisson: no event in 8 minutes leaves up to 3.69 events per 8 minutes at 95 %
    assert hi == pytest.approx(3.689 / 480.0 * 600.0, rel=1e-3)
    rate, lo, hi = rate_interval([0, 0, 1, 4], [120.0] * 4)
    assert rate == pytest.approx(5 / 480.0 * 600.0) and lo >= 0.0 and hi > rate


def test_a_bunched_rate_gets_the_wider_game_to_game_interval():
    # falls in two pushing fights: far more spread between games than Poisson allows for 20 falls
    counts, seconds = [10, 0, 0, 10], [120.0] * 4
    rate, lo, hi = rate_interval(counts, seconds)
    poisson_hi = stats.chi2.ppf(0.975, 42) / 2 / 480.0 * 600.0
    assert hi > poisson_hi and lo == 0.0


def test_a_share_of_four_matches_takes_students_t_and_stays_within_0_and_1():
    m, lo, hi = share_interval([0.3, 0.5, 0.4, 0.6])
    half = stats.t.ppf(0.975, 3) * statistics.stdev([0.3, 0.5, 0.4, 0.6]) / 2
    assert (lo, hi) == (pytest.approx(m - half), pytest.approx(m + half))
    assert share_interval([0.02, 0.0, 0.3, 0.01])[1] == 0.0
    assert share_interval([1.0, 0.98, 0.7, 0.99])[2] == 1.0
