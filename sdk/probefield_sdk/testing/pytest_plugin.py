"""pytest fixtures of the SDK test kit (registered through the `pytest11` entry point)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from probefield_sdk.registry import ModeRegistry
from probefield_sdk.testing.conformance import register_for_test
from probefield_sdk.testing.fake_robot import FakeRobot


@pytest.fixture
def mode_registry() -> ModeRegistry:
    """A strict registry that sees no installed plugin: only what the test registers."""
    return ModeRegistry(strict=True)


@pytest.fixture
def register_mode(mode_registry: ModeRegistry) -> Callable[..., list[str]]:
    """`register_mode(module | "pkg.module" | manifest | plugin_object)` -> mode ids."""

    def register(source: Any, name: str | None = None) -> list[str]:
        return register_for_test(mode_registry, source, name)

    return register


@pytest.fixture
def fake_robot() -> Callable[..., FakeRobot]:
    """`fake_robot(surface_normal=..., stiffness=..., sensors=...)` -> a FakeRobot; its
    `rigid_block`, `soft_spring` and `sliding_box` constructors are the simulator-like
    surfaces the conformance kit drives."""
    return FakeRobot
