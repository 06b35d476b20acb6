"""Shared fixtures of the vision tests: one renderer, the shipped colour table, a pipeline."""

from __future__ import annotations

import pytest

from agent.vision.colortable import ColourTable
from agent.vision.pipeline import VisionPipeline
from field_server.rendering.fast import FastRenderer


@pytest.fixture(scope="session")
def renderer() -> FastRenderer:
    return FastRenderer()


@pytest.fixture(scope="session")
def table() -> ColourTable:
    return ColourTable.load()


@pytest.fixture(scope="session")
def pipeline(table) -> VisionPipeline:
    return VisionPipeline(table)
