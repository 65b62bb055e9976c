#!/usr/bin/python3
"""Figures of the tern outputs (PNG), after the seed report's figures (docs/SEED_REPORT.md).

Run with Debian's Python, which has matplotlib (python3-matplotlib):

  /usr/bin/python3 tools/plot.py convergence out/pendulum.tern.log.csv out/acrobot.tern.log.csv -o out/convergence.png
  /usr/bin/python3 tools/plot.py policy out/pendulum_policy.npy -o out/pendulum_policy.png
  /usr/bin/python3 tools/plot.py success-map out/pendulum_trials.csv -o out/pendulum_success.png
  /usr/bin/python3 tools/plot.py trajectory out/pendulum_traj_3.csv -o out/pendulum_traj_3.png

  convergence   max|dV| per sweep, semilog, one line per solve log (`tern solve` writes
                OUT.tern.log.csv: sweep,max_delta,changed,seconds). Seed report Fig. 3/4.
  policy        the policy from `tern export ARTIFACT --policy-npy FILE.npy` (and its
                FILE.json sidecar): pendulum theta x theta_dot (Fig. 5); acrobot theta1 x
                theta2 slices at a few (theta1_dot, theta2_dot) pairs (Fig. 6).
  success-map   initial conditions of `tern sim --csv` coloured by success (Fig. 7/8/13).
  trajectory    one trial of `tern sim --trajectory N --trajectory-csv FILE` (Fig. 9-17):
                angles, velocities, torque (and the acrobot's tip height); cyan markers
                where the true state is in the goal set.
  sweep         success against a parameter's scale (`tern sim --sweep --sweep-csv`).
  tradeoff      table bytes against time to goal (median, p90) per admissible margin,
                one panel per preset and rate, from `tools/tradeoff.py`'s tradeoff.csv.
"""

import argparse
import csv
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    import numpy as np
except ImportError as e:  # pragma: no cover
    sys.exit(
        "plot.py: %s; run it with /usr/bin/python3 (Debian's python3-matplotlib and python3-numpy; "
        "tools/setup.sh installs them)" % e
    )

SUCCESS_COLOUR = "#00b7c7"  # cyan, as in the seed report's Figs. 7, 8 and 13
FAILURE_COLOUR = "#d62728"  # red
ACTION_COLOURS = ["#3b6fb6", "#f2f2f2", "#d1495b"]  # -tau, 0, +tau


def fail(msg):
    sys.exit("plot.py: " + msg)


def read_csv(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail("cannot read %s: %s" % (path, e.strerror))
    if not rows:
        fail("%s has no rows" % path)
    return rows


def as_float(s):
    return float(s) if s not in ("", None) else float("nan")


def save(fig, out):
    d = os.path.dirname(out)
    if d:
        os.makedirs(d, exist_ok=True)
    fig.savefig(out, dpi=130, bbox_inches="tight")
    plt.close(fig)
    print("plot.py: wrote %s" % out)


# ---------------------------------------------------------------------------- convergence


def cmd_convergence(a):
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for path in a.logs:
        rows = read_csv(path)
        if "max_delta" not in rows[0]:
            fail("%s has no max_delta column (expected a `tern solve` log: sweep,max_delta,changed,seconds)" % path)
        sweep = [int(r["sweep"]) for r in rows]
        delta = [max(as_float(r["max_delta"]), 1e-12) for r in rows]
        label = os.path.basename(path)
        for suffix in (".tern.log.csv", ".log.csv", ".csv"):
            if label.endswith(suffix):
                label = label[: -len(suffix)]
                break
        seconds = sum(as_float(r.get("seconds", "nan")) for r in rows)
        if math.isfinite(seconds):
            label += " (%d sweeps, %.1f s)" % (len(rows), seconds)
        ax.semilogy(sweep, delta, marker=".", markersize=4, label=label)
    if a.epsilon > 0:
        ax.axhline(a.epsilon, color="grey", linestyle="--", linewidth=1, label="epsilon = %g" % a.epsilon)
    ax.set_xlabel("sweep")
    ax.set_ylabel("max |V$_{k+1}$ - V$_k$|")
    ax.set_title(a.title or "Value iteration convergence")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    save(fig, a.output)


# ---------------------------------------------------------------------------- policy


def load_export(path):
    side = path[:-4] + ".json" if path.endswith(".npy") else path + ".json"
    if not os.path.exists(side):
        fail("%s: no sidecar %s (write both with `tern export ARTIFACT --policy-npy %s`)" % (path, side, path))
    try:
        pol = np.load(path, mmap_mode="r")
    except (OSError, ValueError) as e:
        fail("cannot read %s: %s" % (path, e))
    with open(side) as f:
        meta = json.load(f)
    axes = meta["axes"]
    if len(axes) != pol.ndim or any(len(ax["values"]) != n for ax, n in zip(axes, pol.shape)):
        fail("%s and %s disagree on the shape" % (path, side))
    return pol, meta


def nearest_index(values, v):
    return int(np.argmin(np.abs(np.asarray(values) - v)))


def policy_image(ax, grid, xvals, yvals, xlabel, ylabel):
    """grid[i, j]: x index i, y index j; values -1, 0, 1."""
    cmap = ListedColormap(ACTION_COLOURS)
    dx = (xvals[1] - xvals[0]) if len(xvals) > 1 else 1.0
    dy = (yvals[1] - yvals[0]) if len(yvals) > 1 else 1.0
    extent = [xvals[0] - dx / 2, xvals[-1] + dx / 2, yvals[0] - dy / 2, yvals[-1] + dy / 2]
    ax.imshow(np.asarray(grid).T + 1, origin="lower", extent=extent, aspect="auto", cmap=cmap, vmin=0, vmax=2,
              interpolation="nearest")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)


def action_legend(fig, torque, **kw):
    handles = [Patch(facecolor=ACTION_COLOURS[0], edgecolor="k", label="-%g N m" % torque),
               Patch(facecolor=ACTION_COLOURS[1], edgecolor="k", label="0"),
               Patch(facecolor=ACTION_COLOURS[2], edgecolor="k", label="+%g N m" % torque)]
    fig.legend(handles=handles, **kw)


def cmd_policy(a):
    pol, meta = load_export(a.export)
    axes = meta["axes"]
    names = [ax["name"] for ax in axes]
    torque = meta.get("torque", 1.0)
    label = lambda ax: "%s [%s]" % (ax["name"], ax["unit"])
    if meta.get("plant") == "pendulum" or pol.ndim <= 2:
        if pol.ndim == 2:
            grid, xi, yi = pol, 0, 1
        elif pol.ndim == 4:  # pendulum-4d: (theta, x2, theta_dot, x4); x2, x4 passive
            xi, yi = 0, 2
            j4 = nearest_index(axes[3]["values"], 0.0)
            grid = pol[:, 0, :, j4]
        else:
            fail("the policy plot handles 2-D grids and the 4-D pendulum/acrobot")
        fig, ax = plt.subplots(figsize=(7.5, 5))
        policy_image(ax, grid, axes[xi]["values"], axes[yi]["values"], label(axes[xi]), label(axes[yi]))
        ax.axvline(180, color="k", linewidth=0.6, linestyle=":")
        ax.axhline(0, color="k", linewidth=0.6, linestyle=":")
        ax.set_title(a.title or "Policy of %s (%s lookup at the nodes; upright at 180 deg)" % (meta["name"], meta["lookup"]))
        action_legend(fig, torque, loc="upper right", bbox_to_anchor=(1.0, 1.0), ncol=3, fontsize=9)
        save(fig, a.output)
        return
    if pol.ndim != 4:
        fail("expected a 4-D acrobot policy, got %d dimensions" % pol.ndim)
    pairs = []
    for item in a.slices.split(","):
        try:
            v1, v2 = (float(t) for t in item.split(":"))
        except ValueError:
            fail("--slices: expected V1:V2 pairs in deg/s separated by commas, got %r" % item)
        pairs.append((v1, v2))
    ncols = 3
    nrows = (len(pairs) + ncols - 1) // ncols
    fig, axs = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.8 * nrows), squeeze=False)
    for k, (v1, v2) in enumerate(pairs):
        i = nearest_index(axes[2]["values"], v1)
        j = nearest_index(axes[3]["values"], v2)
        ax = axs[k // ncols][k % ncols]
        policy_image(ax, pol[:, :, i, j], axes[0]["values"], axes[1]["values"], label(axes[0]), label(axes[1]))
        ax.set_title("%s = %g, %s = %g deg/s" % (names[2], axes[2]["values"][i], names[3], axes[3]["values"][j]),
                     fontsize=9)
    for k in range(len(pairs), nrows * ncols):
        axs[k // ncols][k % ncols].axis("off")
    fig.suptitle(a.title or "Policy of %s: %s x %s slices (%s lookup)" % (meta["name"], names[0], names[1], meta["lookup"]))
    action_legend(fig, torque, loc="lower center", ncol=3, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.04, 1, 0.96))
    save(fig, a.output)


# ---------------------------------------------------------------------------- success map


def cmd_success_map(a):
    rows = read_csv(a.trials)
    if "success" not in rows[0]:
        fail("%s has no success column (expected `tern sim --csv` output)" % a.trials)
    groups = []
    for r in rows:
        key = (r.get("lookup", ""), r.get("rate_hz", ""))
        if key not in groups:
            groups.append(key)
    want = groups[0]
    if a.lookup or a.rate:
        want = (a.lookup or groups[0][0], a.rate or groups[0][1])
        if want not in groups:
            fail("no trials with lookup %s at %s Hz in %s (it has %s)" % (want[0], want[1], a.trials, groups))
    rows = [r for r in rows if (r.get("lookup", ""), r.get("rate_hz", "")) == want]
    x0 = [c for c in rows[0].keys() if c.startswith("x0_")]
    if a.x and a.y:
        xc, yc = "x0_" + a.x, "x0_" + a.y
    elif "x0_theta1" in x0 and "x0_theta2" in x0:
        xc, yc = "x0_theta1", "x0_theta2"
    elif "x0_theta" in x0 and "x0_theta_dot" in x0:
        xc, yc = "x0_theta", "x0_theta_dot"
    else:
        xc, yc = x0[0], x0[1] if len(x0) > 1 else x0[0]
    for c in (xc, yc):
        if c not in rows[0]:
            fail("%s has no column %s" % (a.trials, c))
    ok = [r for r in rows if r["success"] == "1"]
    bad = [r for r in rows if r["success"] != "1"]
    fig, ax = plt.subplots(figsize=(6.5, 5.2))
    ax.scatter([float(r[xc]) for r in ok], [float(r[yc]) for r in ok], s=14, c=SUCCESS_COLOUR,
               label="success (%d)" % len(ok), edgecolors="none")
    ax.scatter([float(r[xc]) for r in bad], [float(r[yc]) for r in bad], s=18, c=FAILURE_COLOUR, marker="x",
               label="failure (%d)" % len(bad))
    unit = lambda c: "rad/s" if "dot" in c else "rad"
    ax.set_xlabel("initial %s [%s]" % (xc[3:], unit(xc)))
    ax.set_ylabel("initial %s [%s]" % (yc[3:], unit(yc)))
    n = len(rows)
    title = a.title or "Trials from random starts: %d/%d successes (%.1f%%), %s lookup, %s Hz" % (
        len(ok), n, 100.0 * len(ok) / n, want[0], want[1])
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", framealpha=0.9)
    save(fig, a.output)


# ---------------------------------------------------------------------------- trajectory


def cmd_trajectory(a):
    rows = read_csv(a.trajectory)
    cols = list(rows[0].keys())
    if "t" not in cols or "torque" not in cols:
        fail("%s is not a `tern sim --trajectory-csv` file" % a.trajectory)
    state = [c for c in cols[1:cols.index("torque")] if not c.startswith("measured_")]
    t = np.array([float(r["t"]) for r in rows])
    data = {c: np.array([float(r[c]) for r in rows]) for c in state}
    state = [c for c in state if np.ptp(data[c]) > 0]  # passive, constant coordinates are not shown
    vel = [c for c in state if "dot" in c or c == "x4"]
    ang = [c for c in state if c not in vel]
    torque = np.array([float(r["torque"]) for r in rows])
    goal = np.array([r["in_goal"] == "1" for r in rows])
    tip = np.array([as_float(r.get("tip_height", "")) for r in rows])
    show_tip = any("theta2" in c for c in state)
    n = 3 + (1 if show_tip else 0)
    fig, axs = plt.subplots(n, 1, figsize=(8, 2.3 * n), sharex=True)
    for c in ang:
        w = np.mod(data[c], 2 * np.pi)
        w[1:][np.abs(np.diff(w)) > np.pi] = np.nan  # no line across the 0/2pi seam
        axs[0].plot(t, w, label=c, linewidth=1.2, color="C%d" % state.index(c))
        if goal.any():
            axs[0].plot(t[goal], np.mod(data[c], 2 * np.pi)[goal], ".", color=SUCCESS_COLOUR, markersize=4)
    axs[0].set_ylabel("angle [rad]\n(mod 2$\\pi$)")
    axs[0].set_ylim(0, 2 * np.pi)
    for c in vel:
        axs[1].plot(t, data[c], label=c, linewidth=1.2, color="C%d" % state.index(c))
        if goal.any():
            axs[1].plot(t[goal], data[c][goal], ".", color=SUCCESS_COLOUR, markersize=4)
    axs[1].set_ylabel("velocity [rad/s]")
    axs[2].step(t, torque, where="post", color="k", linewidth=1)
    axs[2].set_ylabel("torque [N m]")
    if show_tip:
        axs[3].plot(t, tip, color="tab:purple", linewidth=1.2, label="tip height")
        if a.height is not None:
            axs[3].axhline(a.height, color="grey", linestyle="--", linewidth=1, label="h = %g m" % a.height)
        if goal.any():
            axs[3].plot(t[goal], tip[goal], ".", color=SUCCESS_COLOUR, markersize=4)
        axs[3].set_ylabel("tip height [m]")
    for ax in axs:
        ax.grid(True, alpha=0.3)
    handles, labels = [], []
    for ax in axs:
        h, l = ax.get_legend_handles_labels()
        handles += h
        labels += l
    if goal.any():
        handles.append(plt.Line2D([], [], marker=".", linestyle="none", color=SUCCESS_COLOUR, markersize=8))
        labels.append("in the goal set")
    fig.legend(handles, labels, loc="upper right", ncol=min(4, len(labels)), fontsize=8, bbox_to_anchor=(1.0, 1.0))
    axs[-1].set_xlabel("t [s]")
    first = t[goal][0] if goal.any() else None
    title = a.title or ("%s: goal reached at %.2f s" % (os.path.basename(a.trajectory), first) if first is not None
                        else "%s: goal not reached" % os.path.basename(a.trajectory))
    axs[0].set_title(title, fontsize=10, loc="left")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    save(fig, a.output)


# ---------------------------------------------------------------------------- sweep


def cmd_sweep(a):
    # --sweep CSVs give a factor per row; --sweep-values CSVs of a parameter whose
    # nominal value is 0 (friction) give none: those are drawn against the value.
    fig, ax = plt.subplots(figsize=(7, 4.2))
    by_value = None
    for path in a.sweeps:
        rows = read_csv(path)
        if not rows or "success_rate" not in rows[0] or "factor" not in rows[0]:
            fail("%s has no factor/success_rate columns (expected `tern sim --sweep ... --sweep-csv`)" % path)
        values = all(r["factor"] == "" for r in rows)
        if by_value is not None and values != by_value:
            fail("%s: cannot draw factor sweeps and value sweeps (no factor: nominal value 0) on one figure" % path)
        by_value = values
        label = a.label[a.sweeps.index(path)] if a.label and len(a.label) == len(a.sweeps) else (
            "%s (%s)" % (rows[0]["parameter"], os.path.basename(path)))
        x = [as_float(r["value" if values else "factor"]) for r in rows]
        ax.plot(x, [100 * as_float(r["success_rate"]) for r in rows], marker="o", markersize=4, label=label)
    if by_value:
        ax.set_xlabel("true parameter value (the model's: 0)")
    else:
        ax.axvline(1.0, color="grey", linestyle=":", linewidth=1)
        ax.set_xlabel("true parameter / model parameter")
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 105)
    ax.set_title(a.title or "Success against parameter scale")
    ax.grid(True, alpha=0.3)
    ax.legend()
    save(fig, a.output)


# ---------------------------------------------------------------------------- tradeoff


def cmd_tradeoff(a):
    rows = [r for path in a.csv for r in read_csv(path)]  # one CSV per tools/tradeoff.py run
    for k in ("preset", "margin", "format", "data_bytes", "rate_hz", "successes", "trials", "t_goal_median_s",
              "t_goal_p90_s"):
        if k not in rows[0]:
            fail("%s has no %s column (expected tools/tradeoff.py's tradeoff.csv)" % (", ".join(a.csv), k))
    presets = list(dict.fromkeys(r["preset"] for r in rows))
    rates = sorted(set(as_float(r["rate_hz"]) for r in rows))
    fig, axs = plt.subplots(len(presets), len(rates), figsize=(5.2 * len(rates), 3.6 * len(presets)), squeeze=False)
    for i, preset in enumerate(presets):
        for j, rate in enumerate(rates):
            ax = axs[i][j]
            sel = [r for r in rows if r["preset"] == preset and as_float(r["rate_hz"]) == rate]
            ref = [r for r in sel if r["format"] == "packed2"]
            sel = [r for r in sel if r["format"] == a.format]  # one compressed format per figure
            for key, marker, label in (("t_goal_median_s", "o", "median"), ("t_goal_p90_s", "^", "p90")):
                # Series: the margin's kind, with or without a care region (the CSV's care
                # column; CSVs from before it have none).
                for kind, care, colour in (("holds", False, "#1f77b4"), ("delta", False, "#d62728"),
                                           ("holds", True, "#2ca02c"), ("delta", True, "#9467bd")):
                    pts = sorted((as_float(r["data_bytes"]), as_float(r[key]), r) for r in sel
                                 if r["margin"].startswith(kind + ":") and bool(r.get("care")) == care)
                    if not pts:
                        continue
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=marker, color=colour,
                            linestyle="-" if kind == "holds" and not care else "none", markersize=5,
                            label="%s, %s%s" % (label, "admissible_holds" if kind == "holds" else "admissible_delta",
                                                " + care region" if care else ""))
                    if key == "t_goal_median_s":
                        for x, y, r in pts:
                            note = ("δ " if kind == "delta" else "") + r["margin"].split("+")[0].split(":")[1]
                            for mod in r["margin"].split("+")[1:]:
                                if mod != "nocare":
                                    note += " " + mod.replace(":", " ")
                            if r["successes"] != r["trials"]:
                                note += " (%s/%s)" % (r["successes"], r["trials"])
                            ax.annotate(note, (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7)
                for r in ref:
                    ax.plot([as_float(r["data_bytes"])], [as_float(r[key])], marker=marker, color="black",
                            linestyle="none", label="%s, packed2" % label)
                    ax.axhline(1.05 * as_float(r[key]), color="grey", linestyle=":", linewidth=0.8)
            ax.set_xscale("log")
            ax.set_xlabel("table data [bytes]")
            ax.set_ylabel("time to goal [s]")
            ax.set_title("%s, %s, %g Hz (dotted: packed2 + 5%%)" % (preset, a.format, rate), fontsize=9, loc="left")
            ax.grid(True, alpha=0.3, which="both")
            if j == 0:  # one legend per preset: the series differ (care regions)
                ax.legend(fontsize=7)
    if a.title:
        fig.suptitle(a.title)
    fig.tight_layout()
    save(fig, a.output)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("convergence", help="max|dV| vs sweep (seed report Fig. 3/4)")
    c.add_argument("logs", nargs="+", metavar="LOG.csv")
    c.add_argument("--epsilon", type=float, default=0.001, help="draw the stopping threshold (0: none)")
    c = sub.add_parser("policy", help="policy map / slices (seed report Fig. 5/6)")
    c.add_argument("export", metavar="EXPORT.npy", help="from `tern export ARTIFACT --policy-npy EXPORT.npy`")
    c.add_argument("--slices", default="5:5,25:55,55:105,105:205,-55:105,205:405",
                   help="acrobot: theta1_dot:theta2_dot pairs in deg/s (nearest nodes are used)")
    c = sub.add_parser("success-map", help="initial conditions by success (seed report Fig. 7/8/13)")
    c.add_argument("trials", metavar="TRIALS.csv")
    c.add_argument("--lookup", help="which run of a --compare CSV (default: the first)")
    c.add_argument("--rate", help="which rate of a --compare CSV, as written in rate_hz (default: the first)")
    c.add_argument("--x", help="axis name for x (default theta / theta1)")
    c.add_argument("--y", help="axis name for y (default theta_dot / theta2)")
    c = sub.add_parser("trajectory", help="one trial's time series (seed report Fig. 9-17)")
    c.add_argument("trajectory", metavar="TRAJ.csv")
    c.add_argument("--height", type=float, default=None, help="acrobot: draw the goal height h [m]")
    c = sub.add_parser("sweep", help="success against parameter scale (`tern sim --sweep --sweep-csv`)")
    c.add_argument("sweeps", nargs="+", metavar="SWEEP.csv")
    c.add_argument("--label", action="append", help="legend entry per CSV, in order")
    c = sub.add_parser("tradeoff", help="table bytes against time to goal (tools/tradeoff.py)")
    c.add_argument("csv", nargs="+", metavar="TRADEOFF.csv")
    c.add_argument("--format", default="blocks", help="the compressed format to draw (default blocks)")
    for s in sub.choices.values():
        s.add_argument("-o", "--output", required=True, help="PNG to write")
        s.add_argument("--title", help="override the title")
    a = p.parse_args(argv)
    {"convergence": cmd_convergence, "policy": cmd_policy, "success-map": cmd_success_map,
     "trajectory": cmd_trajectory, "sweep": cmd_sweep,
     "tradeoff": cmd_tradeoff}[a.cmd](a)


if __name__ == "__main__":
    main(sys.argv[1:])
