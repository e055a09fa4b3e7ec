"""What ``tsm-kg reason`` reports: rule counts of one materialisation, and HermiT's verdict if asked."""

from __future__ import annotations

from typing import Any

from tsm_kg.kg.reason import infer
from tsm_kg.model import TSM

__all__ = ["run", "format_report"]


def run(tsm: TSM, *, check_with_hermit: bool = False) -> dict[str, Any]:
    """Materialise the rules for ``tsm``; a report for ``tsm-kg reason``.

    The report holds the map name, asserted and inferred triple counts, new
    triples per rule, rounds and seconds; with ``check_with_hermit`` also
    HermiT's consistency verdict and the classes it infers for rooms.
    """
    from tsm_kg.io.rdf.emit import triples as emit_triples
    asserted = sum(1 for _ in emit_triples(tsm))
    inference = infer(tsm)
    out: dict[str, Any] = {
        "map": tsm.name,
        "asserted": asserted,
        "inferred": inference.total,
        "rules": inference.counts,
        "rounds": inference.rounds,
        "seconds": round(inference.seconds, 4),
    }
    if check_with_hermit:
        from tsm_kg.kg.hermit import check

        report = check(tsm)
        from tsm_kg.io.rdf import iris
        from tsm_kg.io.rdf.vocab import NS

        rooms = {}
        for room_id in tsm.rooms:
            iri = iris.node_iri(tsm.name, room_id).value
            rooms[room_id] = [c[len(NS):] for c in report.inferred_classes.get(iri, []) if c.startswith(NS)]
        out["check"] = {
            "consistent": report.consistent,
            "message": report.message,
            "unsatisfiable": report.unsatisfiable,
            "room_classes": rooms,
            "seconds": round(report.seconds, 2),
        }
    return out


def format_report(report: dict[str, Any]) -> str:
    """The text ``tsm-kg reason`` prints for a :func:`run` report."""
    lines = [
        f"map {report['map']}: {report['asserted']} asserted triples, {report['inferred']} inferred "
        f"in {report['rounds']} rounds ({report['seconds'] * 1000:.1f} ms)"
    ]
    width = max((len(n) for n in report["rules"]), default=0)
    lines += [f"  {name:<{width}}  {count}" for name, count in report["rules"].items()]
    chk = report.get("check")
    if chk is not None:
        verdict = "consistent" if chk["consistent"] else f"INCONSISTENT: {chk['message']}"
        lines.append(f"HermiT: {verdict} ({chk['seconds']:.1f} s)")
        for room, classes in chk["room_classes"].items():
            lines.append(f"  {room}: {', '.join(classes)}")
    return "\n".join(lines)
