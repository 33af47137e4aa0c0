"""Where the tasks of a batch run: in this process, in local worker processes, or on a Dask cluster.

The three runners share one interface, so a batch has one code path wherever it runs: ``results(fn, tasks, names)``
yields ``(index, result)`` as results come back. A task gets its inputs as data and returns its outputs as data (the
caller writes every file), so the workers of a cluster need no access to the caller's folders, only the same relscene
and the same numerical libraries installed (checked on connecting). ``fn`` is a module-level function of relscene, so
a worker imports it by name.
"""

from __future__ import annotations

import logging
import re
import sys
import uuid
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass

from relscene.relations.errors import ClusterError

CONNECT_TIMEOUT_S = 5.0  # a scheduler that does not answer within this is refused (exit 2), not waited for
SCHEDULER_EXPECTED = "local:N (a cluster of N worker processes here) or a Dask scheduler address such as tcp://HOST:8786"
_LOCAL = re.compile(r"local:([1-9][0-9]*)")
_ADDRESS = re.compile(r"(?:[a-z]+://)?(?:[^\s:/\[\]]+|\[[0-9a-fA-F:]+\]):[0-9]+")  # tcp://HOST:PORT, HOST:PORT, tcp://[::1]:PORT
# the outputs are byte-identical only if the workers compute with these at the client's versions
_STACK = ("relscene", "numpy", "scipy", "casadi", "clarabel", "networkx", "unified-planning", "up-fast-downward", "mujoco")


def scheduler_ok(text) -> bool:
    """True for local:N (N >= 1) and for a scheduler address with a port."""
    if not isinstance(text, str):
        return False
    return bool(_LOCAL.fullmatch(text)) if text.startswith("local:") else bool(_ADDRESS.fullmatch(text))


@dataclass(frozen=True)
class Lost:
    """A task the cluster gave up on (each worker that ran it died; Dask reruns a task a few times first)."""

    message: str


class Serial:
    """Every task in this process, one after another."""

    where = None

    def results(self, fn, tasks, names=None):
        for i, args in enumerate(tasks):
            yield i, fn(*args)

    def close(self) -> None:
        pass


class Pool:
    """Tasks in local worker processes (--jobs)."""

    where = None

    def __init__(self, jobs: int):
        self._pool = ProcessPoolExecutor(max_workers=jobs)

    def results(self, fn, tasks, names=None):
        pending = {self._pool.submit(fn, *args): i for i, args in enumerate(tasks)}
        for f in as_completed(list(pending)):
            yield pending.pop(f), f.result()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _versions() -> dict:
    """The versions of the libraries a result depends on, where this runs (on a worker, through Client.run)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in _STACK:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def _probe(address: str, where: str) -> None:
    """Refuse an address at which no Dask scheduler answers within CONNECT_TIMEOUT_S (raises ClusterError)."""
    import asyncio
    import socket

    from distributed.comm import connect, parse_address
    from distributed.comm.addressing import parse_host_port

    scheme, location = parse_address(address)
    if scheme == "tcp":  # a refused connection is known at once; Dask would retry it until the timeout
        try:
            socket.create_connection(parse_host_port(location), timeout=CONNECT_TIMEOUT_S).close()
        except OSError as exc:
            raise ClusterError(f"{where} {address}: no Dask scheduler answered ({exc.strerror or exc})") from None

    async def identity():
        comm = await connect(address, timeout=CONNECT_TIMEOUT_S)
        try:
            await comm.write({"op": "identity"})
            return await asyncio.wait_for(comm.read(), CONNECT_TIMEOUT_S)
        finally:
            comm.abort()

    try:
        info = asyncio.run(identity())
    except Exception as exc:
        detail = (str(exc).splitlines() or [""])[0][:160]
        why = f"{type(exc).__name__}: {detail}"
        raise ClusterError(f"{where} {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s ({why})") from None
    if not isinstance(info, dict) or info.get("type") != "Scheduler":
        raise ClusterError(f"{where} {address}: something answered, but not a Dask scheduler")


@contextmanager
def _sigint_ignored():
    """SIGINT ignored meanwhile (in the main thread; elsewhere nothing changes), so processes started inherit that."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _quiet_dask_logs() -> dict:
    """Silence distributed's loggers (each has its level from dask's config) below CRITICAL; their previous levels."""
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    return levels


def _restore_logs(levels: dict) -> None:
    for n, level in levels.items():
        logging.getLogger(n).setLevel(level)


class Cluster:
    """Tasks on a Dask cluster: the scheduler at an address, or (local:N) a LocalCluster of N worker processes."""

    def __init__(self, address: str, where: str = "--scheduler"):
        from distributed import Client, LocalCluster

        self._cluster = None
        self._pending: dict = {}
        self._levels = _quiet_dask_logs()  # its tracebacks (a lost connection, a retried task) are not the user's: ours say it
        local = _LOCAL.fullmatch(address)
        with warnings.catch_warnings():  # a busy dashboard port or a client/scheduler version note: not the user's error
            warnings.simplefilter("ignore")
            if local:
                with _sigint_ignored():  # the worker processes inherit it: Ctrl-C reaches this process, which closes them
                    self._cluster = LocalCluster(
                        n_workers=int(local[1]), threads_per_worker=1, processes=True, silence_logs=logging.ERROR, scheduler_port=0
                    )
                self.client = Client(self._cluster, set_as_default=False)
            else:
                try:
                    _probe(address, where)
                    self.client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
                except Exception as exc:
                    _restore_logs(self._levels)
                    if isinstance(exc, ClusterError):
                        raise
                    raise ClusterError(f"{where} {address}: no Dask scheduler answered ({type(exc).__name__}: {exc})") from None
        self.address = self.client.scheduler.address
        try:
            versions = self.client.run(_versions)
        except Exception as exc:
            self.close()
            raise ClusterError(f"{where} {address}: the workers cannot run relscene ({type(exc).__name__}: {exc})") from None
        ours = _versions()
        for worker, theirs in sorted(versions.items()):
            odd = [f"{n} {theirs[n]} (here {ours[n]})" for n in _STACK if theirs.get(n) != ours[n]]
            if odd:
                self.close()
                raise ClusterError(f"{where} {address}: worker {worker} has {', '.join(odd)}; results would differ from a local run")
        self.workers = len(versions)

    @property
    def dashboard(self) -> str | None:
        try:
            return self.client.dashboard_link
        except (KeyError, AttributeError):  # a scheduler started without its dashboard
            return None

    @property
    def where(self) -> str:
        return f"Dask scheduler {self.address}, {self.workers} workers, dashboard {self.dashboard or 'none'}"

    def results(self, fn, tasks, names=None):
        from distributed import as_completed as dask_as_completed

        run = uuid.uuid4().hex[:8]
        for i, args in enumerate(tasks):
            key = f"{fn.__name__}-{names[i] if names else i}-{run}"  # readable on the dashboard
            self._pending[self.client.submit(fn, *args, key=key, pure=False)] = i
        for f in dask_as_completed(list(self._pending), loop=self.client.loop):
            i = self._pending.pop(f)
            if f.status == "finished":
                result = f.result()
            elif f.status == "cancelled":
                raise ClusterError(f"{self.address}: lost the scheduler; the complete outputs are kept, run again to resume")
            else:
                exc = f.exception()
                result = Lost(f"{type(exc).__name__}: {exc}")
            f.release()
            yield i, result

    def close(self) -> None:
        if self._pending:
            self.client.cancel(list(self._pending), force=True)
            self._pending.clear()
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()
        _restore_logs(self._levels)


@contextmanager
def runner(scheduler: str | None = None, jobs: int = 1, where: str = "--scheduler"):
    """A Cluster for a scheduler address or local:N, else a Pool of jobs processes (jobs > 1) or Serial; closed after."""
    r = Cluster(scheduler, where) if scheduler else Pool(jobs) if jobs > 1 else Serial()
    try:
        yield r
    finally:
        r.close()


def progress_bar(total: int, r, enabled: bool):
    """One tqdm bar on stderr, its clock running (None unless enabled), after a first line naming the cluster and its dashboard."""
    if not enabled:
        return None
    from relscene.progress import bar

    if r.where:
        print(f"relscene: {r.where}", file=sys.stderr)
    return bar(total, "", "scene", True, delay=0, leave=True)
