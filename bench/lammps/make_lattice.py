#!/usr/bin/env python3
"""Write the settle-N initial lattice as a LAMMPS data file (atom_style sphere).

usage: make_lattice.py N OUT.data [--seed S] [--vmax V] [--zhi Z]

settle-N workload: N spheres, d = 1 mm, rho = 2650 kg/m^3, square box of side
L = 20 d sqrt(N/10000) (walls at x=0, x=L, y=0, y=L, floor z=0, open top).
Sites: simple cubic lattice, spacing s = 1.1 d, n = floor(L/s) sites per row,
n*n sites per layer, rows centred in the box (site i of a row at
x = (L - n s)/2 + (i + 0.5) s), layer k at z = (k + 0.5) s.  Sites are filled
x fastest, then y, then z; the last layer is partial.  Every coordinate is then
jittered uniformly in [-0.045 d, +0.045 d] (so no two spheres overlap and none
touches a wall), and every velocity component is uniform in [-vmax, +vmax]
(default 0.01 m/s); angular velocities are zero.

The file format (also what `write_data` produces, and what the Rust side
writes) is documented in README.md.  SI units throughout.  Python stdlib only.
"""
import argparse
import math
import random
import sys

D = 1.0e-3          # diameter, m
RHO = 2650.0        # density, kg/m^3
SPACING = 1.1 * D   # lattice spacing, m
JITTER = 0.045 * D  # max jitter per coordinate, m


def box_side(n_particles):
    return 20.0 * D * math.sqrt(n_particles / 10000.0)


def lattice(n_particles, rng):
    L = box_side(n_particles)
    n = int(math.floor(L / SPACING + 1e-9))
    if n < 1:
        raise SystemExit(f"box side {L} m is too small for one lattice site")
    x0 = 0.5 * (L - n * SPACING) + 0.5 * SPACING
    pts = []
    k = 0
    while len(pts) < n_particles:
        z = (k + 0.5) * SPACING
        for j in range(n):
            for i in range(n):
                if len(pts) == n_particles:
                    break
                pts.append((x0 + i * SPACING + rng.uniform(-JITTER, JITTER),
                            x0 + j * SPACING + rng.uniform(-JITTER, JITTER),
                            z + rng.uniform(-JITTER, JITTER)))
        k += 1
    return L, n, k, pts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("N", type=int)
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--vmax", type=float, default=0.01,
                    help="max |velocity component|, m/s (default 0.01)")
    ap.add_argument("--zhi", type=float, default=None,
                    help="box top, m (default: top layer centre + 1.1 d + 1 d)")
    a = ap.parse_args(argv)

    rng = random.Random(a.seed)
    L, n, layers, pts = lattice(a.N, rng)
    vel = [tuple(rng.uniform(-a.vmax, a.vmax) for _ in range(3)) for _ in pts]
    zhi = a.zhi if a.zhi is not None else (layers + 0.5) * SPACING + D
    assert max(p[2] for p in pts) < zhi

    with open(a.out, "w") as f:
        f.write(f"LAMMPS data file: settle-N lattice N={a.N} L={L!r} m "
                f"({n}x{n} sites/layer, {layers} layers, seed {a.seed})\n\n")
        f.write(f"{len(pts)} atoms\n")
        f.write("1 atom types\n\n")
        f.write(f"0.0 {L!r} xlo xhi\n")
        f.write(f"0.0 {L!r} ylo yhi\n")
        f.write(f"0.0 {zhi!r} zlo zhi\n\n")
        f.write("Atoms # sphere\n\n")
        for i, (x, y, z) in enumerate(pts, 1):
            f.write(f"{i} 1 {D!r} {RHO!r} {x!r} {y!r} {z!r}\n")
        f.write("\nVelocities\n\n")
        for i, (vx, vy, vz) in enumerate(vel, 1):
            f.write(f"{i} {vx!r} {vy!r} {vz!r} 0.0 0.0 0.0\n")
    print(f"wrote {a.out}: N={len(pts)} L={L:.6g} m, {n}x{n} per layer, "
          f"{layers} layers, zhi={zhi:.6g} m", file=sys.stderr)


if __name__ == "__main__":
    main()
