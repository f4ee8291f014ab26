"""Two source trees fly the same landings bit for bit: dump every row under one tree, compare.

    PYTHONPATH=OLD python scripts/same_landings.py dump old.npz --config C --algorithms A,B --seeds 2
    PYTHONPATH=NEW python scripts/same_landings.py dump new.npz ...   (the same options)
    python scripts/same_landings.py compare old.npz new.npz

``dump`` flies each (algorithm, seed) with the backend given and stores every row's values
(the timing columns ``*_ms`` left out) as float64; ``compare`` prints, per landing, whether
every value is identical, and the first differing column otherwise (exit status 1 then).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def dump(args) -> None:
    from dmpc_codegen.config import load_config
    from dmpc_codegen.sim.simulator import simulate

    config, out = load_config(args.config), {}
    for algorithm in args.algorithms.split(","):
        for seed in range(args.seeds):
            run = simulate(config.with_overrides({"seed": seed}), algorithm, args.backend,
                           args.solver_dir)
            keys = sorted({k for r in run.rows for k in r if not k.endswith("_ms")})
            out[f"{algorithm}/{seed}/keys"] = np.array(keys)
            out[f"{algorithm}/{seed}/values"] = np.array(
                [[float(np.nan if r.get(k) is None else r.get(k, np.nan)) for k in keys]
                 for r in run.rows])
            print(f"{algorithm} seed {seed}: {len(run.rows)} rows, landed {run.summary.landed}")
    np.savez(args.out, **out)


def compare(args) -> int:
    a, b = np.load(args.a), np.load(args.b)
    bad = 0
    for name in sorted(k for k in a.files if k.endswith("/values")):
        keys = a[name.replace("values", "keys")]
        same = (np.array_equal(keys, b[name.replace("values", "keys")])
                and a[name].shape == b[name].shape
                and np.array_equal(a[name], b[name], equal_nan=True))
        first = ""
        if not same and a[name].shape == b[name].shape:
            column = np.flatnonzero(~np.all((a[name] == b[name])
                                            | (np.isnan(a[name]) & np.isnan(b[name])), axis=0))
            first = f" (first differing column {keys[column[0]]})" if column.size else ""
        print(f"{name.rsplit('/', 1)[0]}: {'identical' if same else 'DIFFERENT' + first} "
              f"({a[name].shape[0]} rows × {a[name].shape[1]} values)")
        bad += not same
    return int(bad > 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("dump")
    d.add_argument("out")
    d.add_argument("--config", default="configs/scenarios/nominal.yaml")
    d.add_argument("--algorithms", default="centralized,distributed,cascade")
    d.add_argument("--backend", default="python")
    d.add_argument("--solver-dir", default=None)
    d.add_argument("--seeds", type=int, default=1)
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    args = parser.parse_args()
    if args.command == "dump":
        dump(args)
    else:
        sys.exit(compare(args))


if __name__ == "__main__":
    main()
