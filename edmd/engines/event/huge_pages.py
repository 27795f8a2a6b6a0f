"""One block of memory, on transparent huge pages where the OS has them, for the arrays the
event kernel reads at random."""
from __future__ import annotations

import mmap

import numpy as np

HUGE_PAGE = 2 << 20         # bytes (x86-64 and arm64 Linux)
_ALIGN = 64                 # bytes: every array starts on a cache line


def _block(nbytes: int):
    """A zeroed writable buffer of nbytes, advised for huge pages if the OS offers them."""
    try:
        mm = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
        mm.madvise(mmap.MADV_HUGEPAGE)
        return mm
    except (AttributeError, OSError, ValueError):     # not Linux: plain memory
        return bytearray(nbytes)


def _padded(nbytes: int) -> int:
    return -(-nbytes // _ALIGN) * _ALIGN


def on_huge_pages(*groups):
    """The named tuples of arrays ``groups`` with every array copied into one shared block.

    The block is advised for 2 MiB pages (Linux transparent huge pages): the kernel's random
    reads of a few tens of MB of per-grain arrays then stop missing the TLB of 4 KiB pages
    (7-17 % more events/s at N = 64000; nothing changes below a few MB). Fields that are
    not arrays are kept as they are."""
    used = sum(_padded(a.nbytes) for grp in groups for a in grp if isinstance(a, np.ndarray))
    raw = np.frombuffer(_block(-(-(used + HUGE_PAGE) // HUGE_PAGE) * HUGE_PAGE), np.uint8)
    offset = -raw.ctypes.data % (HUGE_PAGE if used >= HUGE_PAGE else _ALIGN)
    out = []
    for grp in groups:
        fields = []
        for a in grp:
            if isinstance(a, np.ndarray):
                view = raw[offset: offset + a.nbytes].view(a.dtype).reshape(a.shape)
                view[...] = a
                offset += _padded(a.nbytes)
                a = view
            fields.append(a)
        out.append(type(grp)(*fields))
    return out
