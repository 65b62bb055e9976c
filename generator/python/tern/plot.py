"""Animated GIFs of simulated trials (matplotlib + Pillow, Debian's python3-matplotlib, python3-pil).

    python3 -m tern.plot ARTIFACT -o trial.gif [--trial N] [--seed S] [--rate HZ] [--lookup vote]
                         [--fps 25] [--after 1.5] [--size 3.2] [--dpi 80]

Simulates trial N of `tern sim`'s protocol (tern.trajectory: the firmware controller
against the plant, every plant step recorded) and draws the mechanism frame by frame:
links, cart and track, with the torque's sign and the time. Stops --after seconds past
the first time in the goal set (the whole trial when it never gets there).

How a plant is drawn is the table DRAWINGS below (plant name -> function of the spec's
parameters and one state giving polylines); a plant without an entry (a plant library's)
gets its state plotted against time with a moving cursor instead.
"""
import argparse
import math
import sys

import numpy as np

import tern


def _pendulum(p, spec, x):
    # theta from hanging down (dynamics.hpp): tip at (l sin, -l cos).
    l = p["l"]
    return {"links": [[(0.0, 0.0), (l * math.sin(x[0]), -l * math.cos(x[0]))]], "reach": l}


def _acrobot(p, spec, x):
    # theta1 from hanging down, theta2 relative to link 1 (dynamics.hpp).
    l1, l2 = p["l1"], p["l2"]
    e = (l1 * math.sin(x[0]), -l1 * math.cos(x[0]))
    tip = (e[0] + l2 * math.sin(x[0] + x[1]), e[1] - l2 * math.cos(x[0] + x[1]))
    return {"links": [[(0.0, 0.0), e, tip]], "reach": l1 + l2, "height": spec.goal_params.get("height")}


def _cartpole(p, spec, x):
    # x the cart, theta the pole from hanging down, pole 2 l long (cartpole.hpp).
    ax = spec.axes[0]
    track = (ax.min, ax.max)
    L = 2 * p["l"]
    top = (x[0] + L * math.sin(x[1]), -L * math.cos(x[1]))
    return {"links": [[(x[0], 0.0), top]], "cart": (x[0], 0.0), "track": track, "reach": L}


def _furuta(p, spec, x):
    # alpha the arm about the vertical axis, theta the pendulum from hanging down in the
    # plane normal to the arm (furuta.hpp), seen in an oblique projection.
    lr, lp = p["lr"], p["lp"]
    a, th = x[0], x[1]
    arm = np.array([lr * math.cos(a), lr * math.sin(a), 0.0])
    tangent = np.array([-math.sin(a), math.cos(a), 0.0])
    tip = arm + lp * (math.sin(th) * tangent + np.array([0.0, 0.0, -math.cos(th)]))

    def proj(v):  # oblique: x right, y into the page (foreshortened), z up
        return (v[0] + 0.45 * v[1], v[2] + 0.3 * v[1])

    return {"links": [[proj(np.zeros(3)), proj(arm)], [proj(arm), proj(tip)]], "reach": lr + lp,
            "base": [proj(np.array([0, 0, -0.6 * (lr + lp)])), proj(np.zeros(3))]}


DRAWINGS = {"pendulum": _pendulum, "acrobot": _acrobot, "cartpole": _cartpole, "furuta": _furuta}


def frames_of(traj, fps, speed, after):
    t = traj["t"]
    end = t[-1]
    if traj["t_goal"] >= 0:
        end = min(end, traj["t_goal"] + after)
    times = np.arange(0.0, end + 1e-9, speed / fps)
    return np.clip(np.searchsorted(t, times), 0, len(t) - 1)


def animate(art, out, trial=0, fps=25, speed=1.0, after=1.5, size=3.2, dpi=80, **sim_options):
    """Writes trial `trial` of tern.sim's protocol for `art` as an animated GIF at `out`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    spec = art.spec
    traj = tern.trajectory(art, trial, **sim_options)
    idx = frames_of(traj, fps, speed, after)
    params = spec.plant_params
    draw = DRAWINGS.get(spec.plant)
    title = "%s, trial %d: %s" % (spec.name, trial,
                                  "goal at %.2f s" % traj["t_goal"] if traj["success"] else "goal not reached")
    if draw is None:
        return _animate_series(spec, traj, idx, out, fps, size, dpi, title)
    first = draw(params, spec, traj["x"][0])
    r = first["reach"] * 1.15
    fig, ax = plt.subplots(figsize=(size * (1.6 if "track" in first else 1.0), size), dpi=dpi)
    ax.set_aspect("equal")
    if "track" in first:
        lo, hi = first["track"]
        ax.set_xlim(lo - 0.3 * r, hi + 0.3 * r)
        ax.plot([lo, hi], [0, 0], color="0.5", lw=2)
        for e in (lo, hi):
            ax.plot([e, e], [-0.08 * r, 0.08 * r], color="0.3", lw=2)
    else:
        ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)
    if first.get("height") is not None:
        ax.axhline(first["height"], color="tab:green", ls="--", lw=0.8)
    if "base" in first:
        (bx0, by0), (bx1, by1) = first["base"]
        ax.plot([bx0, bx1], [by0, by1], color="0.4", lw=3)
    lines = [ax.plot([], [], "o-", lw=2.5, ms=4, color="tab:blue")[0] for _ in first["links"]]
    cart = None
    if "cart" in first:
        cart = plt.Rectangle((0, 0), 0.16 * r, 0.08 * r, color="tab:orange")
        ax.add_patch(cart)
    text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8, family="monospace")

    def update(k):
        i = idx[k]
        d = draw(params, spec, traj["x"][i])
        goal = bool(traj["in_goal"][i])
        for ln, pts in zip(lines, d["links"]):
            xs, ys = zip(*pts)
            ln.set_data(xs, ys)
            ln.set_color("tab:green" if goal else "tab:blue")
        if cart is not None:
            cart.set_xy((d["cart"][0] - 0.08 * r, d["cart"][1] - 0.04 * r))
        u = traj["torque"][i]
        text.set_text("t %5.2f s  u %+5.1f%s" % (traj["t"][i], u, "  goal" if goal else ""))
        return lines + [text] + ([cart] if cart is not None else [])

    anim = FuncAnimation(fig, update, frames=len(idx), blit=False)
    anim.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return traj


def _animate_series(spec, traj, idx, out, fps, size, dpi, title):
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(size * 1.6, size), dpi=dpi)
    t = traj["t"][: idx[-1] + 1]
    for d, a in enumerate(spec.axes):
        ax.plot(t, traj["x"][: len(t), d], lw=1, label=a.name)
    ax.legend(fontsize=6)
    ax.set_title(title + " (no drawing for plant %s)" % spec.plant, fontsize=8)
    cursor = ax.axvline(0, color="k", lw=0.8)

    def update(k):
        cursor.set_xdata([traj["t"][idx[k]]] * 2)
        return [cursor]

    FuncAnimation(fig, update, frames=len(idx)).save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return traj


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m tern.plot", description=__doc__.splitlines()[0])
    ap.add_argument("artifact")
    ap.add_argument("-o", "--output", required=True, help="the .gif to write")
    ap.add_argument("--trial", type=int, default=0)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--rate", type=float)
    ap.add_argument("--lookup", choices=["nearest", "vote"])
    ap.add_argument("--fps", type=int, default=25)
    ap.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second of GIF")
    ap.add_argument("--after", type=float, default=1.5, help="seconds shown after reaching the goal")
    ap.add_argument("--size", type=float, default=3.2, help="figure height [in]")
    ap.add_argument("--dpi", type=int, default=80)
    a = ap.parse_args(argv)
    art = tern.load(a.artifact)
    traj = animate(art, a.output, a.trial, a.fps, a.speed, a.after, a.size, a.dpi, seed=a.seed, rate=a.rate,
                   lookup=a.lookup)
    print("%s: trial %d, %s" % (a.output, a.trial,
                                "goal at %.3f s" % traj["t_goal"] if traj["success"] else "goal not reached"),
          file=sys.stderr)


if __name__ == "__main__":
    main()
