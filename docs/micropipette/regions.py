# Independent re-analysis of a micropipette run (pure Python, no numpy): per stage L, L/Rp, how far
# the cytoskeleton followed, and A/A0 of both networks at the cap (L - Rp/2 < s <= L) and the entrance
# (|s| <= Rp/2, r < 2 Rp), by triangle centroid, with A0 from the reference mesh (rbc mesh --nv NV -o ref.off).
# It reimplements src/observe/micropipette.rs from the trajectory, as a cross-check; prints Markdown rows.
# usage: regions.py traj ref.off observables.csv Rp mouth_y mouth_z [one]
import sys, math
traj, off, obs, Rp, my, mz = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
one = len(sys.argv) > 7
L_ = open(off).read().split('\n'); nv, nt = map(int, L_[1].split()[:2])
ref = [tuple(map(float, L_[2 + k].split())) for k in range(nv)]
tris = [tuple(map(int, L_[2 + nv + k].split()[1:4])) for k in range(nt)]
def area(a, b, c):
    u = [b[i] - a[i] for i in range(3)]; v = [c[i] - a[i] for i in range(3)]
    w = (u[1]*v[2]-u[2]*v[1], u[2]*v[0]-u[0]*v[2], u[0]*v[1]-u[1]*v[0]); return 0.5*math.sqrt(sum(x*x for x in w))
a0 = [area(ref[a], ref[b], ref[c]) for a, b, c in tris]
frames = []; lines = open(traj).read().split('\n'); i = 0
while i < len(lines):
    if lines[i].startswith('ITEM: NUMBER OF ATOMS'):
        n = int(lines[i+1]); j = i + 2
        while not lines[j].startswith('ITEM: ATOMS'): j += 1
        pos = {}
        for k in range(n):
            v = lines[j+1+k].split(); pos[int(v[0])] = (float(v[2]), float(v[3]), float(v[4]))
        frames.append(pos); i = j + 1 + n
    else: i += 1
rows = [l for l in open(obs) if not l.startswith('#')]
hdr = rows[0].strip().split(','); data = [dict(zip(hdr, map(float, r.split(',')))) for r in rows[1:]]
for pos, row in zip(frames[1:], data):
    bil = [pos[v + 1] for v in range(nv)]
    cyt = bil if one else [pos[v + 1 + nv] for v in range(nv)]
    L = max(p[0] for p in bil); mx = L - row['aspiration_length_um']; L -= mx
    Lc = max(p[0] for p in cyt) - mx
    def ratio(x, band, rmax):
        A = A0 = 0.0
        for (a, b, c), r0 in zip(tris, a0):
            g = [(x[a][k] + x[b][k] + x[c][k]) / 3 for k in range(3)]
            s = g[0] - mx; r = math.hypot(g[1] - my, g[2] - mz)
            if band[0] < s <= band[1] and r < rmax: A += area(x[a], x[b], x[c]); A0 += r0
        return A / A0 if A0 > 0 else float('nan')
    h = Rp / 2
    if L > Rp:
        cap = [ratio(x, (L - h, L), 1e9) for x in (cyt, bil)]; ent = [ratio(x, (-h, h), 2 * Rp) for x in (cyt, bil)]
    else:
        cap = ent = [float('nan')] * 2
    print(f"| {row['pressure_Pa']:.0f} | {L:.3f} | {L/Rp:.3f} | {100*Lc/L if L > 0 else float('nan'):.0f} % | {cap[0]:.3f} | {cap[1]:.3f} | {ent[0]:.3f} | {ent[1]:.3f} | {row['iterations']:.0f} |")
