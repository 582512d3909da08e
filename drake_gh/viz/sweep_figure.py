"""The figure of a sweep (``DIR/sweep.png``): what the varied and sampled keys do.

- one row of box plots per metric (SAE_n against the filtered reference, time
  in slip, lateral error max, distance), one box per grid case;
- with ``--sample``: the same metrics against each sampled key, one colour per
  grid case;
- when ``control.feedforward.enabled`` is varied over false and true: the
  distribution of the feedforward's SAE_n improvement, (NoFF - FF) / NoFF,
  paired by sample and by the other grid keys.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# (label, path into metrics.json)
METRICS = (
    ("SAE_n vs filtered ref", ("tracking", "SAE_n_filtered_ref")),
    ("time in slip [s]", ("time_in_slip_s",)),
    ("lateral error max [cm]", ("mpc", "lateral_error_max_m")),
    ("distance [m]", ("distance_m",)),
)
FF_KEY = "control.feedforward.enabled"


def _value(metrics, path):
    node = metrics
    for p in path:
        if not isinstance(node, dict) or p not in node:
            return None
        node = node[p]
    return float(node)


def _scaled(label, v):
    return None if v is None else (100.0 * v if "[cm]" in label else v)


def feedforward_improvements(cases, results) -> list:
    """(NoFF - FF) / NoFF of SAE_n (filtered reference) in %, one per pair of
    runs that differ only in ``control.feedforward.enabled`` (false, true)."""
    runs = {}
    for c in cases:
        if c.index not in results or results[c.index][2] is not None:
            continue
        values = dict(c.values)
        if FF_KEY not in values:
            return []
        others = tuple((k, v) for k, v in c.values if k != FF_KEY)
        sae = _value(results[c.index][0], ("tracking", "SAE_n_filtered_ref"))
        runs[(others, c.sample, values[FF_KEY].strip().lower())] = sae
    out = []
    for (others, sample, ff), sae_ff in runs.items():
        if ff != "true":
            continue
        sae_off = runs.get((others, sample, "false"))
        if sae_off and sae_ff is not None:
            out.append(100.0 * (sae_off - sae_ff) / sae_off)
    return out


def plot_sweep(cases, results, path) -> None:
    """``results``: {case index: (metrics, files, error)} of the finished runs."""
    done = [c for c in cases if c.index in results and results[c.index][2] is None]
    groups = {}
    for c in done:
        groups.setdefault(c.grid, []).append(c)
    labels = {g: (", ".join(f"{k.split('.')[-1]}={v}" for k, v in cs[0].values) or "base")
              for g, cs in groups.items()}
    sampled = [k for k, _ in done[0].sampled] if done else []
    improvements = feedforward_improvements(cases, results)
    n_rows = len(METRICS)
    n_cols = 1 + len(sampled) + (1 if improvements else 0)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(4.6 * n_cols, 2.3 * n_rows),
                             squeeze=False, constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (label, p) in enumerate(METRICS):
        ax = axes[i, 0]
        data = [[v for c in groups[g]
                 if (v := _scaled(label, _value(results[c.index][0], p))) is not None]
                for g in groups]
        if any(data):
            ax.boxplot([d if d else [np.nan] for d in data], showmeans=True)
            ax.set_xticks(range(1, len(groups) + 1), [labels[g] for g in groups],
                          rotation=20, fontsize=7, ha="right")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        for j, key in enumerate(sampled):
            ax = axes[i, 1 + j]
            for k, g in enumerate(groups):
                xs, ys = [], []
                for c in groups[g]:
                    v = _scaled(label, _value(results[c.index][0], p))
                    if v is not None:
                        xs.append(float(dict(c.sampled)[key]))
                        ys.append(v)
                ax.plot(xs, ys, "o", ms=3.5, color=colours[k % len(colours)], label=labels[g])
            ax.set_xlabel(key, fontsize=8)
            ax.grid(alpha=0.3)
            if i == 0 and j == 0:
                ax.legend(fontsize=7)
        if improvements:
            ax = axes[i, -1]
            if i == 0:
                ax.hist(improvements, bins=max(5, min(30, len(improvements) // 2)),
                        color="#2a9d8f")
                ax.set_xlabel("feedforward's SAE_n improvement (NoFF − FF)/NoFF [%]", fontsize=8)
                ax.set_ylabel("runs", fontsize=8)
                ax.grid(alpha=0.3)
            else:
                ax.axis("off")
    fig.suptitle(f"sweep: {len(done)} runs of {len(cases)}"
                 + (f", {len(cases) - len(done)} not finished or failed"
                    if len(done) < len(cases) else ""), fontsize=10)
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)
