"""A user's agent class by its import path, `module:Class` or `path/to/file.py:Class` (docs/agents.md):
found and checked with nothing but the standard library and `Agent` (which needs no more), so that a
spec naming one is checked without NumPy or the sensors (benchmark.specs.schema).
benchmark/evaluate/user_agents.py drives it."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
from pathlib import Path

from benchmark.evaluate.agent import Agent


class AgentError(ValueError):
    """A user's agent that cannot be loaded, does not follow the protocol, or acts out of range."""


def is_import_path(name: str) -> bool:
    return ":" in name


def load_class(spec: str) -> type:
    """The class `spec` names (`module:Class` or `file.py:Class`); AgentError says what is wrong."""
    target, _, name = spec.rpartition(":")
    if not target or not name:
        raise AgentError(f"agent {spec!r}: expected module:Class or path/to/file.py:Class")
    try:
        if target.endswith(".py"):
            path = Path(target)
            if not path.is_file():
                raise AgentError(f"agent {spec!r}: no file {target}")
            module_name = f"mile_bench_user_agent_{path.stem}"
            loader = importlib.util.spec_from_file_location(module_name, path)
            module = importlib.util.module_from_spec(loader)
            sys.modules[module_name] = module
            loader.loader.exec_module(module)
        else:
            module = importlib.import_module(target)
    except AgentError:
        raise
    except Exception as err:  # the user's module failed to import: say how, on one line
        raise AgentError(f"agent {spec!r}: importing {target} failed: {type(err).__name__}: {err}") from None
    cls = getattr(module, name, None)
    if not inspect.isclass(cls):
        found = [n for n, v in vars(module).items() if inspect.isclass(v) and v.__module__ == module.__name__]
        raise AgentError(f"agent {spec!r}: {target} has no class {name}; its classes: {', '.join(found) or 'none'}")
    if not issubclass(cls, Agent):
        raise AgentError(f"agent {spec!r}: {name} must subclass benchmark.evaluate.agent.Agent (docs/agents.md)")
    if inspect.isabstract(cls):
        missing = " and ".join(sorted(cls.__abstractmethods__))
        raise AgentError(f"agent {spec!r}: {name} does not define {missing}, which an Agent must (docs/agents.md)")
    return cls
