"""Where the benchmark's runs execute: ``concurrent.futures`` executors for this machine, Ray and SLURM.

- ``local``: spawned worker processes on this machine (``--jobs`` of them; ``--jobs 1``: this process);
- ``ray``: each run a Ray task with one CPU, on the cluster at ``--ray-address`` / ``RAY_ADDRESS``, or on
  a Ray started here with ``--jobs`` CPUs;
- ``slurm``: each run a SLURM job through submitit (``--slurm-partition``, ``--slurm-time``,
  ``--cpus-per-job``, ``--mem-gb``); ``submitit-local``: the same jobs as processes on this machine.

Ray and submitit install with ``pip install "sb3_rlap[distributed]"``. The workers write each run's
record into the benchmark folder, so on a cluster it must be on a filesystem every node sees (submitit
needs one for its own job files anyway); a Ray worker that cannot see it still returns its record, which
is then written here.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

EXECUTORS = ("local", "ray", "slurm", "submitit-local")


class RayExecutor(Executor):
    """Runs each submitted call as a Ray task with ``num_cpus`` CPUs.

    Ray starts on the first submission: connected to ``address`` (or ``RAY_ADDRESS``), else a Ray on this
    machine with ``local_cpus`` CPUs. A Ray already initialised in this process (by the caller) is used as
    it is and left running.

    :param address: a running cluster's address (``ray start --head`` prints it; ``auto``: the one on
        this machine); ``None``: ``RAY_ADDRESS`` if set, else a local Ray
    :param num_cpus: CPUs per task
    :param local_cpus: CPUs of a Ray started here (``None``: all)
    """

    def __init__(self, address: str | None = None, num_cpus: float = 1, local_cpus: int | None = None) -> None:
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        self.num_cpus = num_cpus
        self.local_cpus = local_cpus
        self._started = False
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        import ray

        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address)
            else:
                ray.init(num_cpus=self.local_cpus, include_dashboard=False)
            self._started = True
        if fn not in self._remote:
            self._remote[fn] = ray.remote(num_cpus=self.num_cpus)(fn)
        return self._remote[fn].remote(*args, **kwargs).future()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        if self._started:
            import ray

            ray.shutdown()
            self._started = False


class SubmititExecutor(Executor):
    """Runs each submitted call as a submitit job: a SLURM job, or a process here with ``cluster="local"``.

    One background thread checks the pending jobs every ``poll_seconds`` and completes their futures.
    ``shutdown(wait=False)`` stops it at once (an interrupted benchmark): the jobs go on and write their
    records, which a rerun collects.

    :param folder: submitit's folder for job scripts, pickles and logs (``%j`` is the job id)
    :param cluster: ``"slurm"`` or ``"local"``
    :param poll_seconds: seconds between checks of the pending jobs
    :param parameters: submitit's job parameters (``timeout_min``, ``cpus_per_task``, ``mem_gb``,
        ``slurm_partition``, ...), see ``submitit.AutoExecutor.update_parameters``
    """

    def __init__(self, folder: str, cluster: str = "slurm", poll_seconds: float = 1.0, **parameters: Any) -> None:
        import submitit

        self._executor = submitit.AutoExecutor(folder=folder, cluster=cluster)
        self._executor.update_parameters(**parameters)
        self._poll_seconds = poll_seconds
        self._pending: dict[Future[Any], Any] = {}
        self._lock = threading.Lock()
        self._closing, self._stop = threading.Event(), threading.Event()
        self._poller = threading.Thread(target=self._poll, name="submitit-poll", daemon=True)
        self._poller.start()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        job = self._executor.submit(fn, *args, **kwargs)
        future: Future[Any] = Future()
        future.set_running_or_notify_cancel()
        with self._lock:
            self._pending[future] = job
        return future

    def _poll(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                pending = list(self._pending.items())
            if self._closing.is_set() and not pending:
                return
            for future, job in pending:
                if job.done():
                    try:
                        future.set_result(job.result())
                    except Exception as error:  # the job's own failure, with its traceback
                        future.set_exception(error)
                    with self._lock:
                        del self._pending[future]
            self._stop.wait(self._poll_seconds)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._closing.set()
        if wait:
            self._poller.join()
        else:
            self._stop.set()


@dataclass(frozen=True)
class ExecutorOptions:
    """The command line's executor settings.

    :param jobs: worker processes (``local``), CPUs of a Ray started here (``ray``)
    :param ray_address: a Ray cluster's address (``None``: ``RAY_ADDRESS``, else a local Ray)
    :param folder: submitit's folder
    :param slurm_partition: the SLURM partition (``None``: the cluster's default)
    :param time_min: the time limit per job, minutes (SLURM and submitit-local)
    :param cpus_per_job: CPUs per job (SLURM and submitit-local) or per Ray task
    :param mem_gb: memory per job, GB (SLURM; ``None``: the cluster's default)
    """

    jobs: int = 1
    ray_address: str | None = None
    folder: str = "submitit"
    slurm_partition: str | None = None
    time_min: int = 60
    cpus_per_job: int = 1
    mem_gb: float | None = None


def make_executor(name: str, options: ExecutorOptions) -> Executor | None:
    """The executor ``name`` (one of :data:`EXECUTORS`) with ``options``; ``None`` for ``local`` with one job
    (the runs then go one after another in this process)."""
    if name == "local":
        if options.jobs <= 1:
            return None
        # Spawn, not fork: forking after torch has started threads can hang.
        return ProcessPoolExecutor(options.jobs, mp_context=multiprocessing.get_context("spawn"))
    if name == "ray":
        return RayExecutor(options.ray_address, options.cpus_per_job, options.jobs)
    if name in ("slurm", "submitit-local"):
        parameters: dict[str, Any] = {"timeout_min": options.time_min, "cpus_per_task": options.cpus_per_job}
        if options.mem_gb is not None:
            parameters["mem_gb"] = options.mem_gb
        if options.slurm_partition is not None:
            parameters["slurm_partition"] = options.slurm_partition
        cluster = "slurm" if name == "slurm" else "local"
        return SubmititExecutor(os.path.join(options.folder, "%j"), cluster, **parameters)
    raise ValueError(f"unknown executor {name!r}: use one of {', '.join(EXECUTORS)}")
