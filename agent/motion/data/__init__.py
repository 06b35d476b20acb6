"""Data shipped with the motion package: the calibrated kick distance model."""
