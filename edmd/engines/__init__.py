"""The engines: the event-driven hard-sphere engine (:mod:`edmd.engines.event`), the
soft-sphere reference (:mod:`edmd.engines.soft`) and the pure-Python oracle, on the contract
of :mod:`edmd.engines.base`. All of them read the physics of :mod:`edmd.physics` and the
surfaces of :mod:`edmd.surfaces`; :mod:`edmd.engines.warmup` compiles their kernels ahead."""
from __future__ import annotations

from ..params import ParameterError
from .base import Engine, LazyEngine

#: The engines by name: (module, class) under this package, imported on first use.
ENGINES = {"event": ("event.engine", "EventEngine"), "soft": ("soft.engine", "SoftEngine"),
           "oracle": ("oracle", "OracleEngine")}


def engine_class(engine):
    """The engine class named ``engine`` ("event", "soft", "oracle"), or ``engine`` itself if it
    is already a class."""
    if not isinstance(engine, str):
        return engine
    if engine not in ENGINES:
        raise ParameterError(f"engine={engine!r} is not known: engine must be 'event', 'soft' or "
                             "'oracle' (or an engine class)")
    from importlib import import_module
    module, name = ENGINES[engine]
    return getattr(import_module(f"{__name__}.{module}"), name)


__all__ = ["ENGINES", "Engine", "LazyEngine", "engine_class"]
