"""The event-driven hard-sphere engine: :mod:`~edmd.engines.event.engine` (the Python class),
:mod:`~edmd.engines.event.kernel` (the numba scheduler: prediction, collision, bookkeeping),
:mod:`~edmd.engines.event.queue` (the calendar queue), :mod:`~edmd.engines.event.linked_lists`
(cell lists) and :mod:`~edmd.engines.event.huge_pages` (memory)."""
