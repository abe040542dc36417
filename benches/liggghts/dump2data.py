#!/usr/bin/env python3
"""Convert a LAMMPS text dump of spheres (columns id radius x y z, periodic box)
into a LAMMPS/LIGGGHTS data file for atom_style granular (LIGGGHTS) or sphere
(LAMMPS); both read Atoms lines as: id type diameter density x y z.

Also reports, from the dump alone, the solid fraction and the coordination
number Z = 2 Nc / N (pairs with centre distance <= r_i + r_j, minimum image),
so the figure LIGGGHTS' compute contact/atom gives at step 0 can be checked
against an independent count.

Usage: dump2data.py DUMP OUT.data [--density RHO]
Prints one line: n=<N> lx=.. ly=.. lz=.. phi=.. z=.. contacts=..
Exits non-zero with a message naming the bad value on malformed input.
"""
import argparse
import math
import sys


def fail(msg):
    sys.exit("dump2data.py: error: " + msg)


def read_dump(path):
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except OSError as e:
        fail("cannot read dump %r: %s" % (path, e))
    i = 0
    natoms = None
    bounds = None
    cols = None
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("ITEM: NUMBER OF ATOMS"):
            try:
                natoms = int(lines[i + 1])
            except (IndexError, ValueError):
                fail("line %d: number of atoms is not an integer" % (i + 2))
            i += 2
        elif line.startswith("ITEM: BOX BOUNDS"):
            flags = line.split()[3:]
            # A triclinic box carries tilt factors (xy xz yz): not handled here.
            if len(flags) != 3 or any(fl != "pp" for fl in flags):
                fail("box must be orthogonal and periodic in x, y, z "
                     "('ITEM: BOX BOUNDS pp pp pp'), got %r" % line)
            bounds = []
            for k in range(3):
                try:
                    lo, hi = (float(v) for v in lines[i + 1 + k].split()[:2])
                except (IndexError, ValueError):
                    fail("line %d: bad box bounds %r" % (i + 2 + k, lines[i + 1 + k] if i + 1 + k < len(lines) else ""))
                if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                    fail("box bounds in dimension %d must satisfy lo < hi, got %g %g" % (k, lo, hi))
                bounds.append((lo, hi))
            i += 4
        elif line.startswith("ITEM: ATOMS"):
            cols = line.split()[2:]
            i += 1
            break
        else:
            i += 1
    if natoms is None or bounds is None or cols is None:
        fail("%r is not a LAMMPS text dump (missing NUMBER OF ATOMS, BOX BOUNDS or ATOMS item)" % path)
    for need in ("id", "radius", "x", "y", "z"):
        if need not in cols:
            fail("dump ATOMS columns %r lack %r (need id radius x y z)" % (cols, need))
    ci = [cols.index(c) for c in ("id", "radius", "x", "y", "z")]
    atoms = []
    for k in range(natoms):
        if i + k >= len(lines):
            fail("dump declares %d atoms but has only %d atom lines" % (natoms, k))
        parts = lines[i + k].split()
        try:
            aid = int(parts[ci[0]])
            r, x, y, z = (float(parts[c]) for c in ci[1:])
        except (IndexError, ValueError):
            fail("line %d: bad atom line %r" % (i + k + 1, lines[i + k]))
        if not (math.isfinite(r) and r > 0.0):
            fail("atom id %d: radius must be positive and finite, got %r" % (aid, r))
        if not all(math.isfinite(v) for v in (x, y, z)):
            fail("atom id %d: non-finite position %r %r %r" % (aid, x, y, z))
        atoms.append((aid, r, x, y, z))
    ids = [a[0] for a in atoms]
    if len(set(ids)) != len(ids):
        fail("duplicate atom ids in dump")
    if min(ids) < 1:
        fail("atom ids must be >= 1 for a data file, got %d" % min(ids))
    return bounds, sorted(atoms)


def wrap(v, lo, hi):
    L = hi - lo
    w = lo + math.fmod(v - lo, L)
    if w < lo:
        w += L
    if w >= hi:  # fmod rounding can land exactly on hi
        w = lo
    return w


def coordination(bounds, atoms):
    """Count pairs with |d| <= r_i + r_j under minimum image, via a cell grid."""
    L = [hi - lo for lo, hi in bounds]
    rmax = max(a[1] for a in atoms)
    if 2.0 * rmax > 0.5 * min(L):
        fail("box (%g %g %g) too small for minimum image with max diameter %g" % (L[0], L[1], L[2], 2 * rmax))
    nc = [max(1, int(Lk // (2.0 * rmax))) for Lk in L]
    cells = {}
    for n, (_, r, x, y, z) in enumerate(atoms):
        c = tuple(min(nc[k], int((p - bounds[k][0]) / L[k] * nc[k])) % nc[k] for k, p in enumerate((x, y, z)))
        cells.setdefault(c, []).append(n)
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    contacts = 0
    for c, members in cells.items():
        neigh = set()
        for o in offsets:
            neigh.add(tuple((c[k] + o[k]) % nc[k] for k in range(3)))
        cand = [m for nb in neigh for m in cells.get(nb, ())]
        for i in members:
            _, ri, xi, yi, zi = atoms[i]
            for j in cand:
                if j <= i:
                    continue
                _, rj, xj, yj, zj = atoms[j]
                d2 = 0.0
                for k, dd in enumerate((xi - xj, yi - yj, zi - zj)):
                    dd -= L[k] * round(dd / L[k])
                    d2 += dd * dd
                if d2 <= (ri + rj) ** 2:
                    contacts += 1
    return contacts


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dump")
    ap.add_argument("out")
    ap.add_argument("--density", type=float, default=2650.0, help="grain density, kg/m^3 (default 2650)")
    a = ap.parse_args()
    if not (math.isfinite(a.density) and a.density > 0.0):
        fail("--density must be positive and finite, got %r" % a.density)
    bounds, atoms = read_dump(a.dump)
    atoms = [(aid, r) + tuple(wrap(p, *bounds[k]) for k, p in enumerate((x, y, z)))
             for aid, r, x, y, z in atoms]
    vol = 1.0
    for lo, hi in bounds:
        vol *= hi - lo
    vs = sum(4.0 / 3.0 * math.pi * r ** 3 for _, r, _, _, _ in atoms)
    nc = coordination(bounds, atoms)
    try:
        with open(a.out, "w") as f:
            f.write("LIGGGHTS/LAMMPS data file from %s (%d spheres, density %g)\n\n" % (a.dump, len(atoms), a.density))
            f.write("%d atoms\n1 atom types\n\n" % len(atoms))
            for (lo, hi), nm in zip(bounds, "xyz"):
                f.write("%r %r %slo %shi\n" % (lo, hi, nm, nm))
            f.write("\nAtoms\n\n")
            for aid, r, x, y, z in atoms:
                # repr: shortest text that reads back to the same double
                f.write("%d 1 %r %r %r %r %r\n" % (aid, 2.0 * r, a.density, x, y, z))
    except OSError as e:
        fail("cannot write %r: %s" % (a.out, e))
    L = [hi - lo for lo, hi in bounds]
    print("n=%d lx=%.6g ly=%.6g lz=%.6g phi=%.4f z=%.4f contacts=%d"
          % (len(atoms), L[0], L[1], L[2], vs / vol, 2.0 * nc / len(atoms), nc))


if __name__ == "__main__":
    main()
