"""Role assignment from shared beliefs: one chaser, hysteresis, absent teammates (report section 7)."""

import math

from agent.behaviour.parameters import SoccerParams
from agent.behaviour.roles import CHASER, DEFENDER, KEEPER, SUPPORTER, Player, assign_roles
from spl.field import SPL_2011

P = SoccerParams()


def team(**over):
    players = {
        1: Player(1, -2800.0, 0.0, 0.0),
        2: Player(2, -1500.0, 700.0, 0.0),
        3: Player(3, -1500.0, -700.0, 0.0),
        4: Player(4, -300.0, 0.0, 0.0),
    }
    for n, kw in over.items():
        p = players[int(n[1:])]
        for k, v in kw.items():
            setattr(p, k, v)
    return list(players.values())


def test_the_robot_nearest_the_ball_chases_the_others_support_and_defend():
    a = assign_roles(team(), (500.0, 0.0), [], P)
    assert a.roles == {1: KEEPER, 4: CHASER, 2: DEFENDER, 3: SUPPORTER} or a.roles == {1: KEEPER, 4: CHASER, 3: DEFENDER, 2: SUPPORTER}
    assert list(a.roles.values()).count(CHASER) == 1


def test_a_robot_behind_the_ball_beats_one_at_the_same_distance_in_front_of_it():
    players = team(p2=dict(x=-600.0, y=0.0), p4=dict(x=600.0, y=0.0, theta=math.pi))
    a = assign_roles(players, (0.0, 0.0), [], P)
    assert a.roles[2] == CHASER


def test_hysteresis_keeps_the_current_chaser_when_another_is_only_a_little_faster():
    players = team(p2=dict(x=-200.0, y=150.0, claimed=CHASER), p4=dict(x=-100.0, y=0.0))
    assert assign_roles(players, (300.0, 0.0), [], P).roles[2] == CHASER
    players = team(p2=dict(x=-200.0, y=150.0), p4=dict(x=-100.0, y=0.0))
    assert assign_roles(players, (300.0, 0.0), [], P).roles[4] == CHASER


def test_ties_break_the_same_way_for_every_robot():
    players = team(p2=dict(x=-500.0, y=200.0), p3=dict(x=-500.0, y=-200.0), p4=dict(x=-3000.0, y=1900.0))
    roles = {assign_roles(players, (0.0, 0.0), [], P).roles[n] for n in (2, 3)}
    assert CHASER in roles
    assert assign_roles(players, (0.0, 0.0), [], P).roles[2] == CHASER  # the lower number


def test_silent_and_penalized_teammates_are_absent():
    players = team(p4=dict(silent=5.0), p2=dict(penalized=True))
    a = assign_roles(players, (500.0, 0.0), [], P)
    assert 4 not in a.roles and 2 not in a.roles
    assert a.roles[3] == CHASER


def test_a_fallen_robot_does_not_chase():
    players = team(p4=dict(fallen=True), p2=dict(x=-900.0, y=300.0))
    a = assign_roles(players, (500.0, 0.0), [], P)
    assert a.roles[4] != CHASER


def test_without_any_ball_the_lowest_numbered_field_player_chases():
    a = assign_roles(team(), None, [], P)
    assert a.roles[2] == CHASER and a.roles[1] == KEEPER


def test_hearing_no_teammate_a_field_player_holds_its_post_unless_the_ball_is_near():
    # three deaf field players would all chase (each alone in its own world) and push each other over
    for n, post in ((2, DEFENDER), (3, SUPPORTER)):
        me = team()[n - 1]
        far = assign_roles([me], (me.x + 2500.0, me.y), [], P)
        assert far.roles == {n: post} and "no teammate heard" in far.reason
        near = assign_roles([me], (me.x + 0.8 * P.alone_chase_distance, me.y), [], P)
        assert near.roles == {n: CHASER}
    striker = team()[3]
    assert assign_roles([striker], (striker.x + 2500.0, striker.y), [], P).roles == {4: CHASER}
    # teammates silent beyond the timeout count as not heard; one heard teammate is enough to share roles
    silent = team(p1=dict(silent=5.0), p3=dict(silent=5.0), p4=dict(silent=5.0))
    assert assign_roles(silent, (2000.0, 0.0), [], P).roles == {2: DEFENDER}
    heard = team(p1=dict(silent=5.0), p3=dict(silent=5.0))
    assert assign_roles(heard, (2000.0, 0.0), [], P).roles[4] == CHASER


def test_hearing_no_teammate_the_highest_numbered_field_player_not_penalized_chases():
    # the game controller says who is penalized, heard or not: with player 4 out, player 3 chases
    # the far ball, and with 3 and 4 out player 2 does; nobody is left holding a post for them
    two, three = team()[1], team()[2]
    ball = lambda me: (me.x + 2500.0, me.y)  # noqa: E731
    assert assign_roles([three], ball(three), [], P, penalized_numbers=[4]).roles == {3: CHASER}
    assert assign_roles([two], ball(two), [], P, penalized_numbers=[4]).roles == {2: DEFENDER}
    assert assign_roles([two], ball(two), [], P, penalized_numbers=[3, 4]).roles == {2: CHASER}
    assert assign_roles([two], ball(two), [], P, penalized_numbers=[1, 3]).roles == {2: DEFENDER}  # 4 plays and chases


def test_hearing_no_teammate_a_field_player_leaves_the_ball_to_a_teammate_it_saw_nearer():
    me = team()[2]  # player 3, alone in its world
    ball = (me.x + 0.8 * P.alone_chase_distance, me.y)
    assert assign_roles([me], ball, [], P).roles == {3: CHASER}
    nearer = (ball[0] - 300.0, ball[1] + 100.0)
    a = assign_roles([me], ball, [], P, seen_teammates=[nearer])
    assert a.roles == {3: SUPPORTER} and "teammate seen" in a.reason
    # not for a teammate only a little nearer (both would yield when their distances are close),
    # nor one too far from the ball to chase it whatever its number, nor the keeper in its area
    assert assign_roles([me], ball, [], P, seen_teammates=[(ball[0] - 0.8 * P.alone_chase_distance + 100.0, me.y)]).roles == {3: CHASER}
    striker = team()[3]
    assert assign_roles([striker], (striker.x + 3000.0, striker.y), [], P, seen_teammates=[(striker.x + 1000.0, striker.y)]).roles == {4: CHASER}
    keeper_area = (-SPL_2011.half_length + 200.0, 0.0)
    assert assign_roles([team()[1]], (keeper_area[0] + 400.0, 400.0), [], P, seen_teammates=[keeper_area]).roles[2] == CHASER
    # the keeper seen from afar a little outside its area is still the keeper (the ball in its area
    # is its to clear), and a teammate seen at the edge of its chase distance may not chase (it
    # measures its own distance, the seen one is noisy): neither takes the ball from this robot
    seen_keeper = (-SPL_2011.half_length + SPL_2011.penalty_area_depth + 250.0, 300.0)
    assert assign_roles([striker], (seen_keeper[0] + 300.0, 500.0), [], P, seen_teammates=[seen_keeper]).roles == {4: CHASER}
    edge = (striker.x + 1500.0 - P.alone_chase_distance + 50.0, striker.y)
    assert assign_roles([striker], (striker.x + 1500.0, striker.y), [], P, seen_teammates=[edge]).roles == {4: CHASER}
    # the striker yields too, and the nearer teammate it leaves the ball to is within chase range
    a = assign_roles([striker], (striker.x + 1500.0, striker.y), [], P, seen_teammates=[(striker.x + 1500.0, striker.y + 600.0)])
    assert a.roles == {4: SUPPORTER}
    # off: the margin 0
    off = SoccerParams(seen_teammate_margin=0.0)
    assert assign_roles([me], ball, [], off, seen_teammates=[nearer]).roles == {3: CHASER}
