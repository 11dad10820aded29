"""The documentation's figures, from the committed learning curves (``curves.csv``) under ``benchmarks/``.

    python docs/figures/make_figures.py

writes, beside this file:

- ``does_it_help.png`` (the README and the landing page): where RLAP helps, where it does not, what the
  ``guarded`` and ``auto`` modes change;
- ``paper_comparison.png`` (``docs/results.md``): DDPG, RLAP-SOP and RLAP-MOP on the four tasks of the paper's
  comparison;
- ``algorithm_step.png`` and ``algorithm_train.png`` (``docs/algorithm.md``): one environment step and one
  gradient step of ``train()``, as implemented.

Curves: the median over seeds and the inter-quartile band of the final deterministic policy's score at each
evaluation, as the benchmark's own ``curves.png``; only the fonts and the layout differ, so that the legends read
at a documentation page's width.
"""

from __future__ import annotations

import csv
import os
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

HERE = os.path.dirname(os.path.abspath(__file__))
BENCHMARKS = os.path.join(HERE, "..", "..", "benchmarks")

plt.rcParams.update({"font.size": 14, "axes.titlesize": 15, "legend.fontsize": 15, "axes.labelsize": 15})

#: One colour and line style per curve, the same on every figure.
STYLE = {
    "DDPG": dict(color="#1f77b4", linestyle="-"),
    "TD3": dict(color="#1f77b4", linestyle="-"),
    "RLAP-SOP": dict(color="#ff7f0e", linestyle="-"),
    "RLAP-MOP": dict(color="#2ca02c", linestyle="-"),
    "RLAP-MOP, guarded": dict(color="#9467bd", linestyle="--"),
    "RLAP-MOP, auto": dict(color="#d62728", linestyle="-."),
}


def curve(folder: str, algo: str, metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Steps, median, lower and upper quartile over seeds, and the number of seeds, of one algorithm's runs."""
    by_step: dict[int, list[float]] = defaultdict(list)
    seeds = set()
    with open(os.path.join(BENCHMARKS, folder, "curves.csv")) as file:
        for row in csv.DictReader(file):
            if row["algorithm"] == algo and row[metric] != "":
                by_step[int(row["step"])].append(float(row[metric]))
                seeds.add(row["seed"])
    steps = np.array(sorted(by_step))
    values = [np.array(by_step[s]) for s in steps]
    median = np.array([np.median(v) for v in values])
    low = np.array([np.percentile(v, 25) for v in values])
    high = np.array([np.percentile(v, 75) for v in values])
    return steps, median, low, high, len(seeds)


def panel(ax, title: str, metric: str, lines: list[tuple[str, str, str]], ylabel: str) -> None:
    for label, folder, algo in lines:
        steps, median, low, high, _ = curve(folder, algo, metric)
        style = STYLE[label]
        ax.plot(steps, median, label=label, linewidth=2.2, **style)
        ax.fill_between(steps, low, high, color=style["color"], alpha=0.13, linewidth=0)
    ax.set_title(title)
    ax.set_xlabel("training steps")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def does_it_help() -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13, 5.5))
    panel(
        axes[0],
        "(a) Palpation-v2, 20 seeds",
        "SR",
        [
            ("DDPG", "v2/palpation", "ddpg"),
            ("RLAP-MOP", "v2/palpation", "rlap_mop"),
            ("RLAP-MOP, guarded", "study/confirm/palpation_v2", "rlap_mop"),
        ],
        "success rate (SR)",
    )
    panel(
        axes[1],
        "(b) cart-pole, 30 seeds",
        "ER",
        [
            ("DDPG", "v1/cartpole_paper", "ddpg"),
            ("RLAP-MOP", "v1/cartpole_paper", "rlap_mop"),
            ("RLAP-MOP, guarded", "study/confirm/cartpole_paper", "rlap_mop"),
        ],
        "episode return (ER)",
    )
    panel(
        axes[2],
        "(c) cart-pole, 30 other seeds",
        "ER",
        [
            ("DDPG", "study/fresh_400/cartpole_paper", "ddpg"),
            ("RLAP-MOP", "study/fresh_400/paper/cartpole_paper", "rlap_mop"),
            ("RLAP-MOP, auto", "study/fresh_400/phase_r/cartpole_paper", "rlap_mop"),
        ],
        "episode return (ER)",
    )
    for ax in axes:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.19), frameon=False, handlelength=2.0)
    axes[0].set_ylim(-0.03, 1.05)
    axes[1].set_ylim(0, 150)
    axes[2].set_ylim(0, 150)
    fig.suptitle("median and inter-quartile range over seeds; RLAP-MOP: the paper's algorithm", fontsize=14)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "does_it_help.png"), dpi=90)
    plt.close(fig)


def paper_comparison() -> None:
    fig, axes = plt.subplots(2, 2, figsize=(13, 9))
    tasks = [
        ("cart-pole v1, paper settings", "v1/cartpole_paper", "ER"),
        ("cart-pole v1, critic lr 2.5e-5", "v1/cartpole_critic_lr_2.5e-5", "ER"),
        ("Palpation-v1", "v1/palpation", "ER"),
        ("Palpation-v2", "v2/palpation", "SR"),
    ]
    for ax, (title, folder, metric) in zip(axes.flat, tasks):
        panel(
            ax,
            title,
            metric,
            [("DDPG", folder, "ddpg"), ("RLAP-SOP", folder, "rlap_sop"), ("RLAP-MOP", folder, "rlap_mop")],
            "episode return (ER)" if metric == "ER" else "success rate (SR)",
        )
    handles = [plt.Line2D([], [], linewidth=2.5, **STYLE[name]) for name in ("DDPG", "RLAP-SOP", "RLAP-MOP")]
    fig.legend(handles, ["DDPG", "RLAP-SOP", "RLAP-MOP"], loc="upper center", ncol=3, fontsize=14, frameon=False)
    fig.suptitle(
        "median and inter-quartile range over seeds (30 on the cart-pole, 20 on palpation)", y=0.935, fontsize=12
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(os.path.join(HERE, "paper_comparison.png"), dpi=90)
    plt.close(fig)


def box(ax, x: float, y: float, text: str, width: float, height: float, color: str = "#eef3fb") -> None:
    ax.add_patch(
        FancyBboxPatch(
            (x - width / 2, y - height / 2),
            width,
            height,
            boxstyle="round,pad=0.02,rounding_size=0.15",
            facecolor=color,
            edgecolor="#4a5a75",
            linewidth=1.4,
        )
    )
    ax.text(x, y, text, ha="center", va="center", fontsize=13)


def arrow(ax, start: tuple[float, float], end: tuple[float, float], label: str = "", dx: float = 0.15) -> None:
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=18, linewidth=1.5, color="#4a5a75"))
    if label:
        ax.text(
            (start[0] + end[0]) / 2 + dx,
            (start[1] + end[1]) / 2,
            label,
            ha="left" if dx > 0 else "right",
            va="center",
            fontsize=13,
            style="italic",
        )


def canvas(width: float, height: float, title: str):
    fig, ax = plt.subplots(figsize=(width, height))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.axis("off")
    ax.set_title(title, fontsize=15, fontweight="bold")
    return fig, ax


def algorithm_step() -> None:
    """One environment step, for each env: the decision module."""
    fig, ax = canvas(8.6, 10.4, "One environment step (for each env)")
    box(ax, 4.3, 9.75, "observation s (raw: before VecNormalize)", 5.6, 0.6)
    box(
        ax,
        4.3,
        8.65,
        "in danger? some bounded |s_i − c_i| or feature\n> danger_fraction × its half-width",
        6.6,
        0.95,
        "#fdf1e4",
    )
    box(ax, 1.25, 6.6, "no:\nthe policy's\naction µ(s)\n+ the base's\nexploration", 2.1, 2.0)
    box(
        ax,
        5.45,
        6.9,
        "yes: NSGA-II over a in [−1, 1]^d\nmaximises every planning\nobjective R_i(s, a) of the\nreward model",
        5.3,
        1.4,
    )
    box(
        ax,
        5.45,
        5.3,
        "keep the n (5) members of the\nfinal population with the\nhighest Q(s, a), non-dominated first",
        5.3,
        1.2,
    )
    box(ax, 5.45, 3.95, "plan = the one of those with the\nhighest predicted primary objective", 5.3, 0.95)
    box(
        ax,
        5.45,
        2.6,
        "guarded, or auto while the critic is\ntrusted: keep the plan only where\nQ(s, plan) > Q(s, µ(s))",
        5.3,
        1.2,
        "#f1ecf8",
    )
    box(
        ax,
        4.3,
        0.6,
        "execute; store (s, a, reward vector, s′);\na kept plan also joins the planned pairs",
        7.6,
        0.85,
        "#eaf6ea",
    )
    arrow(ax, (4.3, 9.45), (4.3, 9.13))
    arrow(ax, (2.4, 8.17), (1.5, 7.62), "no", dx=-0.12)
    arrow(ax, (5.45, 8.17), (5.45, 7.62), "yes")
    arrow(ax, (5.45, 6.2), (5.45, 5.92))
    arrow(ax, (5.45, 4.7), (5.45, 4.44))
    arrow(ax, (5.45, 3.47), (5.45, 3.22))
    arrow(ax, (5.45, 2.0), (5.45, 1.04), "rejected: µ(s) + exploration")
    arrow(ax, (0.5, 5.6), (0.5, 1.04))
    ax.text(
        1.55,
        3.4,
        "RLAP-SOP:\none GA on\nΣ w_i R_i(s, a);\nits best a\nis the plan",
        ha="center",
        va="center",
        fontsize=12,
        style="italic",
        color="#444444",
    )
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "algorithm_step.png"), dpi=100)
    plt.close(fig)


def algorithm_train() -> None:
    """One gradient step of train(), and the λ schedule."""
    fig, ax = canvas(8.6, 7.6, "One gradient step of train()")
    box(ax, 4.3, 6.95, "a uniform minibatch from the replay buffer", 6.4, 0.6)
    box(
        ax,
        4.3,
        5.85,
        "critic: the base's TD update (DDPG, TD3 or SAC)\non the scalar reward, the sum of the objectives",
        7.6,
        0.95,
    )
    box(
        ax,
        4.3,
        4.6,
        "reward model R(s, a), one output per objective:\nMSE to each objective's transformed reward\n"
        "(log r or standardised)",
        7.6,
        1.2,
    )
    box(
        ax,
        4.3,
        3.05,
        "actor: − mean Q(s, µ(s)) + λ · MSD, where\nMSD = mean ‖µ(s′) − a′‖² over the H (64) newest\n"
        "planned pairs (s′, a′); guarded or auto while\ntrusted: only pairs the critic still prefers",
        7.6,
        1.55,
        "#fdf1e4",
    )
    box(ax, 4.3, 1.75, "target networks: Polyak averaging, as the base", 6.4, 0.6)
    box(
        ax,
        4.3,
        0.55,
        "after every finished episode:  λ ← λ · (1 + msd_coef_growth),  λ₀ = msd_coef",
        8.2,
        0.6,
        "#f1ecf8",
    )
    arrow(ax, (4.3, 6.65), (4.3, 6.33))
    arrow(ax, (4.3, 5.37), (4.3, 5.2))
    arrow(ax, (4.3, 4.0), (4.3, 3.83))
    arrow(ax, (4.3, 2.27), (4.3, 2.05))
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "algorithm_train.png"), dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    does_it_help()
    paper_comparison()
    algorithm_step()
    algorithm_train()
