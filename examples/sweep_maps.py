"""Heat maps of a sweep over (alpha, h/l): Poisson's ratio or magnetic expansion, as PNG.

    rodmag sweep examples/sweep_poisson_map.toml        # or: python examples/sweep_maps.py --run
    python examples/sweep_maps.py poisson_map.sqlite [--out poisson_map.png]

Reads the SQLite store of a sweep run with ``examples/sweep_poisson_map.toml`` or
``examples/sweep_expansion_map.toml`` and draws one panel per output over the (alpha_deg,
h_over_l) grid; 'invalid' designs (the bow-tie closes, struts touch) are blank, 'failed' ones
are hatched, and the paper's cell (alpha = 60 deg, h/l = 1.5) is marked with a star.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rodmag.app.sweep import read_store, run_sweep_file

HERE = Path(__file__).resolve().parent
PANELS = {  # output -> (label, colour map)
    "poisson_ratio": ("Poisson's ratio", "coolwarm"),
    "strain_x": ("strain x (right edge / width)", "viridis"),
    "strain_y": ("strain y (top edge / height)", "viridis"),
    "peak_bending_strain": ("peak bending strain", "magma"),
}
PAPER_DESIGN = (60.0, 1.5)  # alpha_deg, h/l


def plot_map(store, out, outputs=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = read_store(store).to_dataframe()
    ok = df[df["status"] == "ok"]
    # panels for the outputs the sweep recorded and that vary (not a prescribed strain)
    outputs = [o for o in (outputs or PANELS) if o in df
               and np.ptp(ok[o].to_numpy(float)) > 1e-9 * np.nanmax(np.abs(ok[o].to_numpy(float)))]
    alphas = np.sort(df["alpha_deg"].unique())
    ratios = np.sort(df["h_over_l"].unique())
    fig, axes = plt.subplots(1, len(outputs), figsize=(4.2 * len(outputs), 3.8), squeeze=False)
    for ax, name in zip(axes[0], outputs, strict=True):
        grid = np.full((ratios.size, alphas.size), np.nan)
        failed = np.zeros_like(grid, dtype=bool)
        for _, row in df.iterrows():
            i = np.searchsorted(ratios, row["h_over_l"])
            j = np.searchsorted(alphas, row["alpha_deg"])
            if row["status"] == "ok":
                grid[i, j] = row[name]
            failed[i, j] = row["status"] == "failed"
        label, cmap = PANELS.get(name, (name, "viridis"))
        im = ax.pcolormesh(alphas, ratios, grid, cmap=cmap, shading="nearest")
        if failed.any():
            ax.contourf(alphas, ratios, failed.astype(float), levels=[0.5, 1.5], colors="none",
                        hatches=["xx"])
        ax.plot(*PAPER_DESIGN, marker="*", ms=14, mfc="gold", mec="k", ls="none",
                label="paper's cell")
        fig.colorbar(im, ax=ax, shrink=0.85)
        ax.set_title(label)
        ax.set_xlabel("alpha (deg)")
        ax.set_ylabel("h / l")
    axes[0][0].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", nargs="?", default="poisson_map.sqlite")
    ap.add_argument("--out", default=None, help="PNG (default: the store's name, .png)")
    ap.add_argument("--run", action="store_true",
                    help="run (or resume) examples/sweep_poisson_map.toml into the store first")
    args = ap.parse_args(argv)
    store = Path(args.store)
    if args.run:
        res = run_sweep_file(HERE / "sweep_poisson_map.toml", out=store, resume=store.exists())
        print(res.summary())
    out = plot_map(store, args.out or store.with_suffix(".png"))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
