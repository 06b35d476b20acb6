"""Self-localization and ball tracking: the multi-model unscented Kalman filter (report section 4)."""

from agent.localization.filter import DEFAULT_PARAMETERS, MultiModelFilter
from agent.localization.module import MultiModelLocalization

__all__ = ["MultiModelFilter", "MultiModelLocalization", "DEFAULT_PARAMETERS"]
