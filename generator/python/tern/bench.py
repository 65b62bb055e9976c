"""Lookups per second from Python: vectorised (one call over an array) and one at a time.

    python3 -m tern.bench [ARTIFACT | --preset NAME [--coarsen K]] [--n N] [--formats packed2,base3,blocks]

Solves the preset first when no artifact is given (default: acrobot-small coarsened x3,
seconds). States: angles uniform over a full turn, velocities over the grid's range
(fixed seed), as `tern bench`'s lookup pool. Single-threaded: the vectorised loop is
one C++ loop (tern::lookup per row) on the calling thread. Prints one line per format
and mode, lookups per wall-clock second and per CPU second of the process, and the
machine's load average (the wall-clock figures depend on it).
"""
import argparse
import os
import sys
import time

import numpy as np

import tern


def states_for(spec, n, seed=1):
    rng = np.random.default_rng(seed)
    cols = []
    for ax in spec.axes:
        if ax.kind == "bounded":
            scale = np.pi / 180 if ax.degrees else 1.0
            cols.append(rng.uniform(ax.min * scale, ax.max * scale, n))
        else:
            cols.append(rng.uniform(0, 2 * np.pi, n))
    return np.ascontiguousarray(np.stack(cols, axis=1), dtype=np.float32)


def best_rate(fn, count, repeat):
    """(per wall second, per CPU second of this process), each the best of `repeat` runs.

    On a shared machine the wall-clock rate is the CPU rate times the share of a core
    the process got; both are printed so that a loaded run is not mistaken for a slow one.
    """
    wall = cpu = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        wall = dt if wall is None else min(wall, dt)
        cpu = dc if cpu is None else min(cpu, dc)
    return count / wall, count / max(cpu, 1e-9)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m tern.bench", description=__doc__.splitlines()[0])
    ap.add_argument("artifact", nargs="?")
    ap.add_argument("--preset", default="acrobot-small")
    ap.add_argument("--coarsen", type=int, default=3)
    ap.add_argument("--n", type=int, default=2_000_000, help="states per vectorised call")
    ap.add_argument("--n-single", type=int, default=200_000, help="states looked up one at a time")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many runs")
    ap.add_argument("--formats", default="packed2,base3,blocks")
    ap.add_argument("--modes", default="nearest,vote")
    args = ap.parse_args(argv)

    if args.artifact:
        art = tern.load(args.artifact)
    else:
        spec = tern.Spec.preset(args.preset)
        if args.coarsen > 1:
            spec = spec.coarsen(args.coarsen)
        print("solving %s (%s nodes)..." % (spec.name, spec.node_count), file=sys.stderr)
        art = tern.solve(spec)
    x = states_for(art.spec, args.n)
    singles = [list(map(float, row)) for row in x[: args.n_single]]
    load = os.getloadavg()
    print("tern.bench: %s, %d nodes; %d states vectorised, %d one at a time; best of %d; "
          "load average %.2f %.2f %.2f on %d cores" % (art.spec.name, art.policy.size, args.n, len(singles),
                                                      args.repeat, load[0], load[1], load[2], os.cpu_count()))
    print("%-12s %-8s %21s %21s %12s" % ("format", "lookup", "vectorised/s", "one-by-one/s", "table bytes"))
    print("%-12s %-8s %21s %21s" % ("", "", "wall (CPU)", "wall (CPU)"))
    for fmt in args.formats.split(","):
        for mode in args.modes.split(","):
            pol = tern.Policy(art, format=fmt, lookup=mode)
            out = np.empty(len(x), dtype=np.float32)

            def vec():
                out[:] = pol(x)

            action = pol.action

            def one():
                for s in singles:
                    action(s)

            rv = best_rate(vec, len(x), args.repeat)
            r1 = best_rate(one, len(singles), max(1, args.repeat // 2))
            print("%-12s %-8s %8.1f M (%6.1f M) %8.2f M (%6.2f M) %12d"
                  % (fmt, mode, rv[0] / 1e6, rv[1] / 1e6, r1[0] / 1e6, r1[1] / 1e6, len(pol.table)))


if __name__ == "__main__":
    main()
