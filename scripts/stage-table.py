#!/usr/bin/env python3
"""Markdown table of the stages of one or more `rbc run` outputs (their summary.json), for the
docs' measurement tables: `python3 scripts/stage-table.py out/a out/b ...`.

Columns: run folder, Nv, the stage's load, FIRE iterations, residual force (model units),
converged, wall time of the stage (s), and the stretching diameters or the aspiration length.
With --against REF, also each diameter's change from the same load in the REF run (µm).
With --mills, instead: the stretching runs' diameters interpolated linearly between their
stages at each force of Mills et al. 2004 (the values of observe::experiment::MILLS_2004,
mean and the ends of the ± SD bar), beside the measurement."""
import json
import sys


def load(folder):
    with open(f"{folder}/summary.json") as f:
        return json.load(f)


# Force (pN), D_A mean, lower, upper, D_T mean, lower, upper (µm): src/observe/experiment.rs.
MILLS_2004 = [
    [15.9, 9.255, 8.352, 10.097, 6.197, 5.581, 6.813],
    [19.4, 9.584, 8.701, 10.446, 6.279, 5.643, 6.915],
    [30.4, 10.528, 9.625, 11.390, 5.725, 5.130, 6.320],
    [38.0, 11.144, 10.076, 12.293, 5.438, 4.822, 5.992],
    [46.6, 11.862, 10.815, 12.970, 5.068, 4.288, 5.828],
    [67.6, 12.868, 11.883, 13.874, 4.637, 3.939, 5.356],
    [87.6, 13.771, 12.580, 14.982, 4.637, 4.001, 5.273],
    [108.6, 14.346, 12.868, 15.823, 4.596, 3.980, 5.232],
    [130.1, 15.187, 13.894, 16.624, 4.534, 3.878, 5.191],
    [151.0, 15.598, 14.428, 16.870, 4.350, 3.775, 4.986],
    [172.8, 16.070, 14.264, 17.876, 4.596, 4.083, 5.048],
    [193.0, 16.296, 14.489, 18.020, 4.391, 3.755, 4.945],
]


def interpolate(stages, force, key):
    pts = [(st["force_pN"], st[key]) for st in stages]
    for (f0, v0), (f1, v1) in zip(pts, pts[1:]):
        if f0 <= force <= f1:
            return v0 + (v1 - v0) * (force - f0) / (f1 - f0)
    return float("nan")


def mills(folders):
    runs = [load(f) for f in folders]
    head = "| F (pN) | D_A measured (µm) | " + " | ".join(f"D_A {r['cell_model']}" for r in runs) + " | D_T measured (µm) | " + " | ".join(f"D_T {r['cell_model']}" for r in runs) + " |"
    print(head)
    print("|" + " --- |" * (3 + 2 * len(runs)))
    for f, a, alo, ahi, t, tlo, thi in MILLS_2004:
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
