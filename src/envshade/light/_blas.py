"""One BLAS thread for the many small, skinny matrix products of this package.

OpenBLAS parallelises even (n x 3) @ (3 x m) products; on a small, busy machine its threads
spin-wait and such a product runs 10-60 x slower than on one thread (measured: 26 ns against
0.4 ns per output element on the 2-core development machine). The hot loops here therefore run
under ``single_blas()``.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator

from threadpoolctl import ThreadpoolController

_lock = threading.Lock()
_controller: ThreadpoolController | None = None


def _get() -> ThreadpoolController:
    # Scanning the loaded libraries costs tens of milliseconds: do it once.
    global _controller
    with _lock:
        if _controller is None:
            _controller = ThreadpoolController()
        return _controller


@contextlib.contextmanager
def single_blas() -> Iterator[None]:
    """Limit BLAS to one thread inside the block (restored afterwards)."""
    with _get().limit(limits=1, user_api="blas"):
        yield
