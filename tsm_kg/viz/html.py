"""``OUT/index.html``: one self-contained page to browse a built TSM (docs/pictures.md).

The page needs no network and no other file: its CSS and JavaScript are
inline, the TSM is embedded as JSON (rooms, doors, objects, relations, and
the routes between every two rooms, computed here in Python), and the
pictures of the build folder (``map.png``, ``scene_graphs/<room>.png``)
and object thumbnails (``thumbnails/<object id>.png`` or ``.jpg``, when the
build kept them) are embedded as ``data:`` URIs. Where the build kept no
thumbnail the object's row says "no crop".

What it shows: a list of rooms (label, id, and the confidence of an
automatic label); a table of how many of each room's frames ABIR, KGE and
SDR kept (from the build's ``report.json``); for the chosen room the same
counts and any ABIR warning, its scene-graph picture, its objects
(thumbnail, label, id, position, top labels) and relations; a route finder
between any two rooms (the route text, nodes and distance); the map; and a
question box. Questions go to ``ask?q=`` on the server the page came from,
so they work when ``tsm-kg serve OUT`` serves the page (at ``/`` and
``/index.html``); the route finder's "from" room is sent as ``here=``, so
"how do I get to the kitchen" starts there. Opened as a file, the box says
that questions need the server.

A map that lives (FORMATS.md 10, ``tsm-kg update``) also shows, per object,
its status (present, moved, absent) and its history (each sighting's time,
room and place), and a section of what the latest recording changed: moved
(from where to where), new and gone, as the map picture marks them.

The URL fragment picks what is shown first, and ``q`` asks a question at
once: ``index.html#room=room_8&from=room_3&to=room_8&q=where+is+the+bed``.
"""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import Any

from tsm_kg.errors import TsmError
from tsm_kg.io.atomic import atomic_write
from tsm_kg.model import TSM

__all__ = ["page_data", "render_html", "write_html"]

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def _data_uri(path: Path) -> str | None:
    if not path.is_file():
        return None
    return f"data:{_MIME[path.suffix.lower()]};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _thumbnail(folder: Path, object_id: str) -> str | None:
    for ext in (".png", ".jpg", ".jpeg"):
        uri = _data_uri(folder / f"{object_id}{ext}")
        if uri is not None:
            return uri
    return None


def all_routes(tsm: TSM) -> dict[str, dict[str, Any]]:
    """``source room -> target room -> {"nodes", "distance", "text"}`` (or ``{"error"}``) for every two rooms."""
    from tsm_kg.topology.routes import route

    out: dict[str, dict[str, Any]] = {}
    for s in tsm.rooms:
        row: dict[str, Any] = {}
        for t in tsm.rooms:
            if s == t:
                continue
            try:
                r = route(tsm, s, t)
                row[t] = {"nodes": list(r.nodes), "distance": round(r.distance, 3), "text": r.text}
            except TsmError as exc:
                row[t] = {"error": str(exc)}
        out[s] = row
    return out


#: The per-room counters of ``report.json`` the page shows (what each stage kept of a room's frames).
FRAME_COUNTS = ("frames", "blurry", "abir_kept", "kge_kept", "sdr_kept", "objects")


def page_data(tsm: TSM, out_dir: str | os.PathLike[str] | None = None,
              report: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """The JSON the page embeds: the TSM, all routes, the pictures found in ``out_dir`` and the build's counters.

    With the build's ``report`` (``report.json``), each room also carries how
    many of its frames ABIR, KGE and SDR kept, and any warning.
    """
    out = Path(out_dir) if out_dir is not None else None
    per_room = (report or {}).get("rooms", {})
    thumbs = out / "thumbnails" if out is not None else None
    rooms = []
    for room in tsm.rooms.values():
        rooms.append({
            "id": room.id,
            "label": room.label,
            "confidence": room.label_confidence,
            "frame": room.frame,
            "position": list(room.position),
            "doors": [d.id for d in tsm.topo.doors_of(room.id)],
            "picture": _data_uri(out / "scene_graphs" / f"{room.id}.png") if out is not None else None,
            "objects": [
                {"id": o.id, "label": o.label, "position": [round(v, 3) for v in o.position],
                 "labels": [[lbl, round(s, 3)] for lbl, s in o.labels], "points": o.points,
                 "thumbnail": _thumbnail(thumbs, o.id) if thumbs is not None else None,
                 "status": o.status.value if o.timed else None, "first_seen": o.first_seen, "last_seen": o.last_seen,
                 "history": [{"time": h.time, "room": h.room, "position": [round(v, 3) for v in h.position]}
                             for h in o.sightings]}
                for o in room.scene_graph.objects
            ],
            "relations": [
                {"subject": r.subject, "predicate": r.predicate, "object": r.object, "score": round(r.score, 3)}
                for r in room.scene_graph.relations
            ],
            "counts": ({k: per_room[room.id].get(k) for k in FRAME_COUNTS} if room.id in per_room else None),
            "warning": per_room.get(room.id, {}).get("abir_warning"),
        })
    doors = [{"id": d.id, "rooms": list(d.rooms), "position": list(d.position)} for d in tsm.doors.values()]
    from tsm_kg.changes import latest_changes

    times = [o.last_seen for r in tsm.rooms.values() for o in r.scene_graph.objects if o.last_seen is not None]
    return {
        "name": tsm.name,
        "rooms": rooms,
        "doors": doors,
        "edges": len(tsm.edges),
        "routes": all_routes(tsm),
        "map": _data_uri(out / "map.png") if out is not None else None,
        "latest": max(times) if times else None,
        "changes": latest_changes(tsm).to_json(),
    }


_CSS = """
body{font-family:system-ui,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#234;color:#fff;padding:.6em 1em}header h1{margin:0;font-size:1.4em}
#wrap{display:flex;gap:1em;padding:1em}nav{min-width:14em}
nav button{display:block;width:100%;text-align:left;margin:.15em 0;padding:.35em .5em;border:1px solid #ccc;
background:#fff;border-radius:4px;cursor:pointer}nav button.on{background:#dbe8ff;border-color:#69c}
main{flex:1;min-width:0}section{background:#fff;border:1px solid #ddd;border-radius:6px;padding:.8em 1em;margin-bottom:1em}
h2{margin:.1em 0 .4em;font-size:1.15em}table{border-collapse:collapse;font-size:.9em}
td,th{border-bottom:1px solid #eee;padding:.2em .5em;text-align:left;vertical-align:middle}
img.sg{max-width:min(100%,760px);border:1px solid #eee}img.map{max-width:100%;border:1px solid #eee}img.th{width:48px;height:48px;object-fit:contain}
.muted{color:#888;font-size:.85em}.moved{color:#8b008b;font-weight:600}.absent{color:#c00;font-weight:600}
.new{color:#228b22;font-weight:600}.route{font-weight:600}code{background:#f3f3f3;padding:0 .2em}
"""

_JS = r"""
const D = JSON.parse(document.getElementById('tsm-data').textContent);
const $ = (id) => document.getElementById(id);
const el = (tag, text, cls) => { const e = document.createElement(tag); if (text !== undefined) e.textContent = text; if (cls) e.className = cls; return e; };
const byId = Object.fromEntries(D.rooms.map(r => [r.id, r]));
const name = (r) => r.label + ' (' + r.id + ')';
const when = (t) => t === null || t === undefined ? 'unknown time' : new Date(t * 1000).toISOString().slice(0, 16).replace('T', ' ') + ' UTC';
const roomName = (id) => byId[id] ? byId[id].label : id;
const timed = D.latest !== null;
const newIds = new Set(D.changes.added.map(c => c.object));
function showChanges() {
  const c = D.changes, ul = $('changes');
  if (!timed) { $('changes-section').style.display = 'none'; return; }
  $('changes-when').textContent = 'found by the latest recording of each room (latest: ' + when(D.latest) + '); the map picture marks them';
  for (const m of c.moved) {
    const d = Math.hypot(m.to[0] - m.from[0], m.to[1] - m.from[1]);
    const way = m.from_room === m.to_room ? 'within ' + roomName(m.to_room) : 'from ' + roomName(m.from_room) + ' to ' + roomName(m.to_room);
    ul.appendChild(el('li', 'moved: ' + m.label + ' (' + m.object + ') ' + way + ', ' + d.toFixed(2) + ' m', 'moved'));
  }
  for (const a of c.added) ul.appendChild(el('li', 'new: ' + a.label + ' (' + a.object + ') in ' + roomName(a.room), 'new'));
  for (const r of c.removed) ul.appendChild(el('li', 'gone: ' + r.label + ' (' + r.object + ') from ' + roomName(r.room), 'absent'));
  if (!ul.children.length) ul.appendChild(el('li', 'no changes', 'muted'));
}
function showRoom(id) {
  const r = byId[id]; if (!r) return;
  document.querySelectorAll('nav button').forEach(b => b.classList.toggle('on', b.dataset.room === id));
  $('room-title').textContent = name(r);
  const conf = r.confidence === null ? 'label given by a person' : 'automatic label, confidence ' + r.confidence.toFixed(2);
  $('room-meta').textContent = conf + '; ' + r.objects.length + ' objects, ' + r.relations.length + ' relations; doors: '
    + (r.doors.join(', ') || 'none') + (r.frame === 'sequence' ? '; object positions in the room\'s own sequence frame' : '');
  const c = r.counts;
  $('room-frames').textContent = c ? 'frames ' + c.frames + ': ABIR kept ' + c.abir_kept + ' (' + c.blurry + ' blurry), KGE kept '
    + c.kge_kept + ' for detection, SDR kept ' + c.sdr_kept + ' detections; ' + c.objects + ' objects'
    + (r.warning ? '. Warning: ' + r.warning : '') : 'no perception counters in this build';
  const pic = $('room-picture'); pic.innerHTML = '';
  if (r.picture) { const i = el('img'); i.src = r.picture; i.className = 'sg'; i.alt = 'scene graph of ' + r.label; pic.appendChild(i); }
  else pic.appendChild(el('p', 'no scene-graph picture in this build', 'muted'));
  const tb = $('objects'); tb.innerHTML = '';
  for (const o of r.objects) {
    const tr = el('tr'); const td = el('td');
    if (o.thumbnail) { const i = el('img'); i.src = o.thumbnail; i.className = 'th'; i.alt = o.label; td.appendChild(i); }
    else td.appendChild(el('span', 'no crop', 'muted'));
    tr.appendChild(td); tr.appendChild(el('td', o.label)); tr.appendChild(el('td', o.id));
    tr.appendChild(el('td', o.position.map(v => v.toFixed(2)).join(', ')));
    tr.appendChild(el('td', o.labels.map(l => l[0] + ' ' + l[1].toFixed(2)).join(', ')));
    if (timed) {
      const fresh = newIds.has(o.id);
      tr.appendChild(el('td', o.status ? o.status + (fresh ? ' (new)' : '') : 'no history', o.status === 'present' ? (fresh ? 'new' : '') : (o.status || 'muted')));
      tr.appendChild(el('td', o.history.map(h => when(h.time) + ' ' + roomName(h.room) + ' (' + h.position.slice(0, 2).map(v => v.toFixed(2)).join(', ') + ')').join('; ')));
    }
    tb.appendChild(tr);
  }
  if (!r.objects.length) { const tr = el('tr'); tr.appendChild(el('td', 'no objects', 'muted')); tb.appendChild(tr); }
  const rl = $('relations'); rl.innerHTML = '';
  for (const x of r.relations) rl.appendChild(el('li', x.subject + ' ' + x.predicate + ' ' + x.object + ' (' + x.score.toFixed(2) + ')'));
  if (!r.relations.length) rl.appendChild(el('li', 'no relations', 'muted'));
}
function showRoute() {
  const s = $('from').value, t = $('to').value;
  if (s === t) { $('route-text').textContent = 'already at ' + byId[s].label; $('route-nodes').textContent = ''; return; }
  const r = (D.routes[s] || {})[t];
  if (!r || r.error) { $('route-text').textContent = r ? r.error : 'no route'; $('route-nodes').textContent = ''; return; }
  $('route-text').textContent = r.text;
  $('route-nodes').textContent = r.nodes.join(' \u2192 ') + ' (' + r.distance.toFixed(2) + ' m)';
}
async function ask(ev) {
  ev.preventDefault();
  const q = $('q').value.trim(); if (!q) return;
  const out = $('answer');
  if (location.protocol === 'file:') { out.textContent = 'Questions need the page served by tsm-kg serve OUT (then open http://127.0.0.1:7878/).'; return; }
  out.textContent = 'asking\u2026';
  try {
    // The route finder's "from" room is where the asker stands.
    const res = await fetch('ask?q=' + encodeURIComponent(q) + '&here=' + encodeURIComponent($('from').value));
    const body = await res.text();
    if (!res.ok) { out.textContent = 'error ' + res.status + ': ' + body; return; }
    const a = JSON.parse(body);
    out.textContent = a.answer + '\n(intent: ' + a.intent + ')';
  } catch (e) { out.textContent = 'cannot reach the server: ' + e; }
}
function init() {
  $('title').textContent = D.name;
  const objs = D.rooms.reduce((n, r) => n + r.objects.length, 0);
  $('summary').textContent = D.rooms.length + ' rooms, ' + D.doors.length + ' doors, ' + D.edges + ' edges, ' + objs + ' objects';
  const ct = $('counts');
  for (const r of D.rooms) {
    if (!r.counts) continue;
    const tr = el('tr'); tr.appendChild(el('td', name(r)));
    for (const k of ['frames', 'abir_kept', 'kge_kept', 'sdr_kept', 'objects']) tr.appendChild(el('td', String(r.counts[k])));
    ct.appendChild(tr);
  }
  if (!ct.children.length) $('frames-section').style.display = 'none';
  const nav = $('rooms');
  for (const r of D.rooms) {
    const b = el('button', name(r)); b.dataset.room = r.id;
    if (r.confidence !== null) b.appendChild(el('span', ' ' + r.confidence.toFixed(2), 'muted'));
    b.onclick = () => showRoom(r.id); nav.appendChild(b);
  }
  for (const sel of [$('from'), $('to')]) for (const r of D.rooms) { const o = el('option', name(r)); o.value = r.id; sel.appendChild(o); }
  const h = new URLSearchParams(location.hash.slice(1));
  const first = D.rooms.length ? D.rooms[0].id : null, last = D.rooms.length ? D.rooms[D.rooms.length - 1].id : null;
  if (first) {
    showRoom(byId[h.get('room')] ? h.get('room') : first);
    $('from').value = byId[h.get('from')] ? h.get('from') : first;
    $('to').value = byId[h.get('to')] ? h.get('to') : last;
    showRoute();
  }
  $('from').onchange = $('to').onchange = showRoute;
  showChanges();
  if (timed) for (const k of ['status', 'history']) { const th = el('th', k); $('objects-head').appendChild(th); }
  $('ask').onsubmit = ask;
  if (h.get('q')) { $('q').value = h.get('q'); $('ask').requestSubmit(); }
  const m = $('map');
  if (D.map) { const i = el('img'); i.src = D.map; i.className = 'map'; i.alt = 'map'; m.appendChild(i); }
  else m.appendChild(el('p', 'no map picture in this build', 'muted'));
}
init();
"""

_BODY = """<header><h1 id="title">{title}</h1><div id="summary"></div></header>
<div id="wrap"><nav id="rooms"><h2>Rooms</h2></nav><main>
<section><h2>Route</h2>from <select id="from"></select> to <select id="to"></select>
<p id="route-text" class="route"></p><p id="route-nodes" class="muted"></p></section>
<section><h2>Ask</h2><form id="ask"><input id="q" size="50" placeholder="how do I get to the kitchen?">
<button>ask</button></form><pre id="answer" class="muted">Questions are answered by tsm-kg serve.</pre></section>
<section id="changes-section"><h2>Changes</h2><div id="changes-when" class="muted"></div><ul id="changes"></ul></section>
<section><h2 id="room-title"></h2><div id="room-meta" class="muted"></div><div id="room-frames" class="muted"></div>
<div id="room-picture"></div>
<h3>Objects</h3><table><thead><tr id="objects-head"><th>crop</th><th>label</th><th>id</th><th>position (m)</th><th>top labels</th></tr></thead>
<tbody id="objects"></tbody></table><h3>Relations</h3><ul id="relations"></ul></section>
<section id="frames-section"><h2>Frames kept per room</h2><table><thead><tr><th>room</th><th>frames</th>
<th>ABIR kept</th><th>KGE kept</th><th>SDR kept (detections)</th><th>objects</th></tr></thead><tbody id="counts"></tbody></table></section>
<section><h2>Map</h2><div id="map"></div></section>
</main></div>"""


def render_html(data: dict[str, Any]) -> str:
    """The page for :func:`page_data`'s ``data``: one HTML document, nothing outside it."""
    # "</" inside the JSON would end the script element early.
    blob = json.dumps(data, ensure_ascii=False, allow_nan=False).replace("</", "<\\/")
    title = html.escape(str(data.get("name", "tsm")))
    return (
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{title}: TSM</title>"
        f"<style>{_CSS}</style></head><body>\n{_BODY.format(title=title)}\n"
        f"<script id=\"tsm-data\" type=\"application/json\">{blob}</script>\n<script>{_JS}</script>\n</body></html>\n"
    )


def write_html(tsm: TSM, out_dir: str | os.PathLike[str], report: dict[str, Any] | None = None) -> Path:
    """Write ``out_dir/index.html`` for ``tsm`` (atomically), embedding the pictures already in ``out_dir``.

    Call it after :func:`tsm_kg.viz.pictures.write_pictures` so the page
    carries them; ``report`` (the build's ``report.json``) adds the per-room
    frame counts. Returns the page's path.
    """
    out = Path(out_dir)
    path = out / "index.html"
    atomic_write(path, render_html(page_data(tsm, out, report)).encode("utf-8"))
    return path
