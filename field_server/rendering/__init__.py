"""Camera rendering of the simulated field: scene description, fast and reference renderers."""
