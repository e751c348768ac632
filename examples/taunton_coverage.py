#!/usr/bin/env python3
"""Worked example of umbra's Python bindings: the Taunton study traced from Python, its coverage map and one
receiver's paths plotted with matplotlib, saved to a PNG.

    PYTHONPATH=build/python python3 examples/taunton_coverage.py --out taunton_coverage.png [--grid-spacing 4]

The scenario is scenarios/taunton/taunton.toml (a GPS L1 satellite at azimuth 135°, elevation 35° over real LiDAR
terrain and 401 buildings); --grid-spacing overrides its receiver spacing (2 m) for a quicker run.
"""
import argparse
import pathlib
import tomllib

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

import umbra

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "taunton" / "taunton.toml"))
    ap.add_argument("--out", default="taunton_coverage.png", help="PNG to write")
    ap.add_argument("--grid-spacing", type=float, help="receiver spacing [m] (default: the scenario's)")
    ap.add_argument("--near", type=float, nargs=2, default=(321960.0, 129820.0), metavar=("X", "Y"),
                    help="pick the receiver with reflected paths nearest to this point (scene CRS)")
    args = ap.parse_args()

    # 1. The scenario: from the file, or from its dict with the receiver spacing changed (same parser, same checks).
    path = pathlib.Path(args.scenario)
    if args.grid_spacing:
        with open(path, "rb") as f:
            data = tomllib.load(f)
        data["receivers"]["grid_spacing_m"] = args.grid_spacing
        scenario = umbra.scenario_from_dict(data, base_dir=path.parent, name=path.name)
    else:
        scenario = umbra.load_scenario(path)

    # 2. The scene (terrain + buildings, certified) and the scenario's receivers; trace them from its satellite.
    scene = umbra.Scene(scenario)
    rx = scene.scenario_receivers()
    result = scene.trace(rx)
    rec = result.receivers
    gain = result.coverage(rx, "path_gain_db")
    print(f"{len(rec)} receivers, {len(result.paths)} paths, line of sight at {100 * rec['los'].mean():.1f} %")

    # 3. One receiver: the one with a reflected path nearest to --near.
    has_reflection = np.zeros(len(rec), bool)
    has_reflection[np.unique(result.paths["rx"][result.paths["type"] != "LOS"])] = True
    d = np.hypot(rec["x"] - args.near[0], rec["y"] - args.near[1])
    d[~has_reflection] = np.inf
    i = int(np.argmin(d))
    paths = result.paths_of(i)
    inter = result.interactions

    # 4. Plot: the coverage map, a close-up with the receiver's paths in plan view, and its power-delay profile.
    g = rx.grid  # cols, rows, origin_x, origin_y, spacing_m
    extent = (g[2], g[2] + g[0] * g[4], g[3] - g[1] * g[4], g[3])
    finite = gain[np.isfinite(gain) & (gain > -300)]
    vmin, vmax = np.percentile(finite, [2, 98]) if finite.size else (-200, -120)
    vmin = min(vmin, vmax - 20)  # at least 20 dB, widened downwards (as coverage.png)
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.6), gridspec_kw={"width_ratios": [1.15, 1.15, 1]})
    cmap = matplotlib.colormaps["viridis"].copy()
    cmap.set_bad("0.75")
    for ax in axes[:2]:
        im = ax.imshow(gain, extent=extent, origin="upper", cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
        ax.set_xlabel("x (easting) [m]")
        ax.set_ylabel("y (northing) [m]")
        ax.ticklabel_format(useOffset=False, style="plain")
    fig.colorbar(im, ax=axes[0], label="path gain [dB]", shrink=0.85)
    axes[0].set_title(f"{scenario.name}: path gain, receivers every {g[4]:g} m")
    axes[0].plot(rec["x"][i], rec["y"][i], "r+", ms=14, mew=2)
    axes[0].tick_params(axis="x", labelrotation=30)

    ax = axes[1]
    half = 60.0
    ax.set_xlim(rec["x"][i] - half, rec["x"][i] + half)
    ax.set_ylim(rec["y"][i] - half, rec["y"][i] + half)
    colours = {"LOS": "black", "R": "tab:red", "RR": "tab:orange", "D": "tab:cyan", "RD": "tab:pink", "DR": "tab:pink"}
    for p in paths:
        rows = inter[p["first_interaction"]:p["first_interaction"] + p["n_interactions"]]
        xs = list(rows["x"]) + [rec["x"][i]]
        ys = list(rows["y"]) + [rec["y"][i]]
        # The wave arrives from the source: draw the first leg back towards it (departure direction reversed).
        az = np.radians(p["aod_az_deg"])
        lead = 25.0
        xs.insert(0, xs[0] - lead * np.sin(az))
        ys.insert(0, ys[0] - lead * np.cos(az))
        ax.plot(xs, ys, "-", color=colours.get(p["type"], "magenta"), lw=1.8,
                label=f"{p['type']}: {p['co_db']:.1f} dB")
        ax.plot(rows["x"], rows["y"], "o", color=colours.get(p["type"], "magenta"), ms=5)
    ax.plot(rec["x"][i], rec["y"][i], "r+", ms=14, mew=2)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    ax.set_title(f"receiver {i}: {len(paths)} paths (plan view)")

    ax = axes[2]
    power = 10 * np.log10(np.maximum(paths["co_re"] ** 2 + paths["co_im"] ** 2 + paths["cross_re"] ** 2 +
                                     paths["cross_im"] ** 2, 1e-300))
    ax.stem(paths["excess_delay_ns"], power, bottom=power.min() - 10)
    for p, y in zip(paths, power):
        ax.annotate(p["type"], (p["excess_delay_ns"], y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("excess delay [ns]")
    ax.set_ylabel("path power (co + cross) [dB]")
    ax.set_title(f"power-delay profile, path gain {rec['path_gain_db'][i]:.1f} dB")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
