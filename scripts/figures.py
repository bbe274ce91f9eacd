"""Draws the paper's figures from the results directory of `tubempc run`.

Usage: python3 figures.py DIR

Reads (each optional; a missing file skips the figures that need it, with a note on stderr):
  DIR/trajectories_ce.csv    run,t,x1..x10,u1..u3                    (run -1 = nominal)
  DIR/trajectories_tube.csv  run,t,x1..x10,u1..u3,q1..q10,Q1..Q10    (q, diag Q: active tube)
  DIR/tubes.csv              kind,run,sample,t,q1..q10,Q1..Q10       (kind: initial|published)
  DIR/summary.json           "scenario", "wall" (state constraint x1 <= wall)
Writes DIR/fig2_ce.png, DIR/fig3_initial_tube.png, DIR/fig4_tube_mpc.png, DIR/x1_wall.png and
prints "wrote PATH" for each. Exit status: 0 done, 1 error, 3 matplotlib missing.
"""
import csv
import json
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    import numpy as np
except ImportError:
    print("figures: matplotlib is not installed (apt-get install python3-matplotlib); "
          "figures skipped", file=sys.stderr)
    sys.exit(3)

DPI = 130
FIGSIZE = (8, 6)
NOMINAL = -1


def note(msg):
    print("figures: " + msg, file=sys.stderr)


def read_csv(path):
    """The CSV at path as {column: numpy array} (float where possible), or None if missing."""
    if not os.path.isfile(path):
        note("%s not found" % os.path.basename(path))
        return None
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r]
    if not rows:
        raise ValueError("%s is empty (no header row)" % path)
    header, body = [h.strip() for h in rows[0]], rows[1:]
    if any(len(r) != len(header) for r in body):
        raise ValueError("%s: some rows do not have the %d columns of the header"
                         % (path, len(header)))
    cells = np.array(body, dtype=str).reshape(len(body), len(header))
    data = {}
    for j, name in enumerate(header):
        col = np.char.strip(cells[:, j])
        try:
            data[name] = np.where(col == "", "nan", col).astype(float)
        except ValueError:
            data[name] = col
    return data


def column(d, name):
    if name not in d:
        raise KeyError("no column %r (columns: %s)" % (name, ",".join(d)))
    return d[name]


def runs(d):
    """(run id, row mask) pairs, the nominal run first."""
    r = column(d, "run")
    return [(i, r == i) for i in sorted(np.unique(r).astype(int), key=lambda v: (v != NOMINAL, v))]


def halfwidth(d, i):
    return np.sqrt(np.maximum(column(d, "Q%d" % i), 0.0))


def tube_groups(d, kind):
    """The tubes of a kind as [((run, sample), {column: array over t})], nominal run first."""
    idx = np.nonzero(column(d, "kind") == kind)[0]
    run, sample, t = column(d, "run")[idx], column(d, "sample")[idx], column(d, "t")[idx]
    order = np.lexsort((t, sample, run, run != NOMINAL))
    idx, run, sample = idx[order], run[order], sample[order]
    cut = np.nonzero((np.diff(run) != 0) | (np.diff(sample) != 0))[0] + 1
    return [((int(run[g[0]]), int(sample[g[0]])), {k: v[idx[g]] for k, v in d.items()})
            for g in np.split(np.arange(len(idx)), cut) if len(g)]


def axes3d(title):
    fig = plt.figure(figsize=FIGSIZE)
    ax = fig.add_subplot(111, projection="3d")
    ax.set(xlabel="t [s]", ylabel="x1 [m]", zlabel="x3 [m]", title=title)
    ax.view_init(elev=25, azim=-35)
    return fig, ax


def draw_wall(ax, wall, handles):
    """The wall x1 = wall as a translucent plane spanning the data's t and x3 limits."""
    if wall is None:
        return
    t0, t1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    z0, z1 = ax.get_zlim()
    T, Z = np.meshgrid(np.linspace(t0, t1, 2), np.linspace(z0, z1, 2))
    ax.plot_surface(T, np.full_like(T, wall), Z, color="tab:red", alpha=0.18, linewidth=0)
    ax.set_xlim(t0, t1)
    ax.set_ylim(min(y0, wall - 0.05 * abs(y1 - y0)), max(y1, wall + 0.05 * abs(y1 - y0)))
    ax.set_zlim(z0, z1)
    handles.append(Patch(color="tab:red", alpha=0.3, label="wall x1 = %g" % wall))


def draw_trajectories(ax, d, color, name, handles):
    """Disturbed runs thin and translucent, the nominal one thick; adds legend entries."""
    t, x1, x3 = column(d, "t"), column(d, "x1"), column(d, "x3")
    rs = runs(d)
    dist = [m for i, m in rs if i != NOMINAL]
    for k, m in enumerate(dist):
        h, = ax.plot(t[m], x1[m], x3[m], color=color, lw=0.8, alpha=0.45)
        if k == 0:
            h.set_label("%s, disturbed (%d runs)" % (name, len(dist)))
            handles.append(h)
    for m in (m for i, m in rs if i == NOMINAL):
        h, = ax.plot(t[m], x1[m], x3[m], color="black", lw=2.6, label=name + ", nominal")
        handles.insert(0, h)


def draw_ellipses(ax, tube, color, count, alpha=0.6):
    """Axis-aligned (x1, x3) cross-sections of the tube at about `count` of its points."""
    th = np.linspace(0.0, 2.0 * math.pi, 49)
    c, s = np.cos(th), np.sin(th)
    q1, q3, a, b = tube["q1"], tube["q3"], halfwidth(tube, 1), halfwidth(tube, 3)
    n = len(q1)
    for k in np.unique(np.r_[np.arange(0, n, max(1, n // count)), n - 1]) if n else []:
        ax.plot(np.full_like(th, tube["t"][k]), q1[k] + a[k] * c, q3[k] + b[k] * s,
                color=color, lw=0.8, alpha=alpha)


def save(fig, path, written, handles=None):
    if handles is not None:
        fig.axes[0].legend(handles=handles, loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print("wrote " + path)
    written.append(os.path.basename(path))


def fig2_ce(out, ce, scen, wall, written):
    fig, ax = axes3d("Fig. 2: certainty-equivalent MPC (%s)" % scen)
    handles = []
    draw_trajectories(ax, ce, "tab:blue", "CE MPC", handles)
    draw_wall(ax, wall, handles)
    save(fig, os.path.join(out, "fig2_ce.png"), written, handles)


def fig3_initial(out, tubes, scen, wall, written):
    groups = tube_groups(tubes, "initial")
    if not groups:
        note("tubes.csv holds no initial tube, skipping fig3_initial_tube.png")
        return
    tube = groups[0][1]
    fig, ax = axes3d("Fig. 3: initial tube, projected on (t, x1, x3) (%s)" % scen)
    draw_ellipses(ax, tube, "tab:green", 40)
    h, = ax.plot(tube["t"], tube["q1"], tube["q3"], color="black", lw=2, label="tube centre q")
    handles = [h, Patch(color="tab:green", alpha=0.6, label="cross-sections (q1, q3) +- sqrt(Q)")]
    draw_wall(ax, wall, handles)
    save(fig, os.path.join(out, "fig3_initial_tube.png"), written, handles)


def fig4_tube(out, tr, tubes, scen, wall, written):
    groups = tube_groups(tubes, "published") if tubes is not None else []
    groups = [g for g in groups if g[0][0] == NOMINAL] or groups
    if tubes is not None and not groups:
        note("tubes.csv holds no published tube: fig4_tube_mpc.png without tubes")
    if tr is None and not groups:
        return
    fig, ax = axes3d("Fig. 4: tube MPC closed loop (%s)" % scen)
    handles = []
    if tr is not None:
        draw_trajectories(ax, tr, "tab:orange", "tube MPC", handles)
    if groups:
        pick = groups[::max(1, int(math.ceil(len(groups) / 5.0)))]
        colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(pick)))
        for (_, tube), col in zip(pick, colors):
            draw_ellipses(ax, tube, col, 6, alpha=0.55)
            ax.plot(tube["t"], tube["q1"], tube["q3"], color=col, lw=1.2, ls="--")
        handles.append(Patch(color=colors[0], alpha=0.6, label="published tubes, %d of %d "
                             "(colour: sample)" % (len(pick), len(groups))))
    draw_wall(ax, wall, handles)
    save(fig, os.path.join(out, "fig4_tube_mpc.png"), written, handles)


def x1_wall(out, data, scen, wall, written):
    fig, axs = plt.subplots(len(data), 1, figsize=FIGSIZE, sharex=True, squeeze=False)
    for ax, (name, color, d) in zip(axs[:, 0], data):
        t, x1 = column(d, "t"), column(d, "x1")
        rs = runs(d)
        dist = [m for i, m in rs if i != NOMINAL]
        for k, m in enumerate(dist):
            ax.plot(t[m], x1[m], color=color, lw=0.7, alpha=0.45, zorder=2,
                    label="disturbed (%d runs)" % len(dist) if k == 0 else None)
        for m in (m for i, m in rs if i == NOMINAL):
            ax.plot(t[m], x1[m], color="black", lw=2.2, label="nominal", zorder=3)
            if "q1" in d:
                q1, a = d["q1"][m], halfwidth(d, 1)[m]
                ax.fill_between(t[m], q1 - a, q1 + a, color=color, alpha=0.25, zorder=1,
                                label="nominal tube q1 +- sqrt(Q11)")
        title = name
        if wall is not None:
            ax.axhline(wall, color="tab:red", ls="--", lw=1.4, label="wall x1 = %g" % wall)
            lo, hi = ax.get_ylim()
            ax.set_ylim(min(lo, wall), max(hi, wall + 0.04 * (hi - lo)))
            hit = sum(1 for m in dist if np.any(x1[m] > wall))
            title += ": %d of %d recorded disturbed runs cross the wall" % (hit, len(dist))
        ax.set_title(title, fontsize=10)
        ax.set(ylabel="x1 [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    axs[-1, 0].set_xlabel("t [s]")
    fig.suptitle("x1 against the wall (%s)" % scen)
    save(fig, os.path.join(out, "x1_wall.png"), written)


def load_summary(out):
    path = os.path.join(out, "summary.json")
    if not os.path.isfile(path):
        note("summary.json not found: no scenario name, no wall")
        return "unknown scenario", None
    with open(path) as f:
        s = json.load(f)
    wall = s.get("wall")
    wall = float(wall) if isinstance(wall, (int, float)) and math.isfinite(wall) else None
    if wall is None:
        note("summary.json has no finite \"wall\": the wall is not drawn")
    return str(s.get("scenario", "unknown scenario")), wall


def main(argv):
    if len(argv) != 2 or not os.path.isdir(argv[1]):
        note("usage: figures.py DIR (DIR: an existing results directory), got %s" % argv[1:])
        return 1
    out, failed, written = argv[1], [], []

    def attempt(what, fn, default=None):
        """fn() or, on error, default after a note; every failure makes the exit status 1."""
        try:
            return fn()
        except Exception as e:  # one bad file or figure must not stop the others
            note("%s failed: %s: %s" % (what, type(e).__name__, e))
            failed.append(what)
            plt.close("all")
            return default

    scen, wall = attempt("reading summary.json", lambda: load_summary(out),
                         ("unknown scenario", None))
    ce, tr, tubes = (attempt("reading " + f, lambda f=f: read_csv(os.path.join(out, f)))
                     for f in ("trajectories_ce.csv", "trajectories_tube.csv", "tubes.csv"))
    series = [c for c in (("certainty-equivalent MPC", "tab:blue", ce),
                          ("tube MPC", "tab:orange", tr)) if c[2] is not None]
    jobs = [("fig2_ce.png", "trajectories_ce.csv", ce is not None,
             lambda: fig2_ce(out, ce, scen, wall, written)),
            ("fig3_initial_tube.png", "tubes.csv", tubes is not None,
             lambda: fig3_initial(out, tubes, scen, wall, written)),
            ("fig4_tube_mpc.png", "trajectories_tube.csv or tubes.csv",
             tr is not None or tubes is not None,
             lambda: fig4_tube(out, tr, tubes, scen, wall, written)),
            ("x1_wall.png", "a trajectories_*.csv", bool(series),
             lambda: x1_wall(out, series, scen, wall, written))]
    for name, needs, possible, draw in jobs:
        if possible:
            attempt(name, draw)
        else:
            note("skipping %s (needs %s)" % (name, needs))
    if not written and not failed:
        note("nothing to draw in %s" % out)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
