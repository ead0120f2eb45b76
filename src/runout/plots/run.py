"""Figures of one or more runs: motion, thicknesses, energies."""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = {"general": "tab:blue", "coulomb": "tab:red", "voellmy": "tab:green"}
ENERGY_LABELS = {
    "Ep": "$E_p$ potential",
    "Ek": "$E_k$ kinetic",
    "Egt": "$E_{gt}$ granular temperature",
    "Ecoll": "$E_{coll}$ collisions (V-M: turbulence)",
    "Efr": "$E_{fr}$ friction",
}


def _style(ax, xlabel, ylabel, title=None):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)


def _label(res):
    return res.label + (f" (Mbar = {res.summary['Mbar_kg_per_m']:.3g} kg/m)" if res.model == "voellmy" else "")


def plot_motion(results: Sequence, path: FsPath, title: str) -> FsPath:
    """``v(t)`` and ``x(t)`` of every model, and ``v(x)``."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for res in results:
        c = COLORS.get(res.model)
        axes[0].plot(res.t, res.v, color=c, label=_label(res))
        axes[1].plot(res.t, res.x, color=c, label=_label(res))
        axes[2].plot(res.x, res.v, color=c, label=_label(res))
    _style(axes[0], "time t [s]", "speed v [m/s]", "v(t)")
    _style(axes[1], "time t [s]", "centroid travel x [m]", "x(t)")
    _style(axes[2], "centroid travel x [m]", "speed v [m/s]", "v(x)")
    axes[0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_thickness(res, path: FsPath, title: str) -> FsPath:
    """Block and shear-zone thicknesses and total height against travel (G-M)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(res.x, res.s_b, label="block $s^b$")
    ax.plot(res.x, res.s_s, label="shear zone $s^s$")
    ax.plot(res.x, res.H, "k--", label="total height H")
    _style(ax, "centroid travel x [m]", "thickness [m]", title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_energies(res, path: FsPath, title: str) -> FsPath:
    """Energy terms against time, with their sum."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    total = 0
    for key, label in ENERGY_LABELS.items():
        ax.plot(res.t, res.series[key] / 1e9, label=label)
        total = total + res.series[key]
    ax.plot(res.t, total / 1e9, "k--", label="sum")
    _style(ax, "time t [s]", "energy [GJ]", title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
