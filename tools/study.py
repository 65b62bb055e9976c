#!/usr/bin/python3
"""Studies of the acrobot on the seed report's protocol: grid step x samples per cell,
control rate, lookup mode and robustness. One command:

    /usr/bin/python3 tools/study.py [--tern build/tools/tern] [--out out/study] [--quick]

For every (grid step, K) it writes a spec derived from the `acrobot` preset, solves it
(`tern solve`, timed with /usr/bin/time for wall time and peak memory), runs
`tern sim --compare` (nearest/vote x 5/50 Hz, 400 trials) and, on every grid, the
robustness settings at 50 Hz. Results: OUT/study.csv, OUT/study.md (Markdown table)
and OUT/study.png (success against K per grid step). Points whose solve would need
more memory than --max-memory are listed as skipped.
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys

ROBUSTNESS = {
    "noise 0.5 deg, 2 deg/s, 1-tick delay": ["--noise-angle", "0.5", "--noise-velocity", "2", "--delay-ticks", "1"],
    "torque pulses 1 N m, 0.5/s": ["--disturbance-rate", "0.5", "--disturbance-torque", "1"],
    "model error 5%": ["--param-error", "5"],
}


def grid_spec(tern, step, k):
    text = subprocess.run([tern, "spec", "show", "acrobot"], check=True, capture_output=True, text=True).stdout
    text = text.replace('name = "acrobot"', f'name = "acrobot-{step:g}deg-k{k}"', 1)
    half = step / 2
    bounds = [(half, 180 - half), (half, 360 - half), (-(720 - half), 720 - half), (-(1620 - half), 1620 - half)]
    if step == 10:
        bounds = [(5, 175), (5, 355), (-715, 715), (-1615, 1615)]  # the seed report's Table 2
    blocks = text.split("[[axis]]")
    out = [blocks[0]]
    for block, (lo, hi) in zip(blocks[1:], bounds):
        block = re.sub(r"\nmin = [^\n]*", f"\nmin = {lo!r}", block, count=1)
        block = re.sub(r"\nmax = [^\n]*", f"\nmax = {hi!r}", block, count=1)
        block = re.sub(r"\nstep = [^\n]*", f"\nstep = {float(step)!r}", block, count=1)
        out.append(block)
    text = "[[axis]]".join(out)
    return re.sub(r"samples_per_cell = \d+", f"samples_per_cell = {k}", text)


def timed(cmd):
    r = subprocess.run(["/usr/bin/time", "-f", "TIME %e %M"] + cmd, capture_output=True, text=True)
    m = re.search(r"TIME ([\d.]+) (\d+)", r.stderr)
    return r, (float(m.group(1)), int(m.group(2)) / 1e6) if m else (None, None)


def sim(tern, artifact, extra, out_json):
    r = subprocess.run([tern, "sim", artifact, "-q", "--json", out_json] + extra, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        raise RuntimeError(r.stderr)
    return json.load(open(out_json))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tern", default="build/tools/tern")
    ap.add_argument("--out", default="out/study")
    ap.add_argument("--steps", default="10,15,20,30", help="grid steps [deg]")
    ap.add_argument("--samples", default="1,4,8,16", help="samples per cell K")
    ap.add_argument("--max-memory", type=float, default=8.0, help="skip solves needing more [GB]")
    ap.add_argument("--quick", action="store_true", help="30 deg grid only, 100 trials")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    steps = [30.0] if a.quick else [float(s) for s in a.steps.split(",")]
    samples = [int(k) for k in a.samples.split(",")]
    trials = ["--trials", "100"] if a.quick else []
    rows = []
    for step in steps:
        for k in samples:
            name = f"acrobot-{step:g}deg-k{k}"
            spec = os.path.join(a.out, name + ".toml")
            art = os.path.join(a.out, name + ".tern")
            open(spec, "w").write(grid_spec(a.tern, step, k))
            row = {"grid_deg": step, "K": k}
            r, (secs, gb) = timed([a.tern, "solve", "--spec", spec, "-o", art, "-q", "--max-memory", str(a.max_memory)])
            if r.returncode != 0:
                said = [l for l in r.stderr.strip().splitlines() if not l.startswith("TIME ")]
                row["note"] = "skipped: " + (said[-1] if said else "solve failed")[:160]
                rows.append(row)
                print(name, row["note"], flush=True)
                continue
            nodes = re.search(r"(\d+) nodes", r.stderr)
            row.update(nodes=int(nodes.group(1)) if nodes else None, solve_s=secs, peak_gb=gb)
            m = sim(a.tern, art, ["--compare"] + trials, os.path.join(a.out, name + "_compare.json"))
            for run in m["runs"]:
                key = f'{run["settings"]["lookup"]}_{run["settings"]["rate_hz"]:g}hz'
                row[key] = run["successes"]
                row[key + "_t50"] = run.get("t_goal_median_s")
                row["trials"] = run["trials"]
            for label, extra in ROBUSTNESS.items():
                m = sim(a.tern, art, ["--rate", "50"] + extra + trials, os.path.join(a.out, name + "_robust.json"))
                row[label] = m["successes"]
            rows.append(row)
            print(name, {k: v for k, v in row.items() if not k.endswith("_t50")}, flush=True)
    keys = ["grid_deg", "K", "nodes", "solve_s", "peak_gb", "trials", "nearest_5hz", "vote_5hz", "nearest_50hz",
            "vote_50hz", "nearest_5hz_t50", "nearest_50hz_t50"] + list(ROBUSTNESS) + ["note"]
    with open(os.path.join(a.out, "study.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    head = ["grid", "K", "nodes", "solve", "peak", "nearest 5 Hz", "vote 5 Hz", "nearest 50 Hz", "vote 50 Hz",
            "t_goal median (5 Hz)"] + [f"50 Hz, {r}" for r in ROBUSTNESS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "note" in r:
            lines.append(f"| {r['grid_deg']:g}° | {r['K']} | " + r["note"] + " |" * (len(head) - 2))
            continue
        n = r["trials"]
        cells = [f"{r['grid_deg']:g}°", str(r["K"]), f"{r['nodes']:,}", f"{r['solve_s']:.0f} s", f"{r['peak_gb']:.1f} GB"]
        cells += [f"{r.get(c, '?')}/{n}" for c in ("nearest_5hz", "vote_5hz", "nearest_50hz", "vote_50hz")]
        cells.append(f"{r['nearest_5hz_t50']:.2f} s" if r.get("nearest_5hz_t50") else "-")
        cells += [f"{r.get(l, '?')}/{n}" for l in ROBUSTNESS]
        lines.append("| " + " | ".join(cells) + " |")
    md = "\n".join(lines) + "\n"
    open(os.path.join(a.out, "study.md"), "w").write(md)
    print(md)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
        for ax, key, title in ((axes[0], "nearest_5hz", "5 Hz, nearest node"), (axes[1], "nearest_50hz", "50 Hz, nearest node")):
            for step in steps:
                pts = [(r["K"], 100.0 * r[key] / r["trials"]) for r in rows if r["grid_deg"] == step and key in r]
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=f"{step:g}° grid")
            ax.set_xscale("log", base=2)
            ax.set_xticks(samples)
            ax.set_xticklabels([str(k) for k in samples])
            ax.set_xlabel("samples per cell K")
            ax.set_title(title)
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("success [%] (report protocol)")
        axes[1].legend()
        fig.suptitle("Acrobot: success against grid step and stochastic samples")
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "study.png"), dpi=120)
    except ImportError:
        print("matplotlib missing: no figure (apt-get install python3-matplotlib)", file=sys.stderr)


if __name__ == "__main__":
    main()
