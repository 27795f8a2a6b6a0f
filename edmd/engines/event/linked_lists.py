"""Intrusive doubly linked lists over grains (numba): ``head[b]`` is the first grain of list
b, ``nxt[g]``/``prv[g]`` link grain g to its neighbours (-1 at the ends). Used by the cell
lists of the scheduler and by the buckets of its event calendar."""
import numpy as np

from ..._jit import jit_inline

#: dtype of grain numbers, cell and list indices and event codes in the scheduler's arrays:
#: 32 bits halve their memory, and at large N memory is what an event waits for.
INDEX = np.int32


@jit_inline
def link(head, nxt, prv, g, b):
    """Put grain g at the front of list b."""
    h = head[b]
    nxt[g] = h
    prv[g] = -1
    if h >= 0:
        prv[h] = g
    head[b] = g


@jit_inline
def unlink(head, nxt, prv, g, b):
    """Take grain g out of list b."""
    if prv[g] >= 0:
        nxt[prv[g]] = nxt[g]
    else:
        head[b] = nxt[g]
    if nxt[g] >= 0:
        prv[nxt[g]] = prv[g]
