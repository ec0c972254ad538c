"""System-test fixtures: real processes on loopback, free ports, everything stopped afterwards."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from stack import Stack


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    here = Path(__file__).parent
    for item in items:
        if Path(str(item.fspath)).parent == here:
            item.add_marker(pytest.mark.system)


@pytest.fixture
def make_stack(tmp_path: Path) -> Iterator[Callable[..., Stack]]:
    """``make_stack(**Stack kwargs)`` -> a started :class:`Stack`; every stack is stopped at teardown."""
    stacks: list[Stack] = []

    def make(**kwargs: Any) -> Stack:
        workdir = tmp_path / f"stack{len(stacks)}"
        stack = Stack(workdir, **kwargs)
        stacks.append(stack)
        return stack.start()

    yield make
    for stack in stacks:
        stack.stop()
