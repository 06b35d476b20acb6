"""Penalty codes and the referee's parameter file.

The game state carries the 2011 SPL penalty codes (`PENALTY_CODES`); the current GameController
packet (version 18) numbers its penalties differently, and `spl.gc_packet` maps between the two
with `CURRENT_FROM_2011` / `CODE_2011_FROM_CURRENT`. The automatic referee's rules and thresholds
live in `config/referee.toml` (described in `gamecontroller/RULES.md`); `load_referee_config`
reads it for the field server and the game controller.
"""

from __future__ import annotations

import os
import tomllib
from typing import Any

PENALTY_CODES: dict[str, int] = {
    "none": 0, "ball_holding": 1, "player_pushing": 2, "obstruction": 3, "inactive_player": 4,
    "illegal_defender": 5, "leaving_the_field": 6, "playing_with_hands": 7, "request_for_pickup": 8,
    "substitute": 14, "manual": 15,
}
"""2011 SPL penalty codes (RoboCupGameControlData.h version 7), plus substitute and manual."""
PENALTY_NAMES: dict[int, str] = {v: k for k, v in PENALTY_CODES.items()}

CURRENT_CODES: dict[str, int] = {
    "none": 0, "illegal_ball_contact": 1, "player_pushing": 2, "illegal_motion_in_set": 3, "inactive_player": 4,
    "illegal_position": 5, "leaving_the_field": 6, "request_for_pickup": 7, "local_game_stuck": 8,
    "illegal_position_in_set": 9, "player_stance": 10, "illegal_motion_in_standby": 11, "substitute": 14, "manual": 15,
}
"""Penalty codes of the current GameController packet (version 18)."""

CURRENT_FROM_2011: dict[int, int] = {
    0: 0, 1: 1, 2: 2, 3: 15, 4: 4, 5: 5, 6: 6, 7: 1, 8: 7, 14: 14, 15: 15,
}
"""2011 code -> current code: ball holding and playing with hands are illegal ball contact,
illegal defender is illegal position, obstruction has no current code (manual)."""
CODE_2011_FROM_CURRENT: dict[int, int] = {
    0: 0, 1: 1, 2: 2, 4: 4, 5: 5, 6: 6, 7: 8, 14: 14, 15: 15,
}
"""current code -> 2011 code; current codes without a 2011 meaning decode as manual (15)."""

MANUAL_PENALTY = PENALTY_CODES["manual"]
AUTOMATIC_PENALTIES = ("player_pushing", "illegal_defender", "leaving_the_field", "ball_holding", "inactive_player", "request_for_pickup")
"""The penalties the automatic referee calls."""

DEFAULT_REFEREE_CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config", "referee.toml")
"""`config/referee.toml` at the repository root."""


def penalty_code(name: str) -> int:
    """The 2011 code of a penalty name; ValueError naming the known ones."""
    key = name.strip().lower().replace("-", "_").replace(" ", "_")
    aliases = {"pushing": "player_pushing", "holding": "ball_holding", "inactive": "inactive_player",
               "defender": "illegal_defender", "leaving": "leaving_the_field", "pickup": "request_for_pickup"}
    key = aliases.get(key, key)
    if key not in PENALTY_CODES or key == "none":
        known = ", ".join(k for k in PENALTY_CODES if k != "none")
        raise ValueError(f"unknown penalty {name!r} (one of {known}; short forms pushing, holding, inactive, defender, leaving, pickup)")
    return PENALTY_CODES[key]


def penalty_name(code: int) -> str:
    return PENALTY_NAMES.get(int(code), f"code_{int(code)}")


def load_referee_config(path: str | None = None) -> dict[str, Any]:
    """The referee's parameter file as a dict of sections; ValueError with one line when it is bad."""
    path = path or DEFAULT_REFEREE_CONFIG
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"cannot read the referee configuration {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"the referee configuration {path} is not valid TOML: {exc}") from None
    for section, values in data.items():
        if not isinstance(values, dict):
            raise ValueError(f"the referee configuration {path}: {section!r} must be a [section]")
    return data
