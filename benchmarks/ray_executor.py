"""``wrist-gym bench --executor ray``: episodes as Ray tasks, results written by the driver alone.

The driver (the ``wrist-gym bench`` process) keeps the results store exactly as with ``--executor process``:
it holds the folder's lock, decides what is left to run (resume), and appends each record as its task
finishes (one writer, duplicates refused). Workers only compute and return records; they write trajectories
to ``--out``, which on a cluster must be a folder every node sees (a shared file system).

* ``address=None`` starts a local Ray instance with ``jobs`` CPUs (it stops with the driver); ``address="auto"``
  or ``"ray://host:10001"`` joins an existing cluster (``ray start --head`` on one node, ``ray start
  --address=HEAD:6379`` on the others).
* A worker lost mid-episode (killed, its node gone) is retried by Ray (``max_retries``); an episode that still
  cannot finish is reported as failed, not written, and rerun by the next resume, as with processes.
* At most ``jobs`` episodes are in flight at once, in the order the process executor runs them.
* The driver's ``sys.path`` (never its current folder) goes to the workers (``PYTHONPATH``), so ``package.module:Class`` controllers loaded
  by the driver are found there; controllers ``register``-ed in the driver are shipped with each task.

Ray is an optional dependency: ``pip install 'wrist-gym[ray]'``.
"""
from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator, Sequence
    from typing import Any

MAX_RETRIES = 3


def _import_ray():
    from wrist_gym.extras import require
    require("ray", "--executor ray")
    import ray
    return ray


def _run(function, task, user):
    """The Ray task: register the driver's controllers, then run one episode."""
    from wrist_gym import controllers
    for name, entry in (user or {}).items():
        controllers._USER.setdefault(name, entry)
    return function(task)


class RayExecutor:
    """``with RayExecutor(jobs, address) as pool: for record in pool.map(function, tasks, keys): ...``"""

    def __init__(self, jobs: int, address: str | None = None, options: dict | None = None) -> None:
        self.ray = _import_ray()
        self.jobs = int(jobs)
        self.address = address
        self.options = dict(options or {})
        self._started = False

    def __enter__(self):
        ray = self.ray
        path = os.pathsep.join(p for p in sys.path if p)     # the driver's path, never its current folder
        runtime_env = {"env_vars": {"PYTHONPATH": path, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}}
        if not ray.is_initialized():
            kwargs = dict(runtime_env=runtime_env, log_to_driver=False, configure_logging=False,
                          ignore_reinit_error=True)
            if self.address is None:
                kwargs.update(num_cpus=self.jobs, include_dashboard=False,
                              object_store_memory=self.options.pop("object_store_memory", 100 * 1024 * 1024))
            else:
                kwargs["address"] = self.address
            kwargs.update(self.options)
            ray.init(**kwargs)
            self._started = True
        self._remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(_run)
        return self

    def __exit__(self, *exc):
        if self._started:
            self.ray.shutdown()
        return False

    def map(self, function: Callable[[Any], Any], tasks: Sequence[Any], keys: Sequence[str],
            user: Any = None) -> Iterator[Any]:
        """Yield ``function(task)`` for every task, at most ``jobs`` in flight, in completion order; a task whose
        worker died more than ``MAX_RETRIES`` times yields ``{"key", "error"}``."""
        ray = self.ray
        fn = ray.put(function)
        shipped = ray.put(user or {})
        queue = list(zip(tasks, keys))
        running = {}
        while queue or running:
            while queue and len(running) < self.jobs:
                task, key = queue.pop(0)
                running[self._remote.remote(fn, task, shipped)] = key
            ready, _ = ray.wait(list(running), num_returns=1)
            for ref in ready:
                key = running.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as error:
                    yield {"key": key, "error": f"the Ray worker running this episode was lost {MAX_RETRIES + 1} "
                                                f"times ({type(error).__name__}); not written, a rerun retries it"}
