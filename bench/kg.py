"""Knowledge-graph benchmark: a large synthetic TSM through emission, load, queries, reasoning and the endpoint.

Run: ``.venv/bin/python bench/kg.py`` (about 3 minutes on 2 cores). Prints
figures and checks them against the aims of the issue:

* emission + load of 1,000 rooms, 1,000 doors, 100,000 objects and
  200,000 relations under 15 s;
* every named query (``queries/*.rq``) under 20 ms median;
* the endpoint at >= 500 simple SELECTs per second from 8 concurrent
  clients for 20 s, with zero errors.

The rdflib comparison runs both engines on the *same* data in the same run.
rdflib needs minutes and gigabytes to load the full map (NOTES.md: 67 s and
1 GB for 823k triples), so it runs on a documented subset, a map of the same
shape with ``1/--subset`` of the rooms (default 1/200: 5 rooms, 500
objects, 1,000 relations, about 22k triples with the inferred ones), on
which pyoxigraph is timed too; the ratio is per query on that subset. Two
rdflib queries (``objects_on_label``, ``relation``) take seconds even on 2
rooms and grow faster than the map, hence so small a subset; an rdflib
query slower than 1 s is timed once.

The endpoint clients run in a separate process (8 threads, one keep-alive
connection each), so their Python does not share the server's interpreter.
"""

from __future__ import annotations

import argparse
import http.client
import json
import multiprocessing as mp
import os
import random
import statistics
import sys
import threading
import time
import urllib.parse
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap  # noqa: E402

CATEGORIES = ("kitchen", "bedroom", "living_room", "bathroom", "office", "corridor", "dining_room", "storage")
LABELS = ("table", "chair", "cup", "bottle", "book", "lamp", "sofa", "bed", "plant", "tv", "laptop", "bowl",
          "vase", "clock", "pillow", "box", "shelf", "cabinet", "desk", "monitor", "keyboard", "mouse",
          "towel", "sink", "toilet", "picture", "rug", "basket", "phone", "remote")
PREDICATES = ("on", "next to", "under", "in", "near", "behind", "in front of", "above")


def make_tsm(rooms: int = 1000, objects_per_room: int = 100, relations_per_room: int = 200, seed: int = 0,
             name: str = "bench") -> TSM:
    """A corridor-like chain of rooms: door i joins room i and room i+1 (the last door closes a ring)."""
    rng = random.Random(seed)
    room_map: dict[str, Room] = {}
    counters: dict[str, int] = {}
    for i in range(rooms):
        cat = CATEGORIES[i % len(CATEGORIES)]
        counters[cat] = counters.get(cat, 0) + 1
        objs = []
        for j in range(objects_per_room):
            label = LABELS[rng.randrange(len(LABELS))]
            top = ((label, 0.8), (LABELS[(LABELS.index(label) + 1) % len(LABELS)], 0.15))
            objs.append(SceneObject(f"o{i}_{j}", label, (i * 5.0 + rng.random() * 4, rng.random() * 4, rng.random() * 2),
                                    (0.1, 0.1, 0.1), top, 100 + j))
        rels = []
        seen = set()
        while len(rels) < relations_per_room:
            a, b = rng.randrange(objects_per_room), rng.randrange(objects_per_room)
            pred = PREDICATES[rng.randrange(len(PREDICATES))]
            if a == b or (a, pred, b) in seen:
                continue
            seen.add((a, pred, b))
            rels.append(Relation(f"o{i}_{a}", pred, f"o{i}_{b}", round(rng.random(), 3)))
        room_map[f"room_{i}"] = Room(f"room_{i}", f"{cat}_{counters[cat]}", (i * 5.0 + 2, 2.0),
                                     SceneGraph(tuple(objs), tuple(rels)))
    doors: dict[str, Door] = {}
    edges: list[Edge] = []
    for k in range(rooms):
        a, b = f"room_{k}", f"room_{(k + 1) % rooms}"
        x = k * 5.0 + 4.5
        doors[f"door_{k}"] = Door(f"door_{k}", (x, 2.0), (x, 1.5), (x, 2.5), (a, b))
        for room in (a, b):
            edges.append(Edge(room, f"door_{k}", Behavior.LR, 2.5, room))
            edges.append(Edge(f"door_{k}", room, Behavior.ER, 2.5, room))
    for i in range(rooms):
        left, right = f"door_{(i - 1) % rooms}", f"door_{i}"
        edges.append(Edge(left, right, Behavior.CR, 5.0, f"room_{i}"))
        edges.append(Edge(right, left, Behavior.CR, 5.0, f"room_{i}"))
    return TSM(TopoMap(room_map, doors, tuple(edges)), name=name)


def bindings_for(name: str, tsm: TSM) -> dict:
    """Typical inputs of each named query (queries.md), picked from the map so that they match something."""
    room = f"room_{min(7, len(tsm.rooms) - 1)}"
    sg = tsm.rooms[room].scene_graph
    labels = {o.id: o.label for o in sg.objects}
    on = next(r for r in sg.relations if r.predicate == "on")
    under = next(r for r in sg.relations if r.predicate == "under")
    return {
        "list_rooms": {}, "labels": {}, "room_labels": {},
        "count_rooms": {"category": "bedroom"},
        "objects_in": {"room": room},
        "objects_on": {"target": on.object},
        "objects_on_label": {"targetLabel": labels[on.object], "room": room},
        "relation": {"predicate": "under", "targetLabel": labels[under.object], "room": room},
        "where": {"label": "sofa"},
        "rooms_with": {"label": "sofa"},
        "count_objects": {"label": "cup", "room": room},
        "exists": {"label": "bed", "room": room},
        "describe_room": {"room": room},
        "describe_relations": {"room": room},
        "adjacent": {"room": room},
        "navigation_edges": {},
    }.get(name, {})


def timed(fn, repeat: int) -> tuple[float, object]:
    """Median wall time in ms of ``repeat`` calls, and the last result (CPU median in ``timed.cpu_ms``)."""
    times, cpus = [], []
    out = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append((time.perf_counter() - t0) * 1000)
        cpus.append((time.process_time() - c0) * 1000)
    timed.cpu_ms = statistics.median(cpus)
    return statistics.median(times), out


timed.cpu_ms = 0.0


class Clock:
    """Wall and CPU seconds of a block: ``with Clock() as c: ...; c.wall, c.cpu``.

    The machine this runs on may be shared: CPU time (this process's threads)
    shows the work itself when wall time is inflated by other load.
    """

    def __enter__(self) -> Clock:
        self._t, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall = time.perf_counter() - self._t
        self.cpu = time.process_time() - self._c


def count_rows(result) -> int:
    return result if isinstance(result, bool) else len(result)


# --------------------------------------------------------------------------- endpoint clients (separate process)


def _client_process(host: str, port: int, paths: list[str], seconds: float, threads: int, out) -> None:
    latencies: list[float] = []
    errors: list[str] = []
    lock = threading.Lock()
    start = time.monotonic()
    stop_at = start + seconds

    def client(k: int) -> None:
        conn = http.client.HTTPConnection(host, port, timeout=30)
        mine: list[float] = []
        bad: list[str] = []
        i = k
        while time.monotonic() < stop_at:
            path = paths[i % len(paths)]
            i += threads
            t0 = time.perf_counter()
            try:
                conn.request("GET", path, headers={"Accept": "application/sparql-results+json"})
                response = conn.getresponse()
                body = response.read()
                if response.status != 200 or not body.startswith(b'{"head"'):
                    bad.append(f"HTTP {response.status}: {body[:100]!r}")
            except (OSError, http.client.HTTPException) as exc:
                bad.append(repr(exc))
                conn.close()
                conn = http.client.HTTPConnection(host, port, timeout=30)
            mine.append((time.perf_counter() - t0) * 1000)
        conn.close()
        with lock:
            latencies.extend(mine)
            errors.extend(bad)

    pool = [threading.Thread(target=client, args=(k,)) for k in range(threads)]
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    out.send({"latencies": latencies, "errors": errors[:20], "n_errors": len(errors),
              "elapsed": time.monotonic() - start, "cpu_s": time.process_time()})


def endpoint_throughput(server_url: str, paths: list[str], seconds: float, clients: int) -> dict:
    split = urllib.parse.urlsplit(server_url)
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_client_process, args=(split.hostname, split.port, paths, seconds, clients, child))
    proc.start()
    result = parent.recv()
    proc.join()
    lat = sorted(result["latencies"])
    n = len(lat)
    return {
        "requests": n,
        "qps": n / result["elapsed"],
        "p50_ms": lat[n // 2] if n else float("nan"),
        "p99_ms": lat[min(n - 1, int(n * 0.99))] if n else float("nan"),
        "errors": result["n_errors"],
        "client_cpu_us_per_request": result["cpu_s"] / n * 1e6 if n else float("nan"),
        "error_samples": result["errors"],
    }


def process_cpu(pid: int) -> float:
    """User + system CPU seconds of a live process (Linux /proc)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def simple_select_paths(tsm: TSM, count: int = 200, seed: int = 1, route: str = "/sparql") -> list[str]:
    """GET paths of simple SELECTs: 20 labelled objects of a random room."""
    from tsm_kg.io.rdf import iris

    rng = random.Random(seed)
    rooms = list(tsm.rooms)
    paths = []
    for _ in range(count):
        room = iris.node_iri(tsm.name, rooms[rng.randrange(len(rooms))]).value
        query = (f"SELECT ?o ?l WHERE {{ ?o <https://w3id.org/tsm-kg/ontology#locatedIn> <{room}> ; "
                 f"<https://w3id.org/tsm-kg/ontology#label> ?l }} LIMIT 20")
        paths.append(route + "?" + urllib.parse.urlencode({"query": query}))
    return paths


def oxigraph_baseline(store, tsm: TSM, seconds: float, clients: int) -> dict:
    """The same client load against Oxigraph's own HTTP server over a copy of ``store``."""
    import socket
    import subprocess
    import tempfile

    import pyoxigraph as ox

    exe = Path(sys.executable).with_name("oxigraph")
    with tempfile.TemporaryDirectory() as tmp:
        dump = Path(tmp) / "data.nq"
        store.dump(str(dump), format=ox.RdfFormat.N_QUADS)
        subprocess.run([str(exe), "load", "--location", f"{tmp}/db", "--file", str(dump)], check=True,
                       capture_output=True)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        proc = subprocess.Popen([str(exe), "serve-read-only", "--location", f"{tmp}/db", "--bind",
                                 f"127.0.0.1:{port}", "--union-default-graph"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for _ in range(400):
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                    break
                except OSError:
                    time.sleep(0.05)
            return endpoint_throughput(f"http://127.0.0.1:{port}", simple_select_paths(tsm, route="/query"),
                                       seconds, clients)
        finally:
            proc.terminate()
            proc.wait(10)


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rooms", type=int, default=1000)
    ap.add_argument("--objects-per-room", type=int, default=100)
    ap.add_argument("--relations-per-room", type=int, default=200)
    ap.add_argument("--subset", type=int, default=200, help="rdflib runs on 1/SUBSET of the rooms (default 200)")
    ap.add_argument("--repeat", type=int, default=15, help="runs per named query (median reported)")
    ap.add_argument("--seconds", type=float, default=20.0, help="endpoint load duration")
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--skip-rdflib", action="store_true")
    ap.add_argument("--oxigraph-baseline", action="store_true",
                    help="also load the same data into `oxigraph serve-read-only` and put it under the same load")
    args = ap.parse_args(argv)

    import pyoxigraph as ox

    from tsm_kg.kg import reason
    from tsm_kg.io.rdf.emit import emit
    from tsm_kg.server import make_server
    from tsm_kg.kg.store import TsmStore, query_names

    figures: dict[str, object] = {}
    verdicts: list[tuple[str, bool, str]] = []
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at start "
          "(wall times below include any other load; cpu times are this process's own)")

    t0 = time.perf_counter()
    tsm = make_tsm(args.rooms, args.objects_per_room, args.relations_per_room)
    n_obj = sum(len(r.scene_graph.objects) for r in tsm.rooms.values())
    n_rel = sum(len(r.scene_graph.relations) for r in tsm.rooms.values())
    print(f"map: {len(tsm.rooms)} rooms, {len(tsm.doors)} doors, {len(tsm.edges)} edges, {n_obj} objects, "
          f"{n_rel} relations (model built in {time.perf_counter() - t0:.1f} s)")

    # -- emission and load (the asserted graph), then reasoning into the inferred graph
    with Clock() as c_emit:
        quads = emit(tsm)
    n_asserted = len(quads)
    del quads
    # TsmStore.add emits again and loads: its time is emission + load, the figure the aim is about.
    kg = TsmStore()
    with Clock() as c_add:
        kg.add(tsm, reason=False)
    print(f"emission: {c_emit.wall:.2f} s (cpu {c_emit.cpu:.2f} s) for {n_asserted:,} asserted triples; "
          f"emission + load (TsmStore.add): {c_add.wall:.2f} s (cpu {c_add.cpu:.2f} s), so load about "
          f"{c_add.wall - c_emit.wall:.2f} s (aim: emission + load < 15 s)")
    verdicts.append(("emission + load < 15 s", c_add.wall < 15, f"{c_add.wall:.2f} s wall, {c_add.cpu:.2f} s cpu"))
    figures.update(emit_s=c_emit.wall, emit_cpu_s=c_emit.cpu, emit_load_s=c_add.wall, emit_load_cpu_s=c_add.cpu,
                   asserted_triples=n_asserted)

    with Clock() as c_reason:
        inference = reason.materialize(kg.store, tsm.name)
    n_inferred = len(inference.quads)
    print(f"reasoning: {c_reason.wall:.2f} s (cpu {c_reason.cpu:.2f} s), {n_inferred:,} inferred triples in "
          f"{inference.rounds} rounds; per rule: {json.dumps(inference.counts)}")
    figures.update(reason_s=c_reason.wall, reason_cpu_s=c_reason.cpu, inferred_triples=n_inferred,
                   store_triples=len(kg.store))

    # -- named queries on the full map (pyoxigraph)
    print(f"\nnamed queries on the full map ({len(kg.store):,} triples), median of {args.repeat} runs:")
    full_ms: dict[str, float] = {}
    full_cpu: dict[str, float] = {}
    for name in query_names():
        b = bindings_for(name, tsm)
        runner = (lambda n=name, b=b: kg.ask(n, **b)) if name == "exists" else (lambda n=name, b=b: kg.select(n, **b))
        runner()  # warm up
        ms, out = timed(runner, args.repeat)
        full_ms[name] = ms
        full_cpu[name] = timed.cpu_ms
        print(f"  {name:20s} {ms:9.2f} ms  (cpu {timed.cpu_ms:8.2f} ms, {count_rows(out)} rows)")
    slow = {n: ms for n, ms in full_ms.items() if ms >= 20}
    verdicts.append(("every named query < 20 ms median", not slow,
                     "all under" if not slow else "over: " + ", ".join(f"{n} {ms:.1f} ms" for n, ms in slow.items())))
    figures["named_query_ms"] = full_ms
    figures["named_query_cpu_ms"] = full_cpu

    # -- pyoxigraph vs rdflib on the same subset
    if not args.skip_rdflib:
        import rdflib
        from rdflib.plugins.sparql import prepareQuery

        sub_rooms = max(2, args.rooms // args.subset)
        sub = make_tsm(sub_rooms, args.objects_per_room, args.relations_per_room)
        sub_kg = TsmStore.of(sub)
        nquads = ox.serialize(sub_kg.quads(), format=ox.RdfFormat.N_QUADS)
        t0 = time.perf_counter()
        ds = rdflib.Dataset(default_union=True)
        ds.parse(data=nquads, format="nquads")
        t_rdflib_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        probe = ox.Store()
        probe.load(nquads, format=ox.RdfFormat.N_QUADS)
        t_ox_load = time.perf_counter() - t0
        print(f"\nsubset for rdflib: {sub_rooms} rooms, {sub_rooms * args.objects_per_room} objects, "
              f"{sub_rooms * args.relations_per_room} relations, {len(sub_kg):,} triples "
              f"(asserted + inferred); N-Quads load: rdflib {t_rdflib_load:.1f} s, pyoxigraph {t_ox_load:.2f} s "
              f"(x{t_rdflib_load / t_ox_load:.0f})")
        print(f"  {'query':20s} {'pyoxigraph':>11s} {'rdflib':>11s}  rdflib/pyoxigraph")
        ratios = {}
        rd_repeat = max(3, args.repeat // 3)
        for name in query_names():
            b = bindings_for(name, sub)
            text = sub_kg.query_text(name, **b)
            ox_ms, ox_out = timed(lambda t=text: list(sub_kg.store.query(t, use_default_graph_as_union=True))
                                  if name != "exists" else bool(sub_kg.store.query(t, use_default_graph_as_union=True)),
                                  args.repeat)
            prepared = prepareQuery(text)  # parse once: time evaluation only
            run_rdflib = (lambda p=prepared: list(ds.query(p))) if name != "exists" else \
                (lambda p=prepared: bool(ds.query(p).askAnswer))
            rd_ms, rd_out = timed(run_rdflib, 1)
            if rd_ms < 1000:
                rd_ms, rd_out = timed(run_rdflib, rd_repeat)
            same = count_rows(ox_out) == count_rows(rd_out)
            ratios[name] = rd_ms / ox_ms if ox_ms > 0 else float("nan")
            print(f"  {name:20s} {ox_ms:9.2f} ms {rd_ms:9.2f} ms  x{ratios[name]:8.1f}"
                  f"{'' if same else f'  (row counts differ: {count_rows(ox_out)} vs {count_rows(rd_out)})'}")
        figures["rdflib_subset"] = {"rooms": sub_rooms, "triples": len(sub_kg), "rdflib_load_s": t_rdflib_load,
                                    "pyoxigraph_load_s": t_ox_load, "ratios": ratios}
        del ds, sub_kg, probe

    # -- endpoint throughput
    server = make_server(kg, port=0, timeout_s=10.0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        paths = simple_select_paths(tsm)
        pids = server.pool.worker_pids
        c0, w0 = time.process_time(), sum(process_cpu(p) for p in pids)
        result = endpoint_throughput(server.url, paths, args.seconds, args.clients)
        c1, w1 = time.process_time(), sum(process_cpu(p) for p in pids)
    finally:
        server.shutdown()
        server.server_close()
    n_req = max(1, result["requests"])
    result["server_cpu_us_per_request"] = (c1 - c0) / n_req * 1e6
    result["worker_cpu_us_per_request"] = (w1 - w0) / n_req * 1e6
    print(f"\nendpoint: {args.clients} clients x {args.seconds:g} s of simple SELECTs (20 objects of a random room), "
          f"{server.pool.respawned} worker respawns")
    print(f"  {result['requests']} requests, {result['qps']:.0f} queries/s, p50 {result['p50_ms']:.2f} ms, "
          f"p99 {result['p99_ms']:.2f} ms, {result['errors']} errors")
    print(f"  CPU per request: HTTP server {result['server_cpu_us_per_request']:.0f} us, query workers "
          f"{result['worker_cpu_us_per_request']:.0f} us, clients {result['client_cpu_us_per_request']:.0f} us "
          f"(machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f})")
    for sample in result["error_samples"][:5]:
        print("  error:", sample)
    verdicts.append(("endpoint >= 500 q/s, zero errors", result["qps"] >= 500 and result["errors"] == 0,
                     f"{result['qps']:.0f} q/s, {result['errors']} errors"))
    figures["endpoint"] = {k: v for k, v in result.items() if k != "error_samples"}

    if args.oxigraph_baseline:
        base = oxigraph_baseline(kg.store, tsm, args.seconds, args.clients)
        print(f"  baseline, Oxigraph's own server (oxigraph serve-read-only, Rust) on the same data and load: "
              f"{base['qps']:.0f} queries/s, p50 {base['p50_ms']:.2f} ms, p99 {base['p99_ms']:.2f} ms, "
              f"{base['errors']} errors; ours/Oxigraph = {result['qps'] / base['qps']:.2f}")
        figures["oxigraph_endpoint"] = {k: v for k, v in base.items() if k != "error_samples"}

    print("\naims:")
    for what, ok, detail in verdicts:
        print(f"  [{'met' if ok else 'MISSED'}] {what}: {detail}")
    print("\nJSON " + json.dumps(figures, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
