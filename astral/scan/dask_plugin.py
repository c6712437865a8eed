"""The Dask worker plugin of astral's own LocalCluster (scan.executors._Dask, --scheduler local)."""
import os

from distributed import WorkerPlugin


class FastExit(WorkerPlugin):
    """A worker being closed exits at once (os._exit) instead of tearing its interpreter down:
    freeing a worker's CasADi and LLVM objects took 0.4-1.5 s of a scan's wall time after its last
    row, as in the process pool (executors._Pool.close). The rows are all in by then (a worker
    holds no result the scan waits for and writes no file). Registered only on a cluster astral
    started itself, never on a user's scheduler."""

    name = "astral-fast-exit"

    def teardown(self, worker):
        os._exit(0)
