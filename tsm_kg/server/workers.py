"""Worker processes: queries and questions run where a time limit and a memory limit can stop them.

pyoxigraph evaluates a query inside one native call that Python cannot
interrupt, and a cartesian GROUP_CONCAT grows memory without bound. So no
query runs in the server process. When the server is made, after the map
is loaded, it forks one small single-threaded *zygote*; the zygote forks
the workers, each of which shares the loaded store with the server
copy-on-write (no reload, no copy). Every fork comes from the zygote, never
from the server once it has threads, so no lock held by another thread is
inherited.

A query worker, before it takes its first query:

* dies with its parent (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), as the zygote
  dies with the server: a server killed with SIGKILL leaves no process;
* may grow its address space by at most ``memory_mb`` over what it shares
  (``RLIMIT_AS``): past it an allocation fails, the worker ends, the client
  gets 503 and the zygote forks a fresh worker;
* may not open any new file descriptor (``RLIMIT_NOFILE`` set to its lowest
  free descriptor): whatever a query asks, the worker cannot open a socket,
  so it cannot connect anywhere, even past the SERVICE refusal of
  :mod:`tsm_kg.server.policy`.

The *answerer* is one more process from the zygote, for ``/ask``: it keeps
the knowledge map's question answerer, and the sentence model the question
fallback loads through :mod:`tsm_kg.textmodel`, across requests. It gets
the same time limit; it may load files (the model), so it gets neither the
memory nor the descriptor limit, and it runs only the project's own named
queries. While it is still loading the model, a question past the limit
gets 503 but the answerer is kept (killing it would only restart the load).

The server side (:class:`WorkerPool`) talks to the workers from its asyncio
loop over socket pairs, one query at a time per worker, in frames of a
4-byte length and a payload (JSON for a request; a JSON head and the body
for an answer). A worker is killed through a pidfd, so a recycled process
id can never be hit.
"""

from __future__ import annotations

import asyncio
import collections
import ctypes
import faulthandler
import json
import logging
import os
import resource
import signal
import socket
import stat
import struct
import sys
import threading
from collections.abc import Mapping
from typing import Any

import pyoxigraph as ox

from tsm_kg.errors import ServerError, TsmError
from tsm_kg.server.negotiate import GRAPH_TYPES, SOLUTION_TYPES
from tsm_kg.server.results import Query, Response, execute, text

__all__ = ["Zygote", "WorkerPool", "encode_query", "vm_size_mb"]

log = logging.getLogger("tsm_kg.server")

_LEN = struct.Struct("!I")
_PID = struct.Struct("!q")
QUERY, ANSWER = b"q", b"a"
_PR_SET_PDEATHSIG = 1
_MEMORY_EXIT = 3
#: Rust's message when an allocation fails (it then aborts the process).
_RUST_OOM = b"memory allocation of"


# --------------------------------------------------------------------------- frames


def _frame(payload: bytes) -> bytes:
    return _LEN.pack(len(payload)) + payload


# Frames are packed by hand, not pickled or JSON-encoded: at hundreds of queries a second the
# codec is a visible share of the work, and a worker's answer is never unpickled by the server.
_MEDIA: tuple[str | None, ...] = (None, *SOLUTION_TYPES, *GRAPH_TYPES)
_MEDIA_INDEX = {m: i for i, m in enumerate(_MEDIA)}
_QUERY_HEAD = struct.Struct("!BBBI")  # solutions type, graph type, flags, max_results
_ANSWER_HEAD = struct.Struct("!HBIH")  # status, flags, max_results, length of the content type
_UNION, _DATASET = 1, 2
_CAPPED, _TRUNCATED, _EXTRA = 1, 2, 4


def encode_query(q: Query) -> bytes:
    """A :class:`~tsm_kg.server.results.Query` as a frame for a query worker.

    Examples
    --------
    >>> q = Query("ASK {}", "text/csv", None, ("http://ex/g",), None, True, 5)
    >>> _decode_query(encode_query(q)[4:]) == q
    True
    """
    dataset = q.default_graphs is not None or q.named_graphs is not None
    parts = [_QUERY_HEAD.pack(_MEDIA_INDEX[q.solutions], _MEDIA_INDEX[q.graph],
                              (_UNION if q.union_default_graph else 0) | (_DATASET if dataset else 0), q.max_results)]
    if dataset:
        graphs = json.dumps([q.default_graphs, q.named_graphs], ensure_ascii=False).encode("utf-8")
        parts += [_LEN.pack(len(graphs)), graphs]
    parts.append(q.text.encode("utf-8"))
    return _frame(b"".join(parts))


def _decode_query(payload: bytes) -> Query:
    solutions, graph, flags, cap = _QUERY_HEAD.unpack_from(payload)
    at = _QUERY_HEAD.size
    default = named = None
    if flags & _DATASET:
        (n,) = _LEN.unpack_from(payload, at)
        default, named = json.loads(payload[at + 4 : at + 4 + n])
        default = None if default is None else tuple(default)
        named = None if named is None else tuple(named)
        at += 4 + n
    return Query(payload[at:].decode("utf-8"), _MEDIA[solutions], _MEDIA[graph], default, named,
                 bool(flags & _UNION), cap)


def _encode_response(r: Response, **extra: Any) -> bytes:
    """An answer as a frame; the cap headers of :mod:`~tsm_kg.server.results` pack into flags.

    Examples
    --------
    >>> r = Response(200, "text/csv", b"x\\r\\n", (("TSM-Max-Results", "9"), ("TSM-Results-Truncated", "true")))
    >>> _decode_response(_encode_response(r)[4:]) == (r, {})
    True
    """
    flags, cap, others = 0, 0, []
    for name, value in r.headers:
        if name == "TSM-Max-Results" and value.isdigit() and not flags & _CAPPED:
            flags, cap = flags | _CAPPED, int(value)
        elif name == "TSM-Results-Truncated" and value == "true":
            flags |= _TRUNCATED
        else:
            others.append([name, value])
    ctype = r.content_type.encode("utf-8")
    parts = [_ANSWER_HEAD.pack(r.status, flags | (_EXTRA if others or extra else 0), cap, len(ctype)), ctype]
    if others or extra:
        blob = json.dumps([others, extra], ensure_ascii=False).encode("utf-8")
        parts += [_LEN.pack(len(blob)), blob]
    parts.append(r.body)
    return _frame(b"".join(parts))


def _decode_response(payload: bytes) -> tuple[Response, dict[str, Any]]:
    status, flags, cap, n = _ANSWER_HEAD.unpack_from(payload)
    at = _ANSWER_HEAD.size
    ctype = payload[at : at + n].decode("utf-8")
    at += n
    headers: list[tuple[str, str]] = []
    if flags & _CAPPED:
        headers.append(("TSM-Max-Results", str(cap)))
    if flags & _TRUNCATED:
        headers.append(("TSM-Results-Truncated", "true"))
    extra: dict[str, Any] = {}
    if flags & _EXTRA:
        (m,) = _LEN.unpack_from(payload, at)
        others, extra = json.loads(payload[at + 4 : at + 4 + m])
        headers += [(str(a), str(b)) for a, b in others]
        at += 4 + m
    return Response(status, ctype, payload[at:], tuple(headers)), extra


def _recv_exactly(sock: socket.socket, n: int) -> bytes | None:
    parts, got = [], 0
    while got < n:
        chunk = sock.recv(min(n - got, 1 << 20))
        if not chunk:
            return None
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def _recv_frame(sock: socket.socket) -> bytes | None:
    head = _recv_exactly(sock, _LEN.size)
    if head is None:
        return None
    return _recv_exactly(sock, _LEN.unpack(head)[0])


# --------------------------------------------------------------------------- in the child processes


def vm_size_mb(pid: int | str = "self") -> float:
    """A process's address space in MiB (``VmSize`` of ``/proc/PID/status``; 0 where there is no /proc)."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def _die_with_parent(parent: int) -> None:
    # The signal is tied to the thread that forked us; the zygote is single-threaded,
    # and the server forks the zygote from the thread that made it.
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
            pass
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(0)


def _close_inherited(keep: set[int]) -> None:
    # A child inherits the parent's listening and client sockets and pipes; holding them
    # would keep ports bound, or a reader waiting for an end of file, after the server
    # closes. Regular files stay open: a store on disk needs them.
    try:
        fds = [int(name) for name in os.listdir("/proc/self/fd")]
    except OSError:
        fds = list(range(3, 1024))
    for fd in fds:
        if fd <= 2 or fd in keep:
            continue
        try:
            mode = os.fstat(fd).st_mode
            if stat.S_ISSOCK(mode) or stat.S_ISFIFO(mode):
                os.close(fd)
        except OSError:
            pass


def _lock_descriptors() -> None:
    # The lowest free descriptor is where the next open, socket or pipe would go; a limit at
    # that number makes every one of them fail with EMFILE, and nothing can raise it again.
    probe = os.open(os.devnull, os.O_RDONLY)
    os.close(probe)
    resource.setrlimit(resource.RLIMIT_NOFILE, (probe, probe))


def _limit_memory(memory_mb: float | None) -> None:
    if memory_mb is None:
        return
    limit = int((vm_size_mb() + memory_mb) * 2**20)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _serve_queries(conn: socket.socket, store: ox.Store, prefixes: Mapping[str, str], memory_mb: float | None) -> None:
    while True:
        payload = _recv_frame(conn)
        if payload is None:
            return
        try:
            frame = _encode_response(execute(store, _decode_query(payload), prefixes))
        except MemoryError:
            frame = None
        except Exception as exc:  # noqa: BLE001 - a worker answers, whatever happens
            frame = _encode_response(text(500, f"internal error in the query worker: {type(exc).__name__}: {exc}"))
        if frame is None:
            # A heap that hit its limit may be fragmented: answer, then let a fresh worker take over.
            conn.sendall(_encode_response(_memory_response(memory_mb)))
            os._exit(_MEMORY_EXIT)
        conn.sendall(frame)


def _memory_response(memory_mb: float | None) -> Response:
    return text(503, f"query stopped: it needed more memory than a query worker may use ({memory_mb:g} MB); "
                     "a fresh worker has taken its place", (("Retry-After", "1"),))


def _preload_model() -> None:
    from tsm_kg import textmodel
    from tsm_kg.qa.resolve import similarity_enabled

    # the question fallback runs the light ONNX encoder (tsm_kg.textmodel.encoder), never sentence-transformers
    if textmodel.encoder_available() and similarity_enabled():
        try:
            textmodel.encoder()
        except TsmError as exc:  # the fallback then says so in its answers; the answerer keeps going
            log.warning("%s", exc)


def _serve_questions(conn: socket.socket, knowledge_map: Any, preload: bool) -> None:
    lock = threading.Lock()

    def send(frame: bytes) -> None:
        with lock:
            conn.sendall(frame)

    def warm_up() -> None:
        try:
            if preload:
                _preload_model()
        except Exception as exc:  # noqa: BLE001 - questions are still answered, without the model
            print(f"the sentence model was not preloaded: {type(exc).__name__}: {exc}", file=sys.stderr)
        finally:
            send(_encode_response(Response(200, "", b""), ready=True))

    threading.Thread(target=warm_up, daemon=True).start()
    while True:
        payload = _recv_frame(conn)
        if payload is None:
            return
        try:
            question, here = json.loads(payload)
            answer = knowledge_map.ask(question, here=here)
            response = Response(200, "application/json", json.dumps(answer.to_dict(), ensure_ascii=False).encode("utf-8"))
        except TsmError as exc:
            response = text(400, str(exc))
        except Exception as exc:  # noqa: BLE001 - the answerer answers, whatever happens
            response = text(500, f"internal error in the question answerer: {type(exc).__name__}: {exc}")
        send(_encode_response(response))


def _zygote_loop(ctrl: socket.socket, store: ox.Store, knowledge_map: Any, prefixes: Mapping[str, str],
                 memory_mb: float | None, preload: bool) -> None:
    # Children are reaped by the kernel; Ctrl-C at a terminal reaches the whole process
    # group, and the server, not the signal, ends us.
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    me = os.getpid()
    while True:
        try:
            kind = ctrl.recv(1)
        except OSError:
            return
        if kind not in (QUERY, ANSWER):
            return
        opened: list[Any] = []
        try:
            ours, theirs = socket.socketpair()
            opened += [ours, theirs]
            err_read, err_write = os.pipe()
            opened += [err_read, err_write]
            pid = os.fork()
        except OSError as exc:
            # Out of processes or descriptors for now (EAGAIN, EMFILE): say so, and stay ready
            # for the next request rather than leave the server without a way to get workers.
            for item in opened:
                item.close() if isinstance(item, socket.socket) else os.close(item)
            try:
                ctrl.send(_PID.pack(-(exc.errno or 1)))
            except OSError:
                return
            continue
        if pid == 0:
            try:
                _die_with_parent(me)
                ctrl.close()
                ours.close()
                os.close(err_read)
                os.dup2(err_write, 2)
                os.close(err_write)
                # Rust prints a backtrace on an abort when asked to, and a faulthandler inherited
                # from the parent (pytest's, PYTHONFAULTHANDLER) would dump every thread to the
                # server's own stderr: a worker over its memory limit is expected to abort, and
                # the one line on its own stderr is enough.
                os.environ["RUST_BACKTRACE"] = "0"
                faulthandler.disable()
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                if kind == QUERY:
                    _limit_memory(memory_mb)
                    _lock_descriptors()
                    _serve_queries(theirs, store, prefixes, memory_mb)
                else:
                    _serve_questions(theirs, knowledge_map, preload)
            finally:
                os._exit(0)
        theirs.close()
        os.close(err_write)
        fds = [ours.fileno(), err_read]
        pidfd = -1
        if hasattr(os, "pidfd_open"):
            try:
                pidfd = os.pidfd_open(pid)
                fds.append(pidfd)
            except OSError:  # already gone (and reaped): the server sees its socket closed
                pidfd = -1
        try:
            socket.send_fds(ctrl, [_PID.pack(pid)], fds)
        except OSError:
            return
        finally:
            ours.close()
            os.close(err_read)
            if pidfd >= 0:
                os.close(pidfd)


class Zygote:
    """The process that forks every worker; forked itself by the server right after the map is loaded.

    Parameters
    ----------
    store : pyoxigraph.Store
        The loaded store the workers share.
    knowledge_map : KnowledgeMap or None
        What the answerer answers questions with.
    prefixes : mapping
        Prefixes predeclared for every query.
    memory_mb : float or None
        What a query worker may add to its address space (None: no limit).
    preload_model : bool
        Whether the answerer loads the sentence model as soon as it starts.
    """

    def __init__(self, store: ox.Store, knowledge_map: Any, prefixes: Mapping[str, str], memory_mb: float | None,
                 preload_model: bool = False) -> None:
        ctrl, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:
            try:
                _die_with_parent(parent)
                ctrl.close()
                devnull = os.open(os.devnull, os.O_RDWR)
                for fd in (0, 1, 2):
                    os.dup2(devnull, fd)
                os.close(devnull)
                _close_inherited(keep={child.fileno()})
                _zygote_loop(child, store, knowledge_map, dict(prefixes), memory_mb, preload_model)
            finally:
                os._exit(0)
        child.close()
        self.pid = pid
        self._ctrl = ctrl
        self._lock = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._pending: collections.deque[asyncio.Future] = collections.deque()
        self._closed = False

    def _read_reply(self) -> _Child | OSError:
        """The worker the zygote forked, or the OSError its fork failed with."""
        msg, fds, _flags, _addr = socket.recv_fds(self._ctrl, _PID.size, 3)
        if len(msg) == _PID.size and not fds and _PID.unpack(msg)[0] < 0:
            errno = -_PID.unpack(msg)[0]
            return OSError(errno, os.strerror(errno))
        if len(msg) != _PID.size or len(fds) < 2:
            for fd in fds:
                os.close(fd)
            raise ServerError("the worker zygote process is gone; restart the server")
        return _Child(_PID.unpack(msg)[0], fds[0], fds[1], fds[2] if len(fds) > 2 else -1)

    def spawn(self, kind: bytes) -> _Child:
        """Fork a worker of ``kind`` and wait for it (before the event loop runs)."""
        with self._lock:
            if self._closed:
                raise ServerError("the worker zygote is closed")
            try:
                self._ctrl.sendall(kind)
                child = self._read_reply()
            except OSError as exc:
                raise ServerError(f"the worker zygote process is gone ({exc}); restart the server") from None
            if isinstance(child, OSError):
                raise ServerError(f"cannot start a worker process: {child.strerror}") from None
            return child

    def attach(self, loop: asyncio.AbstractEventLoop) -> None:
        """Take later spawn requests from ``loop`` without blocking it."""
        self._loop = loop
        self._ctrl.setblocking(False)
        loop.add_reader(self._ctrl.fileno(), self._on_reply)

    def detach(self) -> None:
        if self._loop is not None:
            self._loop.remove_reader(self._ctrl.fileno())
            self._loop = None
            for fut in self._pending:
                if not fut.done():
                    fut.set_exception(ServerError("the server is stopping"))
            self._pending.clear()
            if not self._closed:
                self._ctrl.setblocking(True)

    def spawn_async(self, kind: bytes) -> asyncio.Future:
        """Ask for a worker of ``kind``; the future gets it once forked, or the OSError the fork failed with."""
        assert self._loop is not None
        fut = self._loop.create_future()
        try:
            self._ctrl.send(kind)
        except OSError as exc:
            fut.set_exception(ServerError(f"the worker zygote process is gone ({exc}); restart the server"))
            return fut
        self._pending.append(fut)
        return fut

    def _on_reply(self) -> None:
        try:
            child = self._read_reply()
        except BlockingIOError:
            return
        except (OSError, ServerError) as exc:
            assert self._loop is not None
            self._loop.remove_reader(self._ctrl.fileno())
            while self._pending:
                fut = self._pending.popleft()
                if not fut.done():
                    fut.set_exception(ServerError(f"the worker zygote process is gone ({exc})"))
            return
        fut = self._pending.popleft() if self._pending else None
        if fut is None or fut.done():
            if not isinstance(child, OSError):
                child.kill()
        else:
            fut.set_result(child)  # a worker, or the OSError its fork failed with

    def close(self) -> None:
        """End the zygote (its workers die with it; the pools kill theirs first)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self.detach()
        self._ctrl.close()
        try:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass


# --------------------------------------------------------------------------- the server side


class _Child:
    """One worker as the server sees it: its process, its socket and what it writes to stderr."""

    def __init__(self, pid: int, sock_fd: int, err_fd: int, pidfd: int) -> None:
        self.pid = pid
        self.sock = socket.socket(fileno=sock_fd)
        self.err_fd = err_fd
        self.pidfd = pidfd
        self.err = b""
        self.transport: asyncio.Transport | None = None
        self.loop: asyncio.AbstractEventLoop | None = None  # where err_fd is watched
        self.job: _Job | None = None
        self.stale = 0  # answers still owed for requests already answered 503
        self.ready = True
        self.dead = False
        self.killed = False

    def kill(self) -> None:
        if self.dead:
            return
        self.dead = True
        try:
            if self.pidfd >= 0:
                signal.pidfd_send_signal(self.pidfd, signal.SIGKILL)
            else:
                os.kill(self.pid, signal.SIGKILL)
        except (ProcessLookupError, OSError):
            pass
        self.close_fds()

    def close_fds(self) -> None:
        # A descriptor closed while the loop still watches it would hand the loop's events for
        # its number, soon reused by a client socket, to this dead worker's reader.
        if self.loop is not None and self.err_fd >= 0:
            try:
                self.loop.remove_reader(self.err_fd)
            except RuntimeError:  # the loop is already closed, and with it its selector
                pass
            self.loop = None
        if self.transport is not None:
            self.transport.abort()
            self.transport = None
        else:
            self.sock.close()
        for name in ("err_fd", "pidfd"):
            fd = getattr(self, name)
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
                setattr(self, name, -1)

    def read_err(self) -> None:
        """Take what the worker wrote to stderr (a Rust allocation failure says so there)."""
        if self.err_fd < 0:
            return
        while True:
            try:
                data = os.read(self.err_fd, 4096)
            except (BlockingIOError, OSError):
                return
            if not data:
                return
            self.err = (self.err + data)[-2048:]


class _Job:
    __slots__ = ("frame", "future", "timer", "worker", "timeout")

    def __init__(self, frame: bytes, future: asyncio.Future, timeout: float) -> None:
        self.frame = frame
        self.future = future
        self.timeout = timeout
        self.timer: asyncio.TimerHandle | None = None
        self.worker: _Child | None = None


class _ChildProtocol(asyncio.Protocol):
    def __init__(self, pool: WorkerPool, child: _Child) -> None:
        self.pool = pool
        self.child = child
        self.buf = bytearray()

    def data_received(self, data: bytes) -> None:
        self.buf += data
        while len(self.buf) >= _LEN.size:
            (n,) = _LEN.unpack_from(self.buf)
            if len(self.buf) < _LEN.size + n:
                return
            payload = bytes(self.buf[_LEN.size : _LEN.size + n])
            del self.buf[: _LEN.size + n]
            self.pool._on_frame(self.child, payload)

    def connection_lost(self, exc: Exception | None) -> None:
        self.pool._on_lost(self.child)


class WorkerPool:
    """Processes of one kind (query workers, or the one answerer), driven from the server's event loop.

    Parameters
    ----------
    zygote : Zygote
        Where workers come from.
    size : int
        How many.
    kind : bytes
        :data:`QUERY` or :data:`ANSWER`.
    memory_mb : float or None
        The query workers' memory limit, for messages.
    """

    def __init__(self, zygote: Zygote, size: int, kind: bytes = QUERY, memory_mb: float | None = None) -> None:
        self._zygote = zygote
        self.kind = kind
        self.size = size
        self.memory_mb = memory_mb
        self.respawned = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._all: dict[int, _Child] = {}
        self._idle: list[_Child] = []
        self._waiting: collections.deque[_Job] = collections.deque()
        self._closed = False
        for _ in range(size):
            child = zygote.spawn(kind)
            child.ready = kind == QUERY
            self._all[child.pid] = child

    @property
    def worker_pids(self) -> tuple[int, ...]:
        """Process ids of the live workers (for monitoring, tests and benchmarks)."""
        return tuple(pid for pid, c in self._all.items() if not c.dead)

    @property
    def ready(self) -> bool:
        """Whether every worker has said it is ready (the answerer, once its warm-up is done)."""
        return all(c.ready for c in self._all.values())

    async def attach(self, loop: asyncio.AbstractEventLoop) -> None:
        """Start talking to the workers from ``loop``."""
        self._loop = loop
        for child in list(self._all.values()):
            await self._connect(child)

    async def _connect(self, child: _Child) -> None:
        assert self._loop is not None
        child.sock.setblocking(False)
        os.set_blocking(child.err_fd, False)
        self._loop.add_reader(child.err_fd, self._on_err, child)
        child.loop = self._loop
        transport, _ = await self._loop.create_unix_connection(lambda: _ChildProtocol(self, child), sock=child.sock)
        child.transport = transport
        # An answerer still warming up takes questions already (they wait for the model only if
        # they need it); it is just not killed at the time limit until it says it is ready.
        if not child.dead:
            self._idle.append(child)
            self._pump()

    def _on_err(self, child: _Child) -> None:
        before = len(child.err)
        child.read_err()
        if len(child.err) == before and child.loop is not None and child.err_fd >= 0:
            child.loop.remove_reader(child.err_fd)  # end of file: the worker is gone
            child.loop = None

    def submit(self, frame: bytes, timeout: float) -> asyncio.Future:
        """Queue one request frame; the future gets its :class:`Response` (503 past ``timeout`` seconds)."""
        assert self._loop is not None
        job = _Job(frame, self._loop.create_future(), timeout)
        job.timer = self._loop.call_later(timeout, self._expire, job)
        self._waiting.append(job)
        self._pump()
        return job.future

    def _pump(self) -> None:
        while self._waiting and self._idle:
            job = self._waiting.popleft()
            if job.future.done():
                continue
            child = self._idle.pop()
            child.job = job
            job.worker = child
            assert child.transport is not None
            child.transport.write(job.frame)

    def _on_frame(self, child: _Child, payload: bytes) -> None:
        try:
            response, extra = _decode_response(payload)
        except (ValueError, struct.error, TypeError, IndexError) as exc:
            log.error("worker %d sent a malformed answer (%s); it is replaced", child.pid, exc)
            self._kill_and_replace(child)
            return
        if extra.get("ready"):
            child.ready = True
            return
        if child.stale:
            child.stale -= 1
        else:
            job, child.job = child.job, None
            if job is not None:
                self._finish(job, response)
        if child.stale == 0 and child.job is None and not child.dead:
            self._idle.append(child)
            self._pump()

    def _finish(self, job: _Job, response: Response) -> None:
        if job.timer is not None:
            job.timer.cancel()
        if not job.future.done():
            job.future.set_result(response)

    def _expire(self, job: _Job) -> None:
        if job.future.done():
            return
        child = job.worker
        seconds = f"{job.timeout:g}"
        if child is None:
            what = "query worker" if self.kind == QUERY else "question answerer"
            job.future.set_result(text(503, f"no {what} became free within the time limit of {seconds} s",
                                       (("Retry-After", "1"),)))
            return
        if self.kind == ANSWER and not child.ready:
            # Still loading the sentence model: killing it would only start the load again.
            child.job = None
            child.stale += 1
            job.future.set_result(text(503, f"the question answerer is still loading its sentence model; the "
                                            f"question ran past the time limit of {seconds} s, ask again shortly",
                                       (("Retry-After", "5"),)))
            return
        child.job = None
        child.killed = True
        what = "query" if self.kind == QUERY else "question"
        job.future.set_result(text(503, f"{what} stopped: it ran past the time limit of {seconds} s",
                                   (("Retry-After", "1"),)))
        self._kill_and_replace(child)

    def _kill_and_replace(self, child: _Child) -> None:
        child.kill()
        self._forget(child)

    def _on_lost(self, child: _Child) -> None:
        if child.dead and child.job is None:
            return
        child.read_err()
        job, child.job = child.job, None
        child.dead = True
        if job is not None:
            if _RUST_OOM in child.err:
                response = _memory_response(self.memory_mb)
            else:
                last = child.err.decode("utf-8", "replace").strip().splitlines()[-1:] or ["no message"]
                response = text(500, f"the {'query worker' if self.kind == QUERY else 'question answerer'} died while "
                                     f"running the request ({last[0][:200]}); a fresh one has taken its place")
            self._finish(job, response)
        child.close_fds()
        self._forget(child)

    def _forget(self, child: _Child) -> None:
        self._all.pop(child.pid, None)
        if child in self._idle:
            self._idle.remove(child)
        if self._closed or self._loop is None:
            return
        self.respawned += 1
        self._loop.create_task(self._respawn())

    async def _respawn(self) -> None:
        while True:
            try:
                child = await self._zygote.spawn_async(self.kind)
            except ServerError as exc:  # the zygote itself is gone: nothing to retry
                if not self._closed:
                    log.error("%s", exc)
                return
            if not isinstance(child, OSError):
                break
            if self._closed:
                return
            log.error("cannot start a worker process now (%s); trying again in a second", child.strerror)
            await asyncio.sleep(1.0)
        if self._closed:
            child.kill()
            return
        child.ready = self.kind == QUERY
        self._all[child.pid] = child
        try:
            await self._connect(child)
        except OSError as exc:  # out of descriptors, say: one worker fewer, and the log says so
            log.error("a fresh worker could not be connected (%s); %d remain", exc, len(self._all) - 1)
            self._all.pop(child.pid, None)
            child.kill()

    def close(self) -> None:
        """Kill every worker; pending requests get 503."""
        self._closed = True
        for job in self._waiting:
            if not job.future.done():
                job.future.set_result(text(503, "the server is stopping"))
            if job.timer is not None:
                job.timer.cancel()
        self._waiting.clear()
        for child in list(self._all.values()):
            if child.job is not None:
                self._finish(child.job, text(503, "the server is stopping"))
            child.kill()
        self._all.clear()
        self._idle.clear()
        self._loop = None
