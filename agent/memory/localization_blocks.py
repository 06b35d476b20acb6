"""Memory blocks of the multi-model localization and of the opponent tracker.

These blocks log the filters' full internal belief each frame (every hypothesis with its
covariance and weight), so a log shows why the published `RobotPose` / `BallModel` /
`OpponentModel` are what they are. Units as in `agent.memory.blocks`.
"""

from __future__ import annotations

from spl.records import flag, integer, numbers, quantity, record, records, text


@record
class LocalizationHypothesis:
    """One Gaussian of the localization mixture: state (x, y, theta, ball x, ball y, ball vx, ball vy)."""

    x: float = quantity(0.0, "mm", "robot field x")
    y: float = quantity(0.0, "mm", "robot field y")
    theta: float = quantity(0.0, "rad", "robot heading")
    ball_x: float = quantity(0.0, "mm", "ball field x")
    ball_y: float = quantity(0.0, "mm", "ball field y")
    ball_vx: float = quantity(0.0, "mm/s", "ball field velocity x")
    ball_vy: float = quantity(0.0, "mm/s", "ball field velocity y")
    covariance: list[float] = numbers(49, "mm, rad, mm/s products", "7x7 row-major covariance of the state")
    weight: float = quantity(0.0, "", "normalized mixture weight (all hypotheses sum to 1)")
    origin: str = text("", "what created this hypothesis: init, split:line, kick_worked, seed:goal, ...")


@record
class LocalizationModels:
    """Every hypothesis of the multi-model localization after this frame's updates."""

    hypotheses: list[LocalizationHypothesis] = records("the mixture, best first")
    best: int = integer(0, "", "index of the hypothesis published as RobotPose/BallModel")
    observations_used: int = integer(0, "", "observations that updated at least one hypothesis this frame")
    observations_rejected: int = integer(0, "", "observations no hypothesis accepted this frame")
    consistency: float = quantity(1.0, "", "running fraction of landmark observations the best hypothesis accepts")
    lost: bool = flag(False, "kidnap suspected this frame: every model's pose uncertainty was widened")
    events: list[str] = records("what happened this frame: reset:initial, kick_split, seed:goal, kidnap, ...")


@record
class OpponentTrack:
    """One opponent hypothesis of the tracker, with its bookkeeping."""

    track_id: int = integer(0, "", "stable id while the track lives")
    x: float = quantity(0.0, "mm", "field x")
    y: float = quantity(0.0, "mm", "field y")
    vx: float = quantity(0.0, "mm/s", "field velocity x")
    vy: float = quantity(0.0, "mm/s", "field velocity y")
    covariance: list[float] = numbers(16, "mm^2, mm^2/s, mm^2/s^2", "4x4 row-major covariance")
    age: float = quantity(0.0, "s", "time since the last update (own detection or shared)")
    own_age: float = quantity(1e9, "s", "time since this robot last detected it")
    updates: int = integer(0, "", "updates received")


@record
class OpponentTracks:
    """The opponent tracker's full state after this frame."""

    tracks: list[OpponentTrack] = records("live tracks")
    detections: int = integer(0, "", "opponent detections this frame")
    created: int = integer(0, "", "tracks created this frame")
    removed: int = integer(0, "", "tracks removed this frame")
    shared_used: int = integer(0, "", "teammates' shared models used this frame")


LOCALIZATION_BLOCKS: tuple[type, ...] = (LocalizationHypothesis, LocalizationModels, OpponentTrack, OpponentTracks)
"""The block types defined here (hypothesis/track records are nested, not stored on their own)."""
