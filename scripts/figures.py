"""Draws the paper's figures from the results directory of `tubempc run`, for any model.

Usage: python3 figures.py DIR

Reads (each optional; a missing file or key skips what needs it, with a note on stderr):
  DIR/trajectories_ce.csv    run,t,x1..xn,u1..um                    (run -1 = nominal)
  DIR/trajectories_tube.csv  run,t,x1..xn,u1..um,q1..qn,Q1..Qn      (q, diag Q: active tube)
  DIR/tubes.csv              kind,run,sample,t,q1..qn,Q1..Qn        (kind: initial|published)
  DIR/summary.json           "scenario" and "model": "name", "time_unit", "states" (name, unit;
                             state i is column x{i+1}), "constraints" (rows {"text", "C", "c"}:
                             C^T x <= c), "plot_states" (a, b). n is taken from the CSV columns.
                             Without "model" (old summaries): states x1..xn, (a, b) = (0, 2), or
                             (0, 1) below 3 states, and no constraints.
Writes, printing "wrote PATH" for each:
  DIR/fig2_ce.png, DIR/fig3_initial_tube.png, DIR/fig4_tube_mpc.png
      3-D views in (t, x_a, x_b), with a plane for each constraint row that bounds x_a or x_b
      alone (rows involving other states are left out of these);
  DIR/constraints.png
      g_k(t) = C_k^T x - c_k of every recorded run of both controllers, one panel per row
      (skipped, with a note, when there are no rows).
Exit status: 0 done, 1 error, 3 matplotlib missing.
"""
import csv
import json
import math
import os
import re
import sys
from types import SimpleNamespace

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
# One colour per constraint plane in the 3-D figures (kept apart from the trajectories' colours).
PLANE_COLORS = ("tab:red", "tab:brown", "tab:pink", "tab:purple", "tab:olive", "tab:gray")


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


def state_count(*tables):
    """n: the number of consecutive x1.. (or, in tubes.csv, q1..) columns of the first table."""
    for d in tables:
        for prefix in ("x", "q"):
            n = 0
            while d is not None and "%s%d" % (prefix, n + 1) in d:
                n += 1
            if n:
                return n
    return None


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def row_text(C, c, names):
    """A row without "text" written out, e.g. "a - 2*b <= 3"."""
    terms = " + ".join({1.0: "", -1.0: "-"}.get(C[i], "%g*" % C[i]) + names[i]
                       for i in np.nonzero(C)[0])
    return "%s <= %g" % (terms.replace("+ -", "- ") or "0", c)


def scenario_tag(model, scenario):
    """What the titles name: the scenario, after its model's name unless the scenario's name
    already holds it as a word ("pendulum", "quadrotor-paper"): "cstr, hot-start"."""
    if not isinstance(model, str) or re.search(
            r"(^|[^A-Za-z0-9])%s($|[^A-Za-z0-9])" % re.escape(model), scenario):
        return scenario
    return "%s, %s" % (model, scenario)


def make_model(summary, n):
    """What the figures need from summary.json's "model", checked against the CSVs' n states:
    names, units, time_unit, plot (a, b) and rows (text, C, c, plane). Bad parts fall back to
    defaults with a note, so that one wrong key costs its feature and not the figures."""
    m = summary.get("model")
    if not isinstance(m, dict):
        note("summary.json has no \"model\" (old format): states x1..xn, no constraints drawn")
        m = {}
    states = m.get("states")
    if n is None:  # no CSV: nothing will be drawn, but keep the model consistent
        n = len(states) if isinstance(states, list) else 0
    names, units = ["x%d" % (i + 1) for i in range(n)], [""] * n
    if isinstance(states, list) and len(states) == n and all(isinstance(s, dict) for s in states):
        names = [str(s.get("name", names[i])) for i, s in enumerate(states)]
        units = [str(s.get("unit", "")) for s in states]
    elif m:
        note("model.states does not describe the %d states of the CSVs: names x1..x%d" % (n, n))
    tu = m.get("time_unit")
    tu = tu if isinstance(tu, str) else ""

    plot = (0, 2) if n >= 3 else (0, 1 if n >= 2 else 0)
    ps = m.get("plot_states")
    if (isinstance(ps, list) and len(ps) == 2 and all(isinstance(i, int) and
            not isinstance(i, bool) and 0 <= i < n for i in ps) and ps[0] != ps[1]):
        plot = tuple(ps)
    elif "plot_states" in m:
        note("model.plot_states %r is not two distinct state indices below %d: using %s"
             % (ps, n, plot))
    elif m:
        note("model has no \"plot_states\": using %s" % (plot,))

    rows, rows_3d = [], []
    cons = m.get("constraints", [])
    if m and "constraints" not in m:
        note("model has no \"constraints\": none drawn")
    if not isinstance(cons, list):
        note("model.constraints is not a list: none drawn")
        cons = []
    for k, r in enumerate(cons):
        C, c = (r.get("C"), r.get("c")) if isinstance(r, dict) else (None, None)
        if not (isinstance(C, list) and len(C) == n and all(map(is_number, C)) and is_number(c)):
            note("constraint row %d skipped: needs \"C\" (%d finite numbers) and a finite \"c\""
                 % (k + 1, n))
            continue
        C = np.array(C, dtype=float)
        nz = np.nonzero(C)[0]
        text = r["text"] if isinstance(r.get("text"), str) else row_text(C, c, names)
        # A row bounding one plotted state alone is the plane x_i = c / C_i in the 3-D view
        # (1: the x_a axis, 2: the x_b axis); any other row has no plane there.
        plane = None
        if len(nz) == 1 and nz[0] in plot:
            plane = (1 + plot.index(nz[0]), c / C[nz[0]])
            rows_3d.append(k + 1)
        rows.append(SimpleNamespace(text=text, C=C, c=float(c), nz=nz, plane=plane))
    if len(rows_3d) < len(rows):
        note("%d of %d constraint rows do not bound %s or %s alone: not drawn in 3-D"
             % (len(rows) - len(rows_3d), len(rows), names[plot[0]], names[plot[1]]))

    def label(i):
        return "%s [%s]" % (names[i], units[i]) if units[i] else names[i]
    return SimpleNamespace(
        n=n, names=names, units=units, label=label, plot=plot, rows=rows,
        t_label="t [%s]" % tu if tu else "t",
        tag=scenario_tag(m.get("name"), str(summary.get("scenario", "unknown scenario"))))


def runs(d):
    """(run id, row mask) pairs, the nominal run first."""
    r = column(d, "run")
    return [(i, r == i) for i in sorted(np.unique(r).astype(int), key=lambda v: (v != NOMINAL, v))]


def halfwidth(d, i):
    """sqrt(Q_ii) of state i (from 0)."""
    return np.sqrt(np.maximum(column(d, "Q%d" % (i + 1)), 0.0))


def tube_groups(d, kind):
    """The tubes of a kind as [((run, sample), {column: array over t})], nominal run first."""
    idx = np.nonzero(column(d, "kind") == kind)[0]
    run, sample, t = column(d, "run")[idx], column(d, "sample")[idx], column(d, "t")[idx]
    order = np.lexsort((t, sample, run, run != NOMINAL))
    idx, run, sample = idx[order], run[order], sample[order]
    cut = np.nonzero((np.diff(run) != 0) | (np.diff(sample) != 0))[0] + 1
    return [((int(run[g[0]]), int(sample[g[0]])), {k: v[idx[g]] for k, v in d.items()})
            for g in np.split(np.arange(len(idx)), cut) if len(g)]


def axes3d(title, m):
    fig = plt.figure(figsize=FIGSIZE)
    ax = fig.add_subplot(111, projection="3d")
    a, b = m.plot
    ax.set(xlabel=m.t_label, ylabel=m.label(a), zlabel=m.label(b), title=title)
    ax.view_init(elev=25, azim=-35)
    return fig, ax


def draw_planes(ax, m, handles):
    """The constraint rows with a plane, as translucent planes spanning the data's limits."""
    planes = [r for r in m.rows if r.plane]
    if not planes:
        return
    lim = [list(ax.get_xlim()), list(ax.get_ylim()), list(ax.get_zlim())]
    span = [hi - lo for lo, hi in lim]
    # Widen the state axes to take in every plane first, so that each plane spans the final box.
    for r in planes:
        i, v = r.plane
        pad = 0.05 * (abs(span[i]) or max(1.0, abs(v)))
        lim[i] = [min(lim[i][0], v - pad), max(lim[i][1], v + pad)]
    for k, r in enumerate(planes):
        i, v = r.plane
        color = PLANE_COLORS[k % len(PLANE_COLORS)]
        other = lim[3 - i]  # the plotted state the plane does not bound
        T, W = np.meshgrid(np.linspace(*lim[0], 2), np.linspace(*other, 2))
        V = np.full_like(T, v)
        ax.plot_surface(*((T, V, W) if i == 1 else (T, W, V)), color=color, alpha=0.18,
                        linewidth=0)
        handles.append(Patch(color=color, alpha=0.3, label=r.text))
    ax.set_xlim(*lim[0])
    ax.set_ylim(*lim[1])
    ax.set_zlim(*lim[2])


def draw_trajectories(ax, d, m, color, name, handles):
    """Disturbed runs thin and translucent, the nominal one thick; adds legend entries."""
    t = column(d, "t")
    xa, xb = (column(d, "x%d" % (i + 1)) for i in m.plot)
    rs = runs(d)
    dist = [r for i, r in rs if i != NOMINAL]
    for k, r in enumerate(dist):
        h, = ax.plot(t[r], xa[r], xb[r], color=color, lw=0.8, alpha=0.45)
        if k == 0:
            h.set_label("%s, disturbed (%d runs)" % (name, len(dist)))
            handles.append(h)
    for r in (r for i, r in rs if i == NOMINAL):
        h, = ax.plot(t[r], xa[r], xb[r], color="black", lw=2.6, label=name + ", nominal")
        handles.insert(0, h)


def tube_centre(tube, m):
    return tuple(column(tube, "q%d" % (i + 1)) for i in m.plot)


def draw_ellipses(ax, tube, m, color, count, alpha=0.6):
    """Axis-aligned (x_a, x_b) cross-sections of the tube at about `count` of its points
    (only diag Q is recorded)."""
    th = np.linspace(0.0, 2.0 * math.pi, 49)
    c, s = np.cos(th), np.sin(th)
    (qa, qb), (ha, hb) = tube_centre(tube, m), (halfwidth(tube, i) for i in m.plot)
    n = len(qa)
    for k in np.unique(np.r_[np.arange(0, n, max(1, n // count)), n - 1]) if n else []:
        ax.plot(np.full_like(th, tube["t"][k]), qa[k] + ha[k] * c, qb[k] + hb[k] * s,
                color=color, lw=0.8, alpha=alpha)


def save(fig, path, written, handles=None, rect=(0, 0, 1, 1)):
    if handles is not None:
        fig.axes[0].legend(handles=handles, loc="upper left", fontsize=8)
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print("wrote " + path)
    written.append(os.path.basename(path))


def fig2_ce(out, ce, m, written):
    fig, ax = axes3d("Fig. 2: certainty-equivalent MPC (%s)" % m.tag, m)
    handles = []
    draw_trajectories(ax, ce, m, "tab:blue", "CE MPC", handles)
    draw_planes(ax, m, handles)
    save(fig, os.path.join(out, "fig2_ce.png"), written, handles)


def fig3_initial(out, tubes, m, written):
    groups = tube_groups(tubes, "initial")
    if not groups:
        note("tubes.csv holds no initial tube, skipping fig3_initial_tube.png")
        return
    tube = groups[0][1]
    na, nb = (m.names[i] for i in m.plot)
    fig, ax = axes3d("Fig. 3: initial tube, projected on (t, %s, %s) (%s)" % (na, nb, m.tag), m)
    draw_ellipses(ax, tube, m, "tab:green", 40)
    h, = ax.plot(tube["t"], *tube_centre(tube, m), color="black", lw=2, label="tube centre q")
    handles = [h, Patch(color="tab:green", alpha=0.6,
                        label="cross-sections (q_%s, q_%s) +- sqrt(Q)" % (na, nb))]
    draw_planes(ax, m, handles)
    save(fig, os.path.join(out, "fig3_initial_tube.png"), written, handles)


def fig4_tube(out, tr, tubes, m, written):
    groups = tube_groups(tubes, "published") if tubes is not None else []
    groups = [g for g in groups if g[0][0] == NOMINAL] or groups
    if tubes is not None and not groups:
        note("tubes.csv holds no published tube: fig4_tube_mpc.png without tubes")
    if tr is None and not groups:
        return
    fig, ax = axes3d("Fig. 4: tube MPC closed loop (%s)" % m.tag, m)
    handles = []
    if tr is not None:
        draw_trajectories(ax, tr, m, "tab:orange", "tube MPC", handles)
    if groups:
        pick = groups[::max(1, int(math.ceil(len(groups) / 5.0)))]
        colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(pick)))
        for (_, tube), col in zip(pick, colors):
            draw_ellipses(ax, tube, m, col, 6, alpha=0.55)
            ax.plot(tube["t"], *tube_centre(tube, m), color=col, lw=1.2, ls="--")
        handles.append(Patch(color=colors[0], alpha=0.6, label="published tubes, %d of %d "
                             "(colour: sample)" % (len(pick), len(groups))))
    draw_planes(ax, m, handles)
    save(fig, os.path.join(out, "fig4_tube_mpc.png"), written, handles)


def row_value(d, r, prefix):
    """C^T v - c of row r, v the columns prefix1..prefixn (x: the state, q: the tube centre).
    Only the states the row involves are read: a NaN in another column must not spoil it."""
    g = np.full(len(column(d, "t")), -r.c)
    for i in r.nz:
        g = g + r.C[i] * column(d, "%s%d" % (prefix, i + 1))
    return g


def constraints_fig(out, series, m, written):
    """One panel per constraint row: g_k(t) = C_k^T x - c_k of every recorded run."""
    if not m.rows:
        note("no constraint rows: constraints.png skipped")
        return
    nc = len(m.rows)
    cols = 1 if nc <= 3 else 2 if nc <= 8 else 3
    nrows = -(-nc // cols)
    height = 1.4 + 2.4 * nrows
    fig, axs = plt.subplots(nrows, cols, figsize=(8 if cols == 1 else 5.5 * cols, height),
                            sharex=True, squeeze=False)
    for ax in axs.flat[nc:]:
        ax.set_visible(False)
    for k, (ax, r) in enumerate(zip(axs.flat, m.rows)):
        counts = []
        for name, color, style, d in series:
            t, gk = column(d, "t"), row_value(d, r, "x")
            rs = runs(d)
            dist = [s for i, s in rs if i != NOMINAL]
            for j, s in enumerate(dist):
                ax.plot(t[s], gk[s], color=color, lw=0.7, alpha=0.45, zorder=2,
                        label="%s, disturbed (%d runs)" % (name, len(dist)) if j == 0 else None)
            for s in (s for i, s in rs if i == NOMINAL):
                ax.plot(t[s], gk[s], color="black", ls=style, lw=2.2, zorder=3,
                        label=name + ", nominal")
                if all("q%d" % (i + 1) in d and "Q%d" % (i + 1) in d for i in r.nz):
                    # Only diag Q is recorded: sum |C_i| sqrt(Q_ii) bounds the tube's reach
                    # sqrt(C^T Q C) along C for any Q >= 0 (Cauchy-Schwarz), exact for a row
                    # with one nonzero entry.
                    half = sum(abs(r.C[i]) * halfwidth(d, i)[s] for i in r.nz)
                    centre = row_value(d, r, "q")[s]
                    ax.fill_between(t[s], centre - half, centre + half, color=color, alpha=0.25,
                                    zorder=1, label=name + ", nominal tube (bound along C)")
            hit = sum(1 for s in dist if np.any(gk[s] > 0))
            counts.append("%s %d of %d" % (name, hit, len(dist)))
        ax.axhline(0.0, color="tab:red", ls="--", lw=1.4, label="g = 0 (constraint boundary)")
        lo, hi = ax.get_ylim()
        ax.set_ylim(min(lo, 0.0), max(hi, 0.04 * (hi - lo)))
        ax.set_title("%s\n%s recorded disturbed runs cross" % (r.text, ", ".join(counts)),
                     fontsize=9)
        used = {m.units[i] for i in r.nz}
        unit = used.pop() if len(used) == 1 else ""
        ax.set_ylabel("g%d [%s]" % (k + 1, unit) if unit else "g%d" % (k + 1))
        ax.grid(alpha=0.3)
        if k + cols >= nc:  # lowest panel of its column (the grid may end short)
            ax.tick_params(labelbottom=True)
            ax.set_xlabel(m.t_label)
    handles, labels = axs.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(3, len(handles)), fontsize=8,
               handlelength=3.5)  # long enough to tell the nominal runs' styles apart
    fig.suptitle("g_k(t) = C_k^T x - c_k of every recorded run; a run crosses row k where "
                 "g_k > 0 (%s)" % m.tag, fontsize=10)
    legend_rows = -(-len(handles) // 3)
    save(fig, os.path.join(out, "constraints.png"), written,
         rect=(0, (0.15 + 0.2 * legend_rows) / height, 1, 1))


def load_summary(out):
    path = os.path.join(out, "summary.json")
    if not os.path.isfile(path):
        note("summary.json not found: no scenario name, no model, no constraints")
        return {}
    with open(path) as f:
        s = json.load(f)
    if not isinstance(s, dict):
        raise ValueError("summary.json is not a JSON object")
    return s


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

    summary = attempt("reading summary.json", lambda: load_summary(out), {})
    ce, tr, tubes = (attempt("reading " + f, lambda f=f: read_csv(os.path.join(out, f)))
                     for f in ("trajectories_ce.csv", "trajectories_tube.csv", "tubes.csv"))
    n = state_count(ce, tr, tubes)
    m = attempt("reading summary.json's model", lambda: make_model(summary, n))
    m = m or make_model({}, n)
    # (name, colour of the disturbed runs, line style of the nominal run, data)
    series = [c for c in (("CE MPC", "tab:blue", "-", ce), ("tube MPC", "tab:orange", "--", tr))
              if c[3] is not None]
    jobs = [("fig2_ce.png", "trajectories_ce.csv", ce is not None,
             lambda: fig2_ce(out, ce, m, written)),
            ("fig3_initial_tube.png", "tubes.csv", tubes is not None,
             lambda: fig3_initial(out, tubes, m, written)),
            ("fig4_tube_mpc.png", "trajectories_tube.csv or tubes.csv",
             tr is not None or tubes is not None,
             lambda: fig4_tube(out, tr, tubes, m, written)),
            ("constraints.png", "a trajectories_*.csv", bool(series),
             lambda: constraints_fig(out, series, m, written))]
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
