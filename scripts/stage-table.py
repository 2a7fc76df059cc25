#!/usr/bin/env python3
"""Markdown table of the stages of one or more `rbc run` outputs (their summary.json), for the
docs' measurement tables: `python3 scripts/stage-table.py out/a out/b ...`.

Columns: run folder, Nv, the stage's load, minimiser iterations, residual force (model units),
converged, wall time of the stage (s), and the stretching diameters or the aspiration length.
With --against REF, also each diameter's change from the same load in the REF run (µm).
With --mills, instead: the stretching runs' diameters interpolated linearly between their
stages at each force of Mills et al. 2004 (the `measurement` of their summary.json: mean and
the ends of the ± SD bar), beside the measurement."""
import json
import sys


def load(folder):
    with open(f"{folder}/summary.json") as f:
        return json.load(f)


def interpolate(stages, force, key):
    pts = [(st["force_pN"], st[key]) for st in stages]
    for (f0, v0), (f1, v1) in zip(pts, pts[1:]):
        if f0 <= force <= f1:
            return v0 + (v1 - v0) * (force - f0) / (f1 - f0)
    return float("nan")


def mills(folders):
    runs = [load(f) for f in folders]
    # The measurement travels in the runs' summary.json (observe::experiment::MILLS_2004).
    measured = runs[0]["measurement"]["rows"]
    head = "| F (pN) | D_A measured (µm) | " + " | ".join(f"D_A {r['cell_model']}" for r in runs) + " | D_T measured (µm) | " + " | ".join(f"D_T {r['cell_model']}" for r in runs) + " |"
    print(head)
    print("|" + " --- |" * (3 + 2 * len(runs)))
    for f, a, alo, ahi, t, tlo, thi in measured:
        da = [f"{interpolate(r['stages'], f, 'axial_diameter_um'):.2f}" for r in runs]
        dt = [f"{interpolate(r['stages'], f, 'transverse_diameter_um'):.2f}" for r in runs]
        print(f"| {f} | {a:.2f} ± {(ahi - alo) / 2:.2f} | " + " | ".join(da) + f" | {t:.2f} ± {(thi - tlo) / 2:.2f} | " + " | ".join(dt) + " |")


def main(argv):
    if "--mills" in argv:
        return mills([a for a in argv if a != "--mills"])
    against = None
    if "--against" in argv:
        k = argv.index("--against")
        against = load(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    print("| run | Nv | load | iterations | residual (model) | converged | stage wall (s) | D_A (µm) | D_T (µm) |" + (" ΔD_A (µm) | ΔD_T (µm) |" if against else ""))
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |" + (" --- | --- |" if against else ""))
    for folder in argv:
        s = load(folder)
        for st in s["stages"]:
            row = [folder, s["nv"], st["label"], st["iterations"], f"{st['residual_force_model']:.2e}", "yes" if st["converged"] else f"**no** ({st['stop']})", f"{st['wall_s']:.0f}"]
            row += [f"{st.get('axial_diameter_um', float('nan')):.4f}", f"{st.get('transverse_diameter_um', float('nan')):.4f}"]
            if against:
                ref = next((r for r in against["stages"] if r["label"] == st["label"]), None)
                row += [f"{st['axial_diameter_um'] - ref['axial_diameter_um']:+.4f}", f"{st['transverse_diameter_um'] - ref['transverse_diameter_um']:+.4f}"] if ref else ["", ""]
            print("| " + " | ".join(str(c) for c in row) + " |")
        print(f"<!-- {folder}: {s['scene']} ({s['cell_model']}), engine {s['engine']}, wall {s['wall_s']:.0f} s, all converged: {s['converged']} -->")


if __name__ == "__main__":
    main(sys.argv[1:])
