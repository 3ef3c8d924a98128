"""The campaign's Dask back end: a scheduler probed before it is trusted (a TCP connection and
Dask's handshake within a bound), runs submitted one per worker thread, each with a deadline
counted from submission; a run past it is cancelled and its worker restarted (best effort:
Dask cannot stop a running thread otherwise). The tasks, results and the run itself are the
process pool's (:mod:`.backends`)."""

from __future__ import annotations

import contextlib
import socket
import struct
import time
from collections import deque
from typing import Any

from aftc_jsb.errors import AftcError
from aftc_jsb.experiments.campaign.backends import (
    OnResult,
    Task,
    _warm_worker,
    failed_result,
    one_line,
    run_limited,
    timeout_result,
)

DASK_START_GRACE_S = 10.0  # Dask: submission to start, on top of the limit
DASK_PROBE_TIMEOUT_S = 2.0  # an address: TCP connection and the scheduler's handshake
DASK_CLIENT_TIMEOUT_S = 3.0  # then distributed.Client's own connection
DASK_DEFAULT_PORT = 8786
_HANDSHAKE_HEADER = struct.Struct("<Q")  # distributed's TCP frame: the message's length first
_MAX_HANDSHAKE_BYTES = 1 << 24


def _dask_client(scheduler: Any) -> tuple[Any, bool]:
    """A ``distributed.Client`` for ``scheduler`` and whether it is ours to close.

    An address is probed first (:func:`probe_scheduler`), so that a closed port, a silent
    listener or another server (HTTP) fails in about ``DASK_PROBE_TIMEOUT_S`` with one line
    instead of hanging; then the client connects with ``DASK_CLIENT_TIMEOUT_S``."""
    try:
        from distributed import Client
    except ImportError:
        raise AftcError(
            "a Dask scheduler needs dask.distributed: pip install 'aftc-jsb[cluster]'"
        ) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if isinstance(scheduler, str):
        probe_scheduler(scheduler)
        try:
            return Client(scheduler, timeout=f"{DASK_CLIENT_TIMEOUT_S:g}s"), True
        except Exception as exc:  # OSError, TimeoutError, ValueError, a garbled reply
            raise AftcError(
                f"cannot connect to the Dask scheduler {scheduler}: {type(exc).__name__}: "
                f"{one_line(exc)}"
            ) from None
    if hasattr(scheduler, "scheduler_address"):
        return Client(scheduler), True
    raise AftcError(
        f"scheduler must be an address, a distributed.Client or a cluster, "
        f"not {type(scheduler).__name__}"
    )


def probe_scheduler(address: str, timeout_s: float = DASK_PROBE_TIMEOUT_S) -> None:
    """Refuse, within about ``timeout_s``, a ``tcp://`` address where no Dask scheduler
    answers: no TCP connection, or a listener that does not send Dask's handshake (a
    scheduler sends it as soon as it accepts). Other protocols (``tls://``, ``inproc://``,
    ...) are left to the client's timeout.

    Parameters
    ----------
    address : str
        ``tcp://host:port``, or ``host:port``.
    timeout_s : float
        The time for the connection and the handshake together, s.

    Raises
    ------
    AftcError
        One line naming the address and what it did instead.
    """
    target = _tcp_host_port(address)
    if target is None:
        return
    deadline = time.monotonic() + timeout_s
    what = f"cannot connect to the Dask scheduler {address}"
    try:
        with socket.create_connection(target, timeout=timeout_s) as sock:
            header = _read_exactly(sock, _HANDSHAKE_HEADER.size, deadline)
    except TimeoutError:
        raise AftcError(f"{what}: no connection within {timeout_s:g} s") from None
    except OSError as exc:
        raise AftcError(f"{what}: {exc.strerror or one_line(exc)}") from None
    if len(header) < _HANDSHAKE_HEADER.size:
        silent = time.monotonic() >= deadline
        did = f"sent no Dask handshake within {timeout_s:g} s" if silent else "closed it"
        raise AftcError(
            f"{what}: the port accepts connections but {did} (is a Dask scheduler listening there?)"
        )
    (length,) = _HANDSHAKE_HEADER.unpack(header)
    if not 0 < length <= _MAX_HANDSHAKE_BYTES:
        raise AftcError(
            f"{what}: the port answers, but not as a Dask scheduler (its first bytes are "
            f"{header!r})"
        )


def _tcp_host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a ``tcp://`` (or scheme-less) address; None for other protocols."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        return None
    host, colon, port = rest.rpartition(":")
    if not colon or "]" in port:  # no port (or only an IPv6 literal's colons)
        host, port = rest, str(DASK_DEFAULT_PORT)
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise AftcError(f"scheduler address {address!r}: expected tcp://host:port")
    return host, int(port)


def _read_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    """Up to ``n`` bytes from ``sock`` before ``deadline`` (time.monotonic); fewer when the
    peer is silent until then or closes the connection first."""
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            chunk = sock.recv(n - len(data))
        except TimeoutError:
            break
        if not chunk:
            break
        data += chunk
    return data


def run_dask(
    tasks: list[Task], scheduler: Any, on_result: OnResult, timing: dict[str, float]
) -> str:
    """Run on a Dask cluster: an address, a ``distributed.Client`` or a cluster object.

    Returns the back end's label (``dask <scheduler address>``)."""
    t0 = time.perf_counter()
    client, own = _dask_client(scheduler)
    label = f"dask {client.scheduler.address}"
    if tasks:
        with contextlib.suppress(Exception):
            client.run(_warm_worker, tasks[0]["scenario"], tasks[0]["plant"])
    timing["pool_start_s"] = time.perf_counter() - t0
    warm = (tasks[0]["scenario"], tasks[0]["plant"]) if tasks else ()
    try:
        _dask_drain(client, deque(tasks), on_result, warm)
    finally:
        if own:
            client.close()
    timing["execute_s"] = time.perf_counter() - t0
    return label


def _dask_drain(
    client: Any, pending: deque[Task], on_result: OnResult, warm: tuple[Any, ...]
) -> None:
    """At most one run per worker thread in flight; each with a timeout from submission."""
    from distributed import wait as dask_wait

    cap = max(1, sum(client.nthreads().values()))
    inflight: dict[Any, tuple[Task, float]] = {}
    try:
        while pending or inflight:
            while pending and len(inflight) < cap:
                task = pending.popleft()
                fut = client.submit(run_limited, task, pure=False)
                inflight[fut] = (task, time.monotonic())
            try:
                done = dask_wait(
                    list(inflight), timeout=_dask_wait_s(inflight), return_when="FIRST_COMPLETED"
                ).done
            except TimeoutError:
                done = set()
            for fut in done:
                task, _ = inflight.pop(fut)
                try:
                    on_result(fut.result())
                except Exception as exc:  # KilledWorker, lost connection, ...
                    on_result(failed_result(task, f"dask: {type(exc).__name__}: {one_line(exc)}"))
            _dask_expire(client, inflight, on_result, warm)
    finally:
        if inflight:
            client.cancel(list(inflight))


def _dask_deadline(task: Task, t0: float) -> float | None:
    limit = task.get("timeout_s")
    return t0 + limit + DASK_START_GRACE_S if limit else None


def _dask_wait_s(inflight: dict[Any, tuple[Task, float]]) -> float | None:
    deadlines = [d for t, t0 in inflight.values() if (d := _dask_deadline(t, t0)) is not None]
    return max(0.01, min(deadlines) - time.monotonic()) if deadlines else None


def _dask_expire(
    client: Any, inflight: dict[Any, tuple[Task, float]], on_result: OnResult, warm: tuple[Any, ...]
) -> None:
    """Runs past their deadline: failed rows; futures cancelled, their workers restarted (and
    warmed up again, so that the next run does not pay the start-up costs)."""
    now = time.monotonic()
    late = [f for f, (t, t0) in inflight.items() if (_dask_deadline(t, t0) or now + 1) <= now]
    if not late:
        return
    keys, busy = {f.key for f in late}, []
    with contextlib.suppress(Exception):
        busy = [w for w, held in client.processing().items() if keys.intersection(held)]
    client.cancel(late)
    for fut in late:
        task, t0 = inflight.pop(fut)
        on_result(timeout_result(task, now - t0, note="; cancelled on the Dask cluster"))
    with contextlib.suppress(Exception):
        if busy:
            client.restart_workers(busy)
            client.run(_warm_worker, *warm)  # restarted workers have new addresses
        for fut in inflight:  # their clocks start again after the restart
            task, _ = inflight[fut]
            inflight[fut] = (task, time.monotonic())
