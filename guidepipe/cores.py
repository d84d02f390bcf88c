"""How many cores a stage uses: what its config says, else OMP_NUM_THREADS, else every core.

Runs side by side each set OMP_NUM_THREADS=1, so that neither takes both cores (two trainings of two
torch threads each on two cores ran 20 times slower); train.threads and evaluate.workers override it.
"""

from __future__ import annotations

import os


def cores(configured: int = 0) -> int:
    """``configured`` if above 0, else OMP_NUM_THREADS if it is a positive number, else every core
    this process may use."""
    from_env = os.environ.get("OMP_NUM_THREADS", "")
    return (
        configured
        or (int(from_env) if from_env.isdigit() and int(from_env) > 0 else 0)
        or len(os.sched_getaffinity(0))
    )
