"""``tsm-kg sgg``: train, evaluate and run the Factorizable Network scene-graph model (docs/sgg.md).

::

    tsm-kg sgg synth OUT [--images N] [--seed S]
    tsm-kg sgg train DATA --out CKPT [--steps N] [--resume] [--size tiny|full] [--quiet]
    tsm-kg sgg evaluate CKPT DATA [--protocol predcls|sgcls|sgdet] [--baseline TRAIN_DATA] [--quiet]
    tsm-kg sgg predict CKPT IMAGE [--json]

DATA is a Visual Genome folder (``image_data.json``, ``objects.json``,
``relationships.json``, images); ``synth`` writes a small generated one.

Examples
--------
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers()
>>> register(sub)
>>> a = p.parse_args(["sgg", "evaluate", "ck.pt", "vg", "--protocol", "sgcls"])
>>> a.protocol, a.checkpoint.name
('sgcls', 'ck.pt')
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tsm_kg.cli.args import number

_positive = number(int, minimum=1)
_seed = number(int, minimum=0)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sgg", help="scene-graph generation: train, evaluate, predict (Factorizable Network)",
                       description="Factorizable Network (paper III-B) on Visual Genome-format data.")  # fmt: skip
    s = p.add_subparsers(dest="sgg_command", metavar="SGG_COMMAND")
    s.required = True

    g = s.add_parser("synth", help="write a generated VG-format data set (shapes on/under/near shapes)")
    g.add_argument("out", type=Path, metavar="OUT")
    g.add_argument("--images", type=_positive, default=200, metavar="N", help="number of images (default 200)")
    g.add_argument("--seed", type=_seed, default=0)
    g.set_defaults(func=_synth)

    t = s.add_parser("train", help="train (or --resume) a model; writes a checkpoint")
    t.add_argument("data", type=Path, metavar="DATA", help="Visual Genome folder")
    t.add_argument("--out", type=Path, required=True, metavar="CKPT", help="checkpoint file")
    t.add_argument("--steps", type=_positive, default=300, metavar="N", help="total steps (default 300)")
    t.add_argument("--resume", action="store_true", help="continue from CKPT (weights, optimizer, step)")
    t.add_argument("--size", choices=("tiny", "full"), default="tiny", help="model size for a new model (default tiny)")
    t.add_argument("--batch", type=_positive, default=4, metavar="B", help="images per step (default 4)")
    t.add_argument("--lr", type=number(float, minimum=0.0, strict=True), default=2e-3,
                   help="Adam learning rate (default 0.002)")
    t.add_argument("--seed", type=_seed, default=0)
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_train)

    e = s.add_parser("evaluate", help="Recall@50/100 with and without graph constraint, mean recall")
    e.add_argument("checkpoint", type=Path, metavar="CKPT")
    e.add_argument("data", type=Path, metavar="DATA", help="Visual Genome folder to evaluate on")
    e.add_argument("--protocol", choices=("predcls", "sgcls", "sgdet"), default="predcls")
    e.add_argument("--baseline", type=Path, default=None, metavar="TRAIN_DATA",
                   help="also the frequency baseline fitted on this (training) folder, PredCls")
    e.add_argument("--json", action="store_true", help="print the figures as JSON")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    e.set_defaults(func=_evaluate)

    r = s.add_parser("predict", help="scene graph of one image (SGDet)")
    r.add_argument("checkpoint", type=Path, metavar="CKPT")
    r.add_argument("image", type=Path, metavar="IMAGE")
    r.add_argument("--json", action="store_true", help="print JSON")
    r.set_defaults(func=_predict)


def _synth(args: argparse.Namespace) -> int:
    from tsm_kg.sgg.data import make_synthetic_vg

    print(make_synthetic_vg(args.out, args.images, seed=args.seed))
    return 0


def _train(args: argparse.Namespace) -> int:
    from tsm_kg.sgg.train import train_folder

    result = train_folder(args.data, args.out, args.steps, resume=args.resume, size=args.size, batch=args.batch,
                          lr=args.lr, seed=args.seed, progress=not args.quiet)  # fmt: skip
    print(f"{args.out}: step {result['step']}, loss {result['loss']:.4f} (mean of the last 20 steps), "
          f"{result['images']} images")  # fmt: skip
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from tsm_kg.sgg.train import evaluate_checkpoint

    result = evaluate_checkpoint(args.checkpoint, args.data, args.protocol, ks=(20, 50, 100),
                                 baseline=args.baseline, progress=not args.quiet)  # fmt: skip
    if args.json:
        print(json.dumps({who: {k: {"value": r.value, "protocol": r.protocol, "k": r.k, "graph_constraint": r.constraint,
                                    "kind": r.kind, "images": r.images} for k, r in figs.items()}
                          for who, figs in result.items()}, indent=1))  # fmt: skip
        return 0
    for who, figs in result.items():
        for r in figs.values():
            print(f"{who}: {r}")
    return 0


def _predict(args: argparse.Namespace) -> int:
    from tsm_kg.sgg.predict import predict_file

    result = predict_file(args.checkpoint, args.image)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    for o in result["objects"]:
        print(f"object {o['id']}: {o['label']} {o['score']:.3f} box {o['box']}")
    for r in result["relations"]:
        s, o = result["objects"][r["subject"]], result["objects"][r["object"]]
        print(f"{s['label']}#{r['subject']} {r['predicate']} {o['label']}#{r['object']} {r['score']:.3f}")
    return 0
