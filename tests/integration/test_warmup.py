"""Compiling ahead: once per process, with a message when numba's cache is missing."""
from edmd.engines import warmup
from edmd.engines.event.engine import EventEngine


def test_prepare_compiles_once_and_says_so_without_a_cache(monkeypatch):
    monkeypatch.setattr(warmup, "_READY", set())
    monkeypatch.setattr(warmup, "_cache_missing", lambda name: True)
    said = []
    assert warmup.prepare(EventEngine, echo=said.append) > 0
    assert len(said) == 1 and "compiling the event engine" in said[0]
    assert warmup.prepare(EventEngine, echo=said.append) == 0.0 and len(said) == 1
    from edmd.engines.event import kernel as _event_kernel
    assert _event_kernel.advance.signatures            # the kernel is compiled in this process
