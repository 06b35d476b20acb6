"""Strategy parameters of the report's soccer behaviour (section 7): one record, one file.

The kick region (Table 3 plus the corner extension), the kicks (Table 4), role assignment,
the approach, obstacle avoidance and the active head. A team changes its strategy by overriding
these in its config folder; sweeps try values of them.
"""

from __future__ import annotations

from spl.records import flag, quantity, record, text


@record
class SoccerParams:
    """Strategy of the soccer behaviour; distances in mm, angles in degrees, times in s."""

    # ---- kick region (Table 3, Figure 10)
    edge_buffer: float = quantity(300.0, "mm", "invalid strip along each sideline")
    post_angle: float = quantity(15.0, "deg", "the funnel opens away from the goal by this angle on each side")
    opening_angle: float = quantity(20.0, "deg", "kicks go forward at least this angle from the lateral axis")
    inside_post_buffer: float = quantity(150.0, "mm", "aim at least this far inside each goal post")
    shooting_radius: float = quantity(1300.0, "mm", "within this of the opponent goal only a kick that scores is valid")
    own_goal_radius: float = quantity(1300.0, "mm", "no valid kick ends within this of the own goal")
    corner_depth: float = quantity(1200.0, "mm", "a ball this close to the goal line and outside the funnel is in a corner")
    corner_area_depth: float = quantity(900.0, "mm", "from a corner the area this deep in front of the goal is valid")
    opponent_clearance: float = quantity(150.0, "mm", "a kick passing or stopping this close to an opponent is invalid")
    opponent_ignore_near: float = quantity(200.0, "mm", "the first part of a kick's path, not checked for opponents")
    # ---- kicks (Table 4)
    long_distance: float = quantity(3500.0, "mm", "long kicks and gap kicks")
    kick_max_distance: float = quantity(3700.0, "mm", "the longest kick requested (the kick engine reaches 3.79 m)")
    gap_kick_overshoot: float = quantity(500.0, "mm", "a gap kick is aimed this far over the goal line when the long distance falls short")
    medium_distance: float = quantity(1750.0, "mm", "medium kicks")
    short_distance: float = quantity(850.0, "mm", "short kicks (and the fallback)")
    side_heading: float = quantity(30.0, "deg", "leftward and rightward kicks, from the robot's heading")
    kick_heading_sigma: float = quantity(2.5, "deg", "the kick's own direction spread, added to the localization's (the kick engine measured 0.85 robust sigma, worst 2.3; 5 lost to 2.5 headless, 24 won 53 drawn 3 lost of 80)")
    robot_radius: float = quantity(150.0, "mm", "half the width an opponent covers, for the gaps beside the keeper")
    # ---- roles
    walk_speed: float = quantity(180.0, "mm/s", "walk speed assumed in the time-to-ball estimate")
    turn_speed: float = quantity(50.0, "deg/s", "turn rate assumed in the time-to-ball estimate")
    wrong_side_time: float = quantity(3.0, "s", "extra time when the robot must circle the ball to face the goal")
    fallen_time: float = quantity(6.0, "s", "extra time for a fallen robot")
    opponent_near_time: float = quantity(1.0, "s", "extra time when an opponent is nearer to the ball")
    chaser_hysteresis: float = quantity(1.5, "s", "the current chaser keeps the role unless another is this much faster")
    defender_hysteresis: float = quantity(600.0, "mm", "the current defender keeps the role unless another is this much deeper")
    teammate_timeout: float = quantity(2.0, "s", "a teammate silent this long counts as absent")
    alone_chase_distance: float = quantity(1200.0, "mm", "hearing no teammate, a field player other than the highest-numbered chases only a ball this near; else it holds its number's post (2 defender, 3 supporter)")
    seen_teammate_memory: float = quantity(1.5, "s", "hearing no teammate, a teammate seen (band colour) this recently counts where it was seen")
    seen_teammate_margin: float = quantity(100.0, "mm", "... and a field player leaves the ball to such a teammate this much nearer to it (0: off)")
    seen_keeper_margin: float = quantity(400.0, "mm", "... unless it is seen within this of the own penalty area: the keeper (seen from afar, a keeper in its area is seen up to 0.2-0.3 m out)")
    # ---- approach and kick
    approach_distance: float = quantity(300.0, "mm", "the point behind the ball the approach aims at")
    circle_radius: float = quantity(380.0, "mm", "radius of the arc walked around the ball")
    kick_reach: str = text("agent/motion/data/kick_reach.json",
                           "the kick engine's reach table (`python -m tools.motion.kick_reach`): where the ball must lie for each leg and direction; relative to the repository root")
    kick_strength: str = text("agent/motion/data/kick_strength.json",
                              "the kick engine's strength over its reach (`python -m tools.motion.kick_strength`): how far a kick rolls by where the ball lies; relative to the repository root")
    kick_min_strength: float = quantity(0.8, "", "a kick is requested only where the engine's measured strength (rolled / requested distance) is at least this")
    kick_reach_margin: float = quantity(15.0, "mm", "the ball must lie this far inside the kick engine's reach for the kick to be requested (the engine measures the ball again)")
    kick_evaluation_range: float = quantity(465.0, "mm", "within this ball distance the kicks are evaluated and the robot steps the ball onto its foot")
    align_ball_bearing: float = quantity(180.0, "deg", "... and only while the ball lies within this bearing of the robot's heading (beyond, the approach goes on at walking speed); 180: wherever the ball lies in front")
    kick_ball_age: float = quantity(0.5, "s", "a kick is asked for only on a ball seen this recently (a ball kicked away while the head was down is not at the feet)")
    kick_ball_speed: float = quantity(150.0, "mm/s", "... and only on a ball rolling slower than this (the foot meets the ball 1.4 s after the request)")
    kick_angle_inside: float = quantity(30.0, "deg", "largest kick angle to the inside of the kicking leg")
    kick_angle_outside: float = quantity(5.0, "deg", "largest kick angle to the outside of the kicking leg")
    align_gain: float = quantity(1.2, "1/s", "walk speed per mm of ball-to-kick-spot error while stepping the ball onto the foot (sideways x1.25)")
    align_max_vx: float = quantity(200.0, "mm/s", "fastest forward step onto the ball (the walk's limit; 120 lost 72 % of the territory to it headless)")
    align_max_vy: float = quantity(100.0, "mm/s", "fastest sideways step onto the ball (the walk's limit)")
    approach_timeout: float = quantity(3.0, "s", "after circling this long the short kick is taken")
    dribble_opponent_distance: float = quantity(450.0, "mm", "with no valid kick and an opponent this close to the ball, dribble")
    dribble_clearance: float = quantity(350.0, "mm", "dribble only where no opponent is this close to the path ahead")
    dribble_speed: float = quantity(200.0, "mm/s", "walk speed through the ball when dribbling")
    dribble_over_short_kick: bool = flag(True, "dribble instead of the short kick when a dribble line is free")
    dribble_max_turn: float = quantity(35.0, "deg", "dribble lines are at most this far off the robot's heading")
    dribble_goal_angle: float = quantity(45.0, "deg", "dribble lines are at most this far off the goal direction")
    dribble_ball_bearing: float = quantity(40.0, "deg", "dribble only with the ball at most this far off the robot's front")
    dribble_look_ahead: float = quantity(600.0, "mm", "length of the dribble line checked for opponents")
    dribble_burst: float = quantity(2.0, "s", "longest time at the ball without a pause (ball holding: 3 s of contact while walking)")
    ball_contact_distance: float = quantity(180.0, "mm", "a ball this near the torso counts as touching it (for the pause)")
    dribble_pause: float = quantity(0.5, "s", "the pause that breaks the contact")
    fast_kick_opponent_distance: float = quantity(700.0, "mm", "with an opponent this close to the ball the kick is the fast one (the ball moves 0.5 s after the request, not 1.4 s; 0: never)")
    quick_kick_opponent_distance: float = quantity(500.0, "mm", "with no valid kick and an opponent this close to the ball, the first kick no opponent blocks")
    quick_kick_goal_angle: float = quantity(60.0, "deg", "a quick kick goes at most this far off the goal direction")
    contest_aim_distance: float = quantity(0.0, "mm", "with an opponent this close to the ball on the line to the goal, the approach aims past it (0: never; 600 measured no better headless)")
    contest_aim_step: float = quantity(15.0, "deg", "the aims tried past that opponent, in steps of this either side of the goal direction")
    contest_aim_max: float = quantity(75.0, "deg", "... up to this far off the goal direction")
    kickoff_wait: float = quantity(10.0, "s", "at the opponents' kick-off the robots stay out of the centre circle this long (the rules' ball in play) ...")
    kickoff_ball_moved: float = quantity(150.0, "mm", "... or until the ball is this far from the centre mark (touched)")
    kickoff_circle_margin: float = quantity(200.0, "mm", "the chaser waits this far outside the centre circle")
    dribble_stop_distance: float = quantity(220.0, "mm", "near the ball the robot does not walk towards an opponent nearer than this")
    # ---- positions
    supporter_back: float = quantity(-300.0, "mm", "the supporter stays this far behind the ball (negative: ahead; headless, 80 games of 120 s each: against 0 28 won, 36 drawn, 16 lost; 0 against 900 26/43/11; self-play goals in 40 games: -300 46, 0 27, 900 33)")
    supporter_side: float = quantity(900.0, "mm", "... and this far to the side, towards the field's centre")
    defender_distance: float = quantity(1700.0, "mm", "the defender stands this far from the own goal towards the ball")
    keeper_distance: float = quantity(400.0, "mm", "the keeper stands this far in front of the goal centre towards the ball")
    own_area_margin: float = quantity(150.0, "mm", "a field player this near its own penalty area does not walk into it (the illegal defender rule; 0: off)")
    keeper_clear_margin: float = quantity(250.0, "mm", "the keeper clears balls up to this far outside its penalty area")
    # ---- obstacle avoidance
    avoid_radius: float = quantity(550.0, "mm", "robots closer than this push the walk away")
    avoid_gain: float = quantity(1.0, "", "strength of the push away from a robot")
    position_ball_clearance: float = quantity(450.0, "mm", "a robot walking to its position (not to the ball) keeps this far from the ball: it does not cross the contest there (0: off)")
    yield_distance: float = quantity(700.0, "mm", "a non-chaser this close to the chasing teammate backs off")
    contest_distance: float = quantity(900.0, "mm", "within this of the ball the chaser no longer walks around opponents")
    # ---- head
    pose_uncertain_sigma: float = quantity(250.0, "mm", "above this position sigma the head looks for landmarks")
    ball_look_time: float = quantity(1.5, "s", "time on the ball between landmark looks")
    landmark_look_time: float = quantity(1.0, "s", "time per landmark look")
