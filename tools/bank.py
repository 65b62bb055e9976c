#!/usr/bin/python3
"""A bank of policies: one solve per model of the plant, for `tern sim --bank`.

    /usr/bin/python3 tools/bank.py --preset acrobot-small --solver samples_per_cell=1 \\
        --vary l1,l2,lc2 --factors 0.8,1,1.2 --out out/bank [--tern build/tools/tern] [--threads N]

Writes OUT/NAME.toml for every combination of the factors on the varied plant
parameters (the preset's spec with those parameters scaled, and for each `--solver
KEY=VALUE` its line `KEY = ...` replaced, e.g. samples_per_cell=1), solves each with `tern solve` (an artifact
already there for the same spec text is kept), and prints the `tern sim` command that
runs the nominal policy (every factor 1) with the others as its bank. The firmware side
is tern/fw/model_bank.hpp.
"""
import argparse
import itertools
import os
import re
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", required=True)
    ap.add_argument("--vary", required=True, help="plant parameters to scale, comma-separated (e.g. l1,l2,lc2)")
    ap.add_argument("--factors", required=True, help="scale factors, comma-separated (e.g. 0.8,1,1.2)")
    ap.add_argument("--solver", action="append", default=[], help="KEY=VALUE: replace the spec's line KEY = ... (e.g. samples_per_cell=1)")
    ap.add_argument("--out", default="out/bank")
    ap.add_argument("--tern", default="build/tools/tern")
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    names = [p for p in a.vary.split(",") if p]
    factors = [float(f) for f in a.factors.split(",") if f]
    if 1.0 not in factors:
        sys.exit("bank: --factors must include 1 (the nominal model, whose policy the bank starts from)")
    base = subprocess.run([a.tern, "spec", "show", a.preset], check=True, capture_output=True, text=True).stdout
    for kv in a.solver:
        key, eq, value = kv.partition("=")
        base, n = re.subn(rf"^{re.escape(key)} = [^\n]*", f"{key} = {value}", base, count=1, flags=re.M)
        if not eq or n != 1:
            sys.exit(f"bank: --solver {kv!r}: no line '{key} = ...' in `tern spec show {a.preset}`")
    nominal = {}
    for p in names:
        m = re.search(rf"^{re.escape(p)} = ([^\s#]+)", base, flags=re.M)
        if not m:
            sys.exit(f"bank: the preset's [plant_params] has no {p!r}")
        nominal[p] = float(m.group(1))
    os.makedirs(a.out, exist_ok=True)
    arts, nominal_art = [], None
    for combo in itertools.product(factors, repeat=len(names)):
        name = a.preset + "-" + "-".join(f"{p}x{f:g}" for p, f in zip(names, combo))
        text = base.replace(f'name = "{a.preset}"', f'name = "{name}"', 1)
        for p, f in zip(names, combo):
            text = re.sub(rf"^{re.escape(p)} = [^\n]*", f"{p} = {nominal[p] * f!r}", text, count=1, flags=re.M)
        toml, art = os.path.join(a.out, name + ".toml"), os.path.join(a.out, name + ".tern")
        if not (os.path.exists(art) and os.path.exists(toml) and open(toml).read() == text):
            with open(toml, "w") as fh:
                fh.write(text)
            cmd = [a.tern, "solve", "--spec", toml, "-o", art, "-q", "--checkpoint-every", "0"]
            if a.threads:
                cmd += ["--threads", str(a.threads)]
            subprocess.run(cmd, check=True)
        if all(f == 1.0 for f in combo):
            nominal_art = art
        else:
            arts.append(art)
    print(" ".join([a.tern, "sim", nominal_art] + [x for art in arts for x in ("--bank", art)]))


if __name__ == "__main__":
    main()
