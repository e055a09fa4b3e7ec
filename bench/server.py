"""The endpoint against ``oxigraph serve-read-only``: same data, same client, same concurrency.

Run: ``.venv/bin/python bench/server.py`` (about 2 minutes on 2 cores).

Both servers get the same synthetic map (``bench/kg.py``'s generator,
asserted and inferred graphs, the union as default graph): ``tsm-kg serve``
on its ``tsm.json``, and Oxigraph's Rust server on the same quads, loaded
with ``oxigraph load``. One client process drives each in turn, in
alternating rounds (ours, Oxigraph, ours, ...), so that a change of load on
a shared machine falls on both alike. The client is a small selector loop
over keep-alive connections that sends prepared requests and reads each
answer to its end; it spends the same CPU on both servers.

Workloads (each a list of distinct queries picked from the map, sent in turn):

* ``lookup``: 20 labelled objects of a random room (``LIMIT 20``), SPARQL JSON;
* ``room``: every object of a random room with its label (no LIMIT: the capped
  path), SPARQL JSON;
* ``ask``: whether a random room holds a given label;
* ``construct``: the objects of a random room as Turtle.

Printed per workload and server: queries/s (median of the rounds), p50 and p99
latency over every request of the rounds, errors, and ours/Oxigraph.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import selectors
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

ONT = "https://w3id.org/tsm-kg/ontology#"


def workloads(tsm, count: int, seed: int) -> dict[str, list[tuple[str, str]]]:
    """``name -> [(query, Accept)]``, ``count`` distinct queries each."""
    from tsm_kg.io.rdf import iris

    rng = random.Random(seed)
    rooms = [iris.node_iri(tsm.name, r).value for r in tsm.rooms]
    labels = sorted({o.label for r in tsm.rooms.values() for o in r.scene_graph.objects})
    out: dict[str, list[tuple[str, str]]] = {"lookup": [], "room": [], "ask": [], "construct": []}
    for _ in range(count):
        room = rooms[rng.randrange(len(rooms))]
        label = labels[rng.randrange(len(labels))]
        out["lookup"].append((f"SELECT ?o ?l WHERE {{ ?o <{ONT}locatedIn> <{room}> ; <{ONT}label> ?l }} LIMIT 20",
                              "application/sparql-results+json"))
        out["room"].append((f"SELECT ?o ?l WHERE {{ ?o <{ONT}locatedIn> <{room}> ; <{ONT}label> ?l }}",
                            "application/sparql-results+json"))
        out["ask"].append((f'ASK {{ ?o <{ONT}locatedIn> <{room}> ; <{ONT}label> "{label}" }}',
                           "application/sparql-results+json"))
        out["construct"].append((f"CONSTRUCT {{ ?o <{ONT}label> ?l }} WHERE {{ ?o <{ONT}locatedIn> <{room}> ; "
                                 f"<{ONT}label> ?l }}", "text/turtle"))
    return out


# --------------------------------------------------------------------------- the client


def _requests(host: str, port: int, path: str, queries: list[tuple[str, str]]) -> list[bytes]:
    return [(f"GET {path}?{urllib.parse.urlencode({'query': q})} HTTP/1.1\r\nHost: {host}:{port}\r\n"
             f"Accept: {accept}\r\n\r\n").encode() for q, accept in queries]


def _chunks_complete(buf: bytes, at: int) -> bool:
    """Whether a chunked body starting at ``at`` has arrived up to its last, empty chunk."""
    while True:
        line_end = buf.find(b"\r\n", at)
        if line_end < 0:
            return False
        size = int(buf[at:line_end].split(b";")[0], 16)
        at = line_end + 2 + size + 2
        if at > len(buf):
            return False
        if size == 0:
            return True


def drive(host: str, port: int, requests: list[bytes], connections: int, seconds: float) -> dict:
    """Keep ``connections`` keep-alive connections busy for ``seconds``; latencies in ms and errors."""
    sel = selectors.DefaultSelector()
    latencies: list[float] = []
    errors: list[str] = []
    state = {}
    nxt = [0]

    def send(sock: socket.socket) -> None:
        st = state[sock]
        st["buf"] = b""
        st["t0"] = time.perf_counter()
        try:
            sock.sendall(requests[nxt[0] % len(requests)])
        except OSError as exc:
            errors.append(f"send failed: {exc}")
        nxt[0] += 1

    for _ in range(connections):
        sock = socket.create_connection((host, port))
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        state[sock] = {}
        sel.register(sock, selectors.EVENT_READ)
        send(sock)
    end = time.perf_counter() + seconds
    start = time.perf_counter()
    while state:
        for key, _ in sel.select(1.0):
            sock = key.fileobj
            st = state[sock]
            try:
                data = sock.recv(1 << 20)
            except OSError as exc:
                errors.append(f"connection failed: {exc}")
                data = b""
            if not data:
                errors.append("connection closed")
                sel.unregister(sock)
                sock.close()
                del state[sock]
                continue
            st["buf"] += data
            buf = st["buf"]
            head_end = buf.find(b"\r\n\r\n")
            if head_end < 0:
                continue
            if "need" not in st or st.get("head_end") != head_end:
                head = buf[:head_end].decode("latin-1").lower()
                length, chunked = 0, False
                for line in head.split("\r\n")[1:]:
                    if line.startswith("content-length:"):
                        length = int(line.split(":", 1)[1])
                    elif line.startswith("transfer-encoding:") and "chunked" in line:
                        chunked = True
                st["need"] = -1 if chunked else head_end + 4 + length
                st["head_end"] = head_end
                st["status"] = buf[9:12]
            if st["need"] < 0:  # chunked (Oxigraph streams rows): complete at the zero-size chunk
                if not _chunks_complete(buf, head_end + 4):
                    continue
            elif len(buf) < st["need"]:
                continue
            latencies.append((time.perf_counter() - st["t0"]) * 1000)
            if st["status"] != b"200":
                errors.append(buf[:300].decode("latin-1").replace("\r\n", " | "))
            st.pop("need")
            st.pop("head_end")
            if time.perf_counter() < end:
                send(sock)
            else:
                sel.unregister(sock)
                sock.close()
                del state[sock]
    return {"elapsed": time.perf_counter() - start, "latencies": latencies, "errors": errors}


def _client_main() -> None:
    args = json.loads(sys.stdin.read())
    requests = [r.encode("latin-1") for r in args["requests"]]
    result = drive(args["host"], args["port"], requests, args["connections"], args["seconds"])
    result["cpu_s"] = time.process_time()
    sys.stdout.write(json.dumps(result))


def run_client(host: str, port: int, path: str, queries: list[tuple[str, str]], connections: int,
               seconds: float) -> dict:
    """One round from a fresh client process (so the client never shares an interpreter with a server)."""
    payload = {"host": host, "port": port, "connections": connections, "seconds": seconds,
               "requests": [r.decode("latin-1") for r in _requests(host, port, path, queries)]}
    done = subprocess.run([sys.executable, __file__, "--client"], input=json.dumps(payload), capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise RuntimeError(f"the client failed: {done.stderr[-2000:]}")
    return json.loads(done.stdout)


# --------------------------------------------------------------------------- the servers


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(port: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"nothing listens on {port}")


def start_ours(tsm_path: Path, workers: int | None) -> tuple[subprocess.Popen, int]:
    port = _free_port()
    exe = Path(sys.executable).with_name("tsm-kg")
    cmd = [str(exe), "serve", str(tsm_path), "--port", str(port), "--quiet", "--timeout", "30"]
    if workers:
        cmd += ["--workers", str(workers)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=dict(os.environ, TSM_KG_EMBEDDINGS="0"))
    _wait(port, proc)
    return proc, port


def start_oxigraph(store, tmp: Path) -> tuple[subprocess.Popen, int]:
    import pyoxigraph as ox

    exe = Path(sys.executable).with_name("oxigraph")
    dump = tmp / "data.nq"
    store.dump(str(dump), format=ox.RdfFormat.N_QUADS)
    subprocess.run([str(exe), "load", "--location", str(tmp / "db"), "--file", str(dump)], check=True,
                   capture_output=True)
    port = _free_port()
    proc = subprocess.Popen([str(exe), "serve-read-only", "--location", str(tmp / "db"), "--bind",
                             f"127.0.0.1:{port}", "--union-default-graph", "--timeout-s", "30"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _wait(port, proc)
    return proc, port


def own_cpu(pid: int) -> float:
    """User + system CPU seconds of one process (its threads; not its children)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def tree_cpu(pid: int) -> float:
    """User + system CPU seconds of a process and its live descendants (Linux /proc)."""
    total = 0.0
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12]) + int(fields[13]) + int(fields[14])) / os.sysconf("SC_CLK_TCK")
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return total
    return total + sum(tree_cpu(int(c)) for c in children)


PROXY = r"""
import asyncio, sys, urllib.parse
from tsm_kg.server import policy

UP = ("127.0.0.1", int(sys.argv[1]))


async def read_message(reader):
    head = await reader.readuntil(b"\r\n\r\n")
    length, chunked = 0, False
    for line in head.split(b"\r\n")[1:]:
        if line[:15].lower() == b"content-length:":
            length = int(line[15:])
        elif line[:18].lower() == b"transfer-encoding:" and b"chunked" in line.lower():
            chunked = True
    if not chunked:
        return head, await reader.readexactly(length) if length else b""
    parts = []  # relayed as they came, chunk framing and all
    while True:
        size_line = await reader.readuntil(b"\r\n")
        size = int(size_line.split(b";")[0], 16)
        parts.append(size_line + await reader.readexactly(size + 2))
        if size == 0:
            return head, b"".join(parts)


async def client(reader, writer):
    up_reader, up_writer = await asyncio.open_connection(*UP)
    try:
        while True:
            head, body = await read_message(reader)
            target = head.split(b" ", 2)[1].decode("latin-1")
            query = urllib.parse.parse_qs(urllib.parse.urlsplit(target).query).get("query", [""])[0]
            refused = policy.refusal(query)
            if refused is not None:
                text = refused[1].encode()
                writer.write(b"HTTP/1.1 %d Refused\r\nContent-Length: %d\r\n\r\n" % (refused[0], len(text)) + text)
                continue
            up_writer.write(head.replace(b"/sparql", b"/query", 1) + body)
            answer_head, answer_body = await read_message(up_reader)
            writer.write(answer_head + answer_body)
    except (asyncio.IncompleteReadError, ConnectionError):
        pass
    finally:
        writer.close()
        up_writer.close()


async def main():
    server = await asyncio.start_server(client, "127.0.0.1", int(sys.argv[2]))
    await server.serve_forever()

asyncio.run(main())
"""


def start_proxy(upstream_port: int) -> tuple[subprocess.Popen, int]:
    """The least a safe Oxigraph needs: a proxy that refuses SERVICE, in front of ``oxigraph serve-read-only``."""
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-c", PROXY, str(upstream_port), str(port)], cwd=str(Path(__file__).parents[1]))
    _wait(port, proc)
    return proc, port


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _summary(rounds: list[dict]) -> dict:
    lat = sorted(x for r in rounds for x in r["latencies"])
    n = len(lat)
    return {
        "qps": statistics.median(len(r["latencies"]) / r["elapsed"] for r in rounds),
        "p50_ms": lat[n // 2] if n else float("nan"),
        "p99_ms": lat[min(n - 1, int(n * 0.99))] if n else float("nan"),
        "requests": n,
        "errors": sum(len(r["errors"]) for r in rounds),
        "error_samples": [e for r in rounds for e in r["errors"]][:3],
        "client_cpu_us": 1e6 * sum(r["cpu_s"] for r in rounds) / max(1, n),
        "server_cpu_us": 1e6 * sum(r["server_cpu_s"] for r in rounds) / max(1, n),
        "front_cpu_us": 1e6 * sum(r["front_cpu_s"] for r in rounds) / max(1, n),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rooms", type=int, default=100)
    ap.add_argument("--objects-per-room", type=int, default=50)
    ap.add_argument("--relations-per-room", type=int, default=100)
    ap.add_argument("--seconds", type=float, default=4.0, help="length of one round")
    ap.add_argument("--rounds", type=int, default=3, help="rounds per server and workload")
    ap.add_argument("--connections", type=int, nargs="+", default=[8])
    ap.add_argument("--workloads", nargs="+", default=["lookup", "room", "ask", "construct"])
    ap.add_argument("--workers", type=int, default=None, help="tsm-kg serve --workers (default: its own)")
    ap.add_argument("--proxy", action="store_true",
                    help="also measure Oxigraph behind a minimal SERVICE-refusing asyncio proxy (what exposing it safely needs)")
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.client:
        _client_main()
        return 0

    from kg import make_tsm

    from tsm_kg.io import tsmjson
    from tsm_kg.kg.store import TsmStore

    tsm = make_tsm(args.rooms, args.objects_per_room, args.relations_per_room)
    store = TsmStore.of(tsm).store
    mixes = workloads(tsm, 200, seed=1)
    figures: dict = {"map": {"rooms": args.rooms, "objects": args.rooms * args.objects_per_room, "quads": len(store)},
                     "machine": {"cpus": os.cpu_count(), "load_before": os.getloadavg()[0]}, "runs": []}
    print(f"map: {args.rooms} rooms, {args.rooms * args.objects_per_room} objects, {len(store)} quads; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        tsmjson.write(tsm, tmp / "tsm.json")
        ours, our_port = start_ours(tmp / "tsm.json", args.workers)
        theirs, their_port = start_oxigraph(store, tmp)
        proxy, proxy_port = start_proxy(their_port) if args.proxy else (None, None)
        try:
            print(f"{'workload':10s} {'conns':>5s} {'server':9s} {'q/s':>8s} {'p50 ms':>8s} {'p99 ms':>8s} "
                  f"{'errors':>6s} {'cpu us/q':>9s} {'main us/q':>9s} {'ours/oxigraph':>14s}")
            for name in args.workloads:
                for conns in args.connections:
                    servers = {"tsm-kg": (ours.pid, our_port, "/sparql"), "oxigraph": (theirs.pid, their_port, "/query")}
                    if proxy is not None:
                        servers["ox+proxy"] = (proxy.pid, proxy_port, "/sparql")
                    rounds: dict[str, list[dict]] = {label: [] for label in servers}
                    procs = {"tsm-kg": ours, "oxigraph": theirs, "ox+proxy": proxy}
                    for label, (pid, port, path) in servers.items():  # warm-up, not counted
                        if procs[label].poll() is not None:
                            raise RuntimeError(f"{label} exited with status {procs[label].returncode}")
                        run_client("127.0.0.1", port, path, mixes[name], conns, min(1.0, args.seconds))
                    for _ in range(args.rounds):
                        for label, (pid, port, path) in servers.items():
                            extra = theirs.pid if label == "ox+proxy" else None  # the proxy's work and Oxigraph's
                            cpu0, front0 = tree_cpu(pid) + (tree_cpu(extra) if extra else 0), own_cpu(pid)
                            result = run_client("127.0.0.1", port, path, mixes[name], conns, args.seconds)
                            result["server_cpu_s"] = tree_cpu(pid) + (tree_cpu(extra) if extra else 0) - cpu0
                            result["front_cpu_s"] = own_cpu(pid) - front0
                            rounds[label].append(result)
                    summaries = {label: _summary(r) for label, r in rounds.items()}
                    base = summaries["oxigraph"]["qps"]
                    for label, s in summaries.items():
                        ratio = s["qps"] / base if base else float("nan")
                        print(f"{name:10s} {conns:5d} {label:9s} {s['qps']:8.0f} {s['p50_ms']:8.2f} {s['p99_ms']:8.2f} "
                              f"{s['errors']:6d} {s['server_cpu_us']:9.0f} {s['front_cpu_us']:9.0f} "
                              f"{ratio if label != 'oxigraph' else float('nan'):14.2f}")
                        for sample in s["error_samples"]:
                            print("   error:", sample)
                    figures["runs"].append({"workload": name, "connections": conns, **summaries,
                                            "ratio": summaries["tsm-kg"]["qps"] / base if base else float("nan")})
        finally:
            _stop(ours)
            _stop(theirs)
            if proxy is not None:
                _stop(proxy)
    figures["machine"]["load_after"] = os.getloadavg()[0]
    print("JSON " + json.dumps(figures, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
