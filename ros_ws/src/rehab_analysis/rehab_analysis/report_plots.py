"""The report's plots (:mod:`rehab_analysis.report` embeds them): one function per PNG, each drawing
from the analysis's thinned signals (:attr:`~rehab_analysis.bag_analysis.SessionAnalysis.series`)
or saying why it cannot (the bag lacks the topic)."""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rehab_analysis.bag_analysis import TORQUE_SOURCE, SessionAnalysis
from rehab_analysis.text import SEGMENT_TITLES

__all__ = ["PLOTS", "PLOTTERS", "pyplot"]

PLOTS = ("tracking", "error", "torques", "forces", "interpolation", "modes")


def pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _joint_axes(plt: Any, joints: list[str], title: str, ylabel: str) -> tuple[Any, list[Any]]:
    fig, axes = plt.subplots(len(joints), 1, figsize=(10, 2.6 * len(joints) + 0.6), sharex=True, squeeze=False)
    fig.suptitle(title)
    for ax, j in zip(axes[:, 0], joints, strict=False):
        ax.set_ylabel(f"{j}\n{ylabel}")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    return fig, axes[:, 0]


def _plot_tracking(plt: Any, an: SessionAnalysis, joints: list[str]) -> tuple[Any, str | None]:
    tl = an.series.get("timeline")
    if tl is None:
        return None, "no /joint_states samples"
    fig, axes = _joint_axes(plt, joints, "Desired vs actual joint position", "q [rad]")
    cols = an.result["all_joints"]
    for ax, j in zip(axes, joints, strict=False):
        k = cols.index(j)
        ax.plot(tl["t"], tl["qd"][:, k], "--", lw=1.2, label="desired qd")
        ax.plot(tl["t"], tl["q"][:, k], lw=1.0, label="actual q")
        ax.legend(loc="upper right", fontsize=8)
    return fig, None


def _plot_error(plt: Any, an: SessionAnalysis, joints: list[str]) -> tuple[Any, str | None]:
    tl = an.series.get("timeline")
    if tl is None or not np.isfinite(tl["qd"]).any():
        return None, "needs /rehab/reference paired with /joint_states"
    fig, axes = _joint_axes(plt, joints, "Tracking error e = q - qd", "e [rad]")
    cols = an.result["all_joints"]
    for ax, j in zip(axes, joints, strict=False):
        k = cols.index(j)
        ax.plot(tl["t"], tl["q"][:, k] - tl["qd"][:, k], lw=0.8, color="tab:red")
        ax.axhline(0.0, color="k", lw=0.5)
    return fig, None


def _plot_torques(plt: Any, an: SessionAnalysis, joints: list[str]) -> tuple[Any, str | None]:
    tl = an.series.get("timeline")
    if tl is None:
        return None, "no /joint_states samples"
    pat = an.series.get("patient")
    inter = an.series.get("interaction")
    if not (np.isfinite(tl["tau"]).any() or np.isfinite(tl["effort"]).any()) and pat is None and inter is None:
        return None, ("no torque in the bag: /joint_states carries no effort and there is no /rehab/command, "
                      "/rehab/patient/effort or /rehab/interaction")
    fig, axes = _joint_axes(plt, joints, "Robot and patient torque", "tau [N m]")
    cols = an.result["all_joints"]
    for ax, j in zip(axes, joints, strict=False):
        k = cols.index(j)
        if np.isfinite(tl["tau"][:, k]).any():
            ax.plot(tl["t"], tl["tau"][:, k], lw=1.0, label=f"robot ({an.result['torque_source']})")
        if np.isfinite(tl["effort"][:, k]).any() and an.result["torque_source"] != TORQUE_SOURCE["applied"]:
            ax.plot(tl["t"], tl["effort"][:, k], lw=0.8, alpha=0.7, label="robot applied (/joint_states effort)")
        if pat is not None:
            ax.plot(pat["t"], pat["tau"][:, k], lw=1.0, label="patient (/rehab/patient/effort)")
        if inter is not None:
            ax.plot(inter["t"], inter["voluntary"][:, k], "--", lw=0.8, label="patient, estimated")
        ax.legend(loc="upper right", fontsize=7)
    return fig, None


def _plot_forces(plt: Any, an: SessionAnalysis, joints: list[str]) -> tuple[Any, str | None]:
    wrenches = {k.split(":", 1)[1]: v for k, v in an.series.items() if k.startswith("wrench:")}
    inter = an.series.get("interaction")
    if not wrenches and inter is None:
        return None, "needs a WrenchStamped topic (/rehab/wrench/*) or /rehab/interaction"
    n = (1 if wrenches else 0) + (1 if inter is not None else 0)
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.8 * n + 0.6), sharex=True, squeeze=False)
    fig.suptitle("Interaction forces")
    axes = list(axes[:, 0])
    if wrenches:
        ax = axes.pop(0)
        for topic, w in wrenches.items():
            ax.plot(w["t"], w["magnitude"], lw=1.0, label=f"|F| {topic}")
        ax.set_ylabel("|F| [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    if inter is not None:
        ax = axes.pop(0)
        ax.plot(inter["t"], inter["measured"], lw=1.0, label="measured F")
        ax.plot(inter["t"], inter["static"], "--", lw=1.0, label="static Fs (limb weight)")
        ax.plot(inter["t"], inter["vforce"], lw=0.8, label="|voluntary force|")
        ax.set_ylabel("force [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.axes[-1].set_xlabel("t [s]")
    return fig, None


def _plot_interpolation(plt: Any, an: SessionAnalysis, joints: list[str]) -> tuple[Any, str | None]:
    from rehab_contracts.codes import METHOD_NAMES

    tl = an.series.get("timeline")
    pstil = an.series.get("pstil")
    has_method = tl is not None and (tl["method"] >= 0).any()
    if not has_method and pstil is None:
        return None, "needs /rehab/reference (method) or /rehab/pstil (rho)"
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    fig.suptitle("Interpolation method and PSTIL rho")
    if tl is not None and has_method:
        ok = tl["method"] >= 0
        ax1.step(tl["t"][ok], tl["method"][ok], where="post", lw=1.2)
        ax1.set_yticks(list(METHOD_NAMES), [METHOD_NAMES[k] for k in METHOD_NAMES])
    else:
        ax1.text(0.5, 0.5, "no /rehab/reference in this bag", ha="center", va="center", transform=ax1.transAxes)
    ax1.set_ylabel("method")
    ax1.grid(True, alpha=0.3)
    if pstil is not None:
        ax2.plot(pstil["t"], pstil["rho_max"], lw=1.0, label="rho_max")
        ax2.set_ylim(-0.05, 1.05)
        ax2.legend(loc="upper right", fontsize=8)
    else:
        ax2.text(0.5, 0.5, "rho: no /rehab/pstil messages in this bag", ha="center", va="center",
                 transform=ax2.transAxes)
    ax2.set_ylabel("rho")
    ax2.set_xlabel("t [s]")
    ax2.grid(True, alpha=0.3)
    return fig, None


def _plot_modes(plt: Any, an: SessionAnalysis, joints: list[str]) -> tuple[Any, str | None]:
    runs = {k: v for k, v in an.label_runs.items() if v}
    if not runs:
        return None, "no segment labels (needs /rehab/command, /rehab/mode, /rehab/reference, /rehab/pstil or /rehab/safety)"
    kinds = list(runs)
    fig, ax = plt.subplots(figsize=(10, 0.7 * len(kinds) + 2.0))
    fig.suptitle("Mode timeline")
    cmap = plt.get_cmap("tab20")
    colours: dict[str, Any] = {}
    for row, kind in enumerate(kinds):
        for start, end, label in runs[kind]:
            c = colours.setdefault(label, cmap(len(colours) % 20))
            ax.barh(row, end - start, left=start, height=0.6, color=c, edgecolor="white", lw=0.5)
            if (end - start) > 0.04 * max(an.result["duration_s"], 1e-9):
                ax.text((start + end) / 2, row, label, ha="center", va="center", fontsize=7)
    ax.set_yticks(range(len(kinds)), [SEGMENT_TITLES.get(k, k) for k in kinds])
    ax.invert_yaxis()
    if len(colours) <= 16:
        from matplotlib.patches import Patch

        ax.legend(handles=[Patch(color=c, label=lab) for lab, c in colours.items()], fontsize=7,
                  loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=min(6, len(colours)), frameon=False)
    ax.set_xlabel("t [s]")
    ax.grid(True, axis="x", alpha=0.3)
    return fig, None


#: plot name -> the function that draws it: (figure, None), or (None, why it is not drawn)
PLOTTERS: dict[str, Callable[[Any, SessionAnalysis, list[str]], tuple[Any, str | None]]] = {
    "tracking": _plot_tracking,
    "error": _plot_error,
    "torques": _plot_torques,
    "forces": _plot_forces,
    "interpolation": _plot_interpolation,
    "modes": _plot_modes,
}
