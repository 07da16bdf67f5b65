"""The C heap of a node's process kept for reuse, not handed back to the kernel.

A 1.2 M-point vehicle model goes through dozens of numpy temporaries of 1-30 MB each. glibc's
malloc maps a large block fresh from the kernel and unmaps it when freed, or trims the heap
once its top holds more free than twice the last such block: either way the next temporary
is page-faulted in anew, page by page. Measured here on the benchmark's four 1.2 M-point
frames (`benchmarks/inspection.py` against its `--default-heap`): `inspect_carriage` took
14-30 k page faults and 0.03-0.14 s in the kernel a call by default, and none once the heap
had grown with this setting.
"""

from __future__ import annotations

import ctypes

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
"""mallopt's parameters (glibc's malloc.h)."""

MMAP_THRESHOLD = 32 * 2**20
"""Blocks up to this size come from the heap: glibc's largest threshold."""

TRIM_THRESHOLD = 256 * 2**20
"""The heap is trimmed only when its top holds more free than this."""


def keep_freed_memory() -> bool:
    """Serve blocks up to 32 MB from glibc's heap and keep up to 256 MB freed there.

    The process's resident memory stays near its peak between vehicles. False where the C
    library is not glibc (no ``mallopt``), and nothing changes.
    """
    mallopt = getattr(ctypes.CDLL(None), 'mallopt', None)
    if mallopt is None:
        return False
    # mallopt returns 1 where it took the value.
    return (mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
            and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1)
