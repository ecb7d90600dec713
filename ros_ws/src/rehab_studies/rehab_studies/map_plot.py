"""A claim map as a PNG: per claim a panel (rows: the first axis, columns:
the second), each cell green where the claim holds, grey for a tie, red
where it fails, with its margin ± the seeds' spread; a third axis makes
small multiples — one panel per value, side by side, for every claim."""
from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

from rehab_studies.map_table import MapTable, find_cell

COLOURS = {True: "#66bb6a", "tie": "#bdbdbd", False: "#ef5350", None: "#ffffff"}


def _wrap(s: str, width: int) -> str:
    return "\n".join(textwrap.wrap(s, width)) or s


def plot_map(table: MapTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgb

    names = table["axis_names"]
    claims = list(table["summary"])
    rows = table["axes"][0]["values"]
    cols = table["axes"][1]["values"] if len(names) > 1 else [None]
    pages = table["axes"][2]["values"] if len(names) > 2 else [None]
    # panels: (claim, page); with a third axis every claim is a row of small multiples
    panels = [(c, z) for c in claims for z in pages]
    ncols = len(pages) if len(pages) > 1 else min(len(claims), 3)
    nrows = math.ceil(len(panels) / ncols)
    width, height = 3.6 * ncols + 0.6, 1.4 + (0.5 * len(rows) + 1.1) * nrows
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False)
    for k, (name, z) in enumerate(panels):
        ax = axes[k // ncols][k % ncols]
        img = [[to_rgb(COLOURS[None])] * len(cols) for _ in rows]
        for i, r in enumerate(rows):
            for j, c in enumerate(cols):
                cell = find_cell(table, *[x for x in (r, c, z) if x is not None])
                v = cell["claims"].get(name) if cell else None
                if v is None:
                    continue
                img[i][j] = to_rgb(COLOURS[v["holds"]])
                seeds = f" s{v['seeds']}" if v.get("seeds") is not None else ""
                ax.text(j, i, f"{v['margin']:+.0%}\n±{v['band']:.0%}{seeds}", ha="center", va="center", fontsize=6)
        ax.imshow(img, aspect="auto")
        ax.set_xticks(range(len(cols)), [str(c) for c in cols] if cols != [None] else [""], fontsize=7)
        ax.set_yticks(range(len(rows)), [str(r) for r in rows], fontsize=7)
        ax.set_xlabel(names[1] if len(names) > 1 else "", fontsize=7)
        ax.set_ylabel(names[0], fontsize=7)
        title = _wrap(name, 34) + f"\n[{table['summary'][name]['verdict']}]"
        if z is not None:
            title = f"{names[2]} = {z}\n" + title
        ax.set_title(title, fontsize=6.5)
    for k in range(len(panels), nrows * ncols):
        axes[k // ncols][k % ncols].axis("off")
    chars = int(width * 15)     # characters per line of the title at its font size
    title = _wrap(f"{table['study']}: claims over {' x '.join(names)} (green holds, grey tie, red fails; "
                  f"margin ± seeds' spread, sN = seeds that decided it)", chars)
    title += "\nbase: " + _wrap(json.dumps(table["base"]), chars)
    fig.suptitle(title, fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 1 - (0.16 * (title.count("\n") + 1) + 0.1) / height))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
