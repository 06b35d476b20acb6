"""Opponent tracking: one 4-state unscented Kalman filter per opponent (report section 5)."""

from agent.opponents.module import OpponentTracker
from agent.opponents.tracker import OpponentFilter

__all__ = ["OpponentFilter", "OpponentTracker"]
