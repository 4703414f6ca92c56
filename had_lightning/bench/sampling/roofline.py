"""The bench's picture: achieved FLOP/s of each sampler and network call against the
machine's matmul peaks (fp32, bf16), over the work of one call.

Roofline-style: the horizontal lines are what this CPU's matmul reaches at a large square
size (the ceiling); each point is a measured call, placed by its FLOPs per call (x) and
the FLOP/s it achieved (y). Small calls (one window online, a thin network) sit far
below the ceiling: their time goes to element-wise work and per-op overhead, not to
multiply-adds.
"""

from __future__ import annotations

from pathlib import Path

#: Marker per method, so the offline and online points of one method read together.
MARKERS = {"had": "o", "han_sp": "s", "agrol": "^", "agrol_mlp": "v", "avatarposer": "D"}


def roofline_points(result: dict) -> list[dict]:
    """[{label, method, gflop_per_call, gflops}] from a bench result: every method's offline
    sampler at the leading size (fast precision and fp32) and each online frontier point."""
    points = []
    entry = result.get(result.get("size", ""), {})
    for method, marker in MARKERS.items():
        cost = entry.get(method)
        if not isinstance(cost, dict):
            continue
        poses = cost["batch_windows"] * result.get("window", 196)
        per_call = cost["gflop_per_pose"] * poses
        points.append({"label": f"{method} offline {cost['precision']}", "method": method,
                       "gflop_per_call": per_call, "gflops": cost["gflops"]})
        points.append({"label": f"{method} offline fp32", "method": method,
                       "gflop_per_call": per_call, "gflops": cost["fp32_gflops"]})
        calls = max(cost["network_calls"], 1)
        points.append({"label": f"{method} one network call", "method": method,
                       "gflop_per_call": per_call / calls, "gflops": cost["gflops"]})
    for row in result.get("online_frontier", []):
        points.append({"label": f"online {row['run']} R={row['steps']} {row['backend']}", "method": "had",
                       "gflop_per_call": row["gflop_per_frame"], "gflops": row["gflops"]})
    return points


def write_roofline(result: dict, path: str | Path) -> Path:
    """Draw the figure to ``path`` (PNG) and return it."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    path = Path(path)
    points = roofline_points(result)
    fig, ax = plt.subplots(figsize=(8, 5), dpi=120)
    colors = {"offline": "tab:blue", "one network": "tab:green", "online": "tab:red"}
    for p in points:
        kind = "online" if p["label"].startswith("online") else "one network" if "network call" in p["label"] else "offline"
        ax.scatter(p["gflop_per_call"], p["gflops"], marker=MARKERS.get(p["method"], "o"), color=colors[kind],
                   alpha=0.45 if "fp32" in p["label"] else 0.9, s=28)
    for kind, color in colors.items():
        ax.scatter([], [], color=color, label=kind)
    for method, marker in MARKERS.items():
        ax.scatter([], [], marker=marker, color="k", label=method)
    ax.set_xscale("log")
    ax.set_yscale("log")
    left = min((p["gflop_per_call"] for p in points), default=1e-3)
    for dtype, peak in result.get("peak_gflops_by_dtype", {}).items():  # the ceilings, labelled at the left
        ax.axhline(peak, ls="--", lw=1, color="k" if dtype == "bf16" else "grey")
        ax.text(left, peak * 1.08, f"matmul peak {dtype}: {peak:.0f} GFLOP/s", fontsize=8,
                color="k" if dtype == "bf16" else "grey")
    ax.set_xlabel("work of one call (GFLOP)")
    ax.set_ylabel("achieved GFLOP/s")
    threads = result.get("machine", {}).get("threads")
    ax.set_title(f"Achieved FLOP/s against this CPU's matmul peak (offline: {threads} thread(s); online: 1)", fontsize=10)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
