"""Test-session setup shared by the engine tests: how many threads the Numba kernels use.

The kernels run on Numba's OpenMP threading layer. On this 2-core machine, shared with other
processes, two threads make the tests slower, not faster: the step loop launches ~6 small
parallel regions per step, and
- with OpenMP's default active (spinning) wait, a region waits for any thread the OS has
  descheduled: a one-disc step then costs 10-20 ms instead of ~40 us;
- with a passive wait every region pays for waking the sleeping thread (~5x slower than one
  thread on the test scenes).
So the tests run the kernels on one thread by default (TSUNAMI2D_TEST_THREADS=2 to change it;
test_run.py checks that two threads give bit-identical results), with a passive wait policy so
that a second thread, where used, cannot stall the run. OMP_WAIT_POLICY must be set before the
OpenMP runtime starts, hence here, before any test module is imported.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402  (after the environment it reads)

from tsunami2d.core.threads import pin_threading_layer  # noqa: E402

# Before set_num_threads below, which starts numba's thread pool: the layer is chosen then,
# and numba would take TBB where it is installed (the engine pins OpenMP on its import).
pin_threading_layer()
numba.set_num_threads(
    max(1, min(numba.config.NUMBA_NUM_THREADS, int(os.environ.get("TSUNAMI2D_TEST_THREADS", "1"))))
)
