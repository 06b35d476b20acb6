"""Memory: the typed blocks modules communicate through."""

from agent.memory.memory import Memory

__all__ = ["Memory"]
