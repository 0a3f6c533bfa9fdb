"""The live process's heap, as the C allocator sees it, and giving its free pages back.

A long live run allocates and frees the same few hundred megabytes over and over (frames, keyframes,
the pose graphs' rebuilds); glibc's malloc keeps freed chunks in its arenas, and the process's resident
size (RSS) creeps up with the high-water mark of that free pool while the bytes in use stay flat. So the
node reports the allocator's own counts beside RSS (``heap_stats``: what a leak would show), and every
``TRIM_EVERY_CYCLES`` cycles, once the cycle's command is out, hands the free pages back
(``release_free``: ``malloc_trim(0)``, about 1 ms). Elsewhere than glibc both do nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import time

TRIM_EVERY_CYCLES = 10


class _MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                                               "uordblks", "fordblks", "keepcost")]


def _libc():
    try:
        lib = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None
    if not hasattr(lib, "mallinfo2") or not hasattr(lib, "malloc_trim"):  # glibc 2.33 and later
        return None
    lib.mallinfo2.restype = _MallInfo2
    lib.malloc_trim.argtypes = [ctypes.c_size_t]
    lib.malloc_trim.restype = ctypes.c_int
    return lib


_LIBC = _libc()


def heap_stats() -> dict[str, float]:
    """``heap_in_use_mb`` (allocated chunks, the main arena and the threads' arenas, plus mmapped blocks)
    and ``heap_free_mb`` (free chunks the allocator holds); empty where the C library is not glibc."""
    if _LIBC is None:
        return {}
    m = _LIBC.mallinfo2()
    return {"heap_in_use_mb": round((m.uordblks + m.hblkhd) / 1e6, 2), "heap_free_mb": round(m.fordblks / 1e6, 2)}


def release_free() -> float:
    """Give the allocator's free pages back to the system; returns the seconds it took (0 where unavailable)."""
    if _LIBC is None:
        return 0.0
    t0 = time.perf_counter()
    _LIBC.malloc_trim(0)
    return time.perf_counter() - t0
