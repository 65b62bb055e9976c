#!/usr/bin/python3
"""A bank of policies: one solve per model of the plant, for `tern sim --bank`.

    /usr/bin/python3 tools/bank.py --preset acrobot-small --solver samples_per_cell=1 \\
        --vary l1,l2,lc2 --factors 0.8,1,1.2 --out out/bank [--tern build/tools/tern] [--threads N]
    /usr/bin/python3 tools/bank.py --spec my_pendulum.toml --vary m,l --factors 0.8,1,1.2 \\
        --check-rates 5,50 [--check-trials 400] [--min-success 1] --out out/bank
    /usr/bin/python3 tools/bank.py --spec docs/figures/robust/acrobot-small-k1-care.toml --vary l1,l2,lc2 \\
        --models "l2=0.8;lc2=0.8;l2=0.8,lc2=0.8" --primary ROBUST.tern --out out/bank

Writes OUT/NAME.toml for every combination of the factors on the varied plant
parameters (the preset's spec, or the spec file's, with those parameters scaled, and for
each `--solver KEY=VALUE` its line `KEY = ...` replaced, e.g. samples_per_cell=1), solves
each with `tern solve` (an artifact already there for the same spec text is kept), and
prints the `tern sim` command that runs the nominal policy (every factor 1) with the
others as its bank. With --check-rates, every other policy is first run on its own model
(`tern sim ARTIFACT --rate R --trials N --seed 1`) at each rate, and one that succeeds in
fewer than --min-success of the trials at any of them is left out of the bank (said on
stderr): a bank is only as good as its members, and a policy that fails its own model
fails the plants it is picked for. The firmware side is tern/fw/model_bank.hpp.

--models solves only the listed models (`;` between models, `,` between NAME=FACTOR
pairs; parameters of --vary a model leaves out keep factor 1), and --primary makes the
printed command start from that artifact (e.g. a robust policy of a finer grid) in place
of the nominal member, which is then solved only if --models lists it (as `l1=1`, say).
"""
import argparse
import itertools
import os
import re
import subprocess
import sys


def own_model_ok(a, art, rates):
    """Whether the policy reaches the goal in --min-success of its own model's trials at every rate."""
    for r in rates:
        run = subprocess.run([a.tern, "sim", art, "--rate", f"{r:g}", "--trials", str(a.check_trials), "--seed", "1",
                              "--require-success", f"{a.min_success:g}", "-q"], capture_output=True, text=True)
        if run.returncode == 1:
            print(f"bank: left out {art}: below {a.min_success:g} of {a.check_trials} trials on its own model "
                  f"at {r:g} Hz", file=sys.stderr)
            return False
        if run.returncode != 0:
            sys.exit(f"bank: tern sim {art} failed: {run.stderr.strip()}")
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help="the spec of this preset (tern spec show PRESET)")
    src.add_argument("--spec", help="the spec of this TOML file (e.g. a preset's with another grid)")
    ap.add_argument("--vary", required=True, help="plant parameters to scale, comma-separated (e.g. l1,l2,lc2)")
    ap.add_argument("--factors", help="scale factors, comma-separated (e.g. 0.8,1,1.2): every combination")
    ap.add_argument("--models", help="instead of --factors: the models, e.g. 'l2=0.8;lc2=0.8;l2=0.8,lc2=0.8'")
    ap.add_argument("--primary", help="the artifact the bank starts from (default: the nominal member)")
    ap.add_argument("--solver", action="append", default=[], help="KEY=VALUE: replace the spec's line KEY = ... (e.g. samples_per_cell=1)")
    ap.add_argument("--out", default="out/bank")
    ap.add_argument("--tern", default="build/tools/tern")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--check-rates", default="", help="rates [Hz], comma-separated: check each policy on its own model")
    ap.add_argument("--check-trials", type=int, default=400)
    ap.add_argument("--min-success", type=float, default=1.0, help="the share of trials a policy must reach the goal in")
    a = ap.parse_args()
    names = [p for p in a.vary.split(",") if p]
    if (a.factors is None) == (a.models is None):
        sys.exit("bank: give --factors (every combination) or --models (a list), not both")
    if a.models is not None:
        combos = []
        for model in a.models.split(";"):
            scale = dict.fromkeys(names, 1.0)
            for pair in model.split(","):
                key, eq, value = pair.strip().partition("=")
                if not eq or key not in scale:
                    sys.exit(f"bank: --models {model!r}: expected NAME=FACTOR with NAME one of --vary ({a.vary})")
                try:
                    scale[key] = float(value)
                except ValueError:
                    sys.exit(f"bank: --models {model!r}: {value!r} is not a number")
            combos.append(tuple(scale[p] for p in names))
    else:
        factors = [float(f) for f in a.factors.split(",") if f]
        combos = list(itertools.product(factors, repeat=len(names)))
    if a.primary is None and not any(all(f == 1.0 for f in c) for c in combos):
        sys.exit("bank: the models must include the nominal one (every factor 1), whose policy the bank starts "
                 "from, or give --primary")
    if a.primary is not None and not os.path.exists(a.primary):
        sys.exit(f"bank: --primary {a.primary}: no such file")
    if a.preset:
        base = subprocess.run([a.tern, "spec", "show", a.preset], check=True, capture_output=True, text=True).stdout
        stem, where = a.preset, f"`tern spec show {a.preset}`"
    else:
        with open(a.spec) as fh:
            base = fh.read()
        m = re.search(r'^name = "([^"]+)"', base, flags=re.M)
        if not m:
            sys.exit(f"bank: {a.spec} has no line 'name = \"...\"'")
        stem, where = m.group(1), a.spec
    rates = [float(r) for r in a.check_rates.split(",") if r]
    if not 0.0 <= a.min_success <= 1.0 or a.check_trials < 1:
        sys.exit("bank: --min-success must be in [0, 1] and --check-trials at least 1")
    for kv in a.solver:
        key, eq, value = kv.partition("=")
        base, n = re.subn(rf"^{re.escape(key)} = [^\n]*", f"{key} = {value}", base, count=1, flags=re.M)
        if not eq or n != 1:
            sys.exit(f"bank: --solver {kv!r}: no line '{key} = ...' in {where}")
    nominal = {}
    for p in names:
        m = re.search(rf"^{re.escape(p)} = ([^\s#]+)", base, flags=re.M)
        if not m:
            sys.exit(f"bank: the [plant_params] of {where} have no {p!r}")
        nominal[p] = float(m.group(1))
    os.makedirs(a.out, exist_ok=True)
    arts, nominal_art = [], None
    for combo in combos:
        name = stem + "-" + "-".join(f"{p}x{f:g}" for p, f in zip(names, combo))
        text = base.replace(f'name = "{stem}"', f'name = "{name}"', 1)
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
        if all(f == 1.0 for f in combo) and a.primary is None:
            nominal_art = art
        elif own_model_ok(a, art, rates):
            arts.append(art)
    print(" ".join([a.tern, "sim", a.primary or nominal_art] + [x for art in arts for x in ("--bank", art)]))


if __name__ == "__main__":
    main()
