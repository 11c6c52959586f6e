"""Benchmark: sweep throughput with 1 and 2 local worker processes, in one run, side by side.

Run with ``python -m analysis.benchmarks.sweep [--cells N] [--rounds R] [--learner NAME] [--repeats K]``.
Both run the same sweep (one learner, seeds 0..N-1, R rounds per cell) through
:func:`analysis.sweep.run_sweep`, each into a fresh out directory: with 1 worker the cells run one after
another in this process (what ``--workers 1`` does, and the stricter baseline: no inter-process traffic), with
2 on the loky process pool. Before each timed sweep the pool is started and warmed by a sweep of one-round
cells, so the timed throughput [cells/s] is the steady state of a long sweep; the start-up time is printed
beside it. The pool sizes
alternate for `repeats` rounds and the best of each is kept. The two result tables must be equal apart from
wall and CPU times, which the benchmark checks. The goal is a ratio of at least 1.8 on a 2-core machine. Other
work on the machine takes cores from the pool, so the load average is printed, and for each pool size the
cores it obtained: the cells' summed CPU time over the sweep's wall time (at most 1 and 2 on an idle machine).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from analysis.sweep import TABLE, TIMES, make_spec, read_table, run_sweep

RATIO_GOAL = 1.8
"""Throughput of 2 worker processes over 1 on a 2-core machine (issue 13, acceptance 6)."""


def _timed_sweep(workers: int, cells: int, rounds: int, learner: str, root: Path) -> tuple[float, float, Path]:
    """(pool start-up [s], sweep wall time [s], out dir) of one sweep on `workers` processes."""
    warm = make_spec([learner], f"100-{100 + workers - 1}", base={"rounds": 1, "trace_steps": 0})
    t0 = time.perf_counter()
    run_sweep(warm, root / f"warm{workers}", workers=workers, progress=False, figure=False)
    startup = time.perf_counter() - t0
    spec = make_spec([learner], f"0-{cells - 1}", base={"rounds": rounds, "checkpoint_every": 0})
    out = root / f"sweep{workers}"
    t0 = time.perf_counter()
    report = run_sweep(spec, out, workers=workers, progress=False, figure=False)
    wall = time.perf_counter() - t0
    if len(report.ran) != cells:
        raise RuntimeError(f"the sweep ran {len(report.ran)} of {cells} cells")
    return startup, wall, out


def run(cells: int = 8, rounds: int = 200, learner: str = "sqkf", repeats: int = 2) -> dict[str, Any]:
    """Time the same sweep on 1 and 2 worker processes; best of `repeats` alternating runs each."""
    load_before = os.getloadavg()
    best: dict[int, tuple[float, float, float]] = {}
    tables: dict[int, list[dict[str, str]]] = {}
    for _ in range(repeats):
        for workers in (1, 2):
            with tempfile.TemporaryDirectory(prefix="sqkf-sweep-bench-") as tmp:
                startup, wall, out = _timed_sweep(workers, cells, rounds, learner, Path(tmp))
                rows = read_table(out / TABLE)
                tables[workers] = [{k: v for k, v in r.items() if k not in TIMES} for r in rows]
                cpu = sum(float(r["cpu_time_s"]) for r in rows)
            if workers not in best or wall < best[workers][1]:
                best[workers] = (startup, wall, cpu)
    if tables[1] != tables[2]:
        raise RuntimeError("the 1- and 2-worker sweeps gave different results")
    rate = {w: cells / best[w][1] for w in best}
    return {"cells": cells, "rounds": rounds, "learner": learner, "repeats": repeats,
            "startup_s": {w: best[w][0] for w in best}, "wall_s": {w: best[w][1] for w in best},
            "cells_per_s": rate, "ratio": rate[2] / rate[1], "cpu_count": os.cpu_count(),
            "cores_used": {w: best[w][2] / best[w][1] for w in best},
            "cpu_s_per_cell": {w: best[w][2] / cells for w in best},
            "load_before": load_before, "load_after": os.getloadavg()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.benchmarks.sweep", description=__doc__.split("\n")[0])
    parser.add_argument("--cells", type=int, default=8, help="cells per sweep (default: 8)")
    parser.add_argument("--rounds", type=int, default=200, help="rounds per cell (default: 200)")
    parser.add_argument("--learner", default="sqkf", help="learner of every cell (default: sqkf)")
    parser.add_argument("--repeats", type=int, default=2, help="alternating repeats, best kept (default: 2)")
    args = parser.parse_args(argv)
    if args.cells < 2 or args.rounds < 1 or args.repeats < 1:
        print(f"{parser.prog}: error: --cells must be >= 2, --rounds and --repeats >= 1", file=sys.stderr)
        return 2
    r = run(args.cells, args.rounds, args.learner, args.repeats)
    print(f"sweep throughput: {r['cells']} cells of {r['learner']} x {r['rounds']} rounds, "
          f"{r['cpu_count']} CPUs, best of {r['repeats']}")
    print(f"  load average before {r['load_before'][0]:.2f}, after {r['load_after'][0]:.2f} (1 min)")
    for w in (1, 2):
        where = "processes (loky pool)" if w > 1 else "process (this one)   "
        print(f"  {w} worker {where}: {r['cells_per_s'][w]:6.3f} cells/s "
              f"({r['wall_s'][w]:5.1f} s; {r['cpu_s_per_cell'][w]:.2f} CPU s per cell; cores obtained "
              f"{r['cores_used'][w]:.2f}; pool start-up {r['startup_s'][w]:3.1f} s, not counted)")
    verdict = "met" if r["ratio"] >= RATIO_GOAL else "MISSED"
    print(f"  ratio 2/1: x{r['ratio']:.2f} (goal >= {RATIO_GOAL}: {verdict}); results identical: yes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
