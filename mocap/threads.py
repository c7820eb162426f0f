"""How many threads numba's parallel kernels get for one job: one for a clip under
``SERIAL_FRAMES`` frames, where waking a second thread for each of the dozens of kernel calls an
edit makes costs more than it saves (and far more when another process keeps the other core
busy; see ``bench/results``), numba's setting otherwise."""

from contextlib import contextmanager

import numba

SERIAL_FRAMES = 2048


@contextmanager
def for_frames(n_frames):
    """Run the block with numba at one thread if ``n_frames < SERIAL_FRAMES``."""
    before = numba.get_num_threads()
    if n_frames < SERIAL_FRAMES and before > 1:
        numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)
