#!/usr/bin/env python3
"""Benchmark of the 3-RRR workspace integrals: one GCI+GSI over ~5e5 poses, and a 20x20 atlas, on 1 and 2 cores.

Prints the times side by side and the 2-core speed-up measured in the same run.
``--quick`` (CI): ~5e4 poses and a 4x4 atlas, a few seconds.
"""

from __future__ import annotations

import argparse
import math
import sys
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="tiny sizes for CI")
    args = parser.parse_args(argv)

    import numpy as np
    from sst_kinematics.rrr_atlas import compute_atlas, parallel_global_indices
    from sst_kinematics.rrr_design import RRRDesign
    from sst_kinematics.rrr_indices import EulerGrid, global_indices

    n2, atlas_n, atlas_grid = (24, 4, (16, 8, 16)) if args.quick else (50, 20, (24, 12, 24))
    grid = EulerGrid(2 * n2, n2, 2 * n2)
    design = RRRDesign.from_degrees(90, 90, 60, 45)

    t0 = time.perf_counter()
    ref = global_indices(design, grid)
    t_gci1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    par = parallel_global_indices(design, grid, jobs=2)
    t_gci2 = time.perf_counter() - t0
    assert math.isclose(ref.gci, par.gci, rel_tol=1e-12)

    b1, b2 = math.radians(60), math.radians(45)
    t0 = time.perf_counter()
    a1 = compute_atlas(b1, b2, n=atlas_n, grid=atlas_grid, jobs=1, progress=False)
    t_at1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    a2 = compute_atlas(b1, b2, n=atlas_n, grid=atlas_grid, jobs=2, progress=False)
    t_at2 = time.perf_counter() - t0
    assert np.array_equal(a1.values["gci"], a2.values["gci"], equal_nan=True)

    cells = atlas_n * atlas_n
    print(f"bench_rrr{' (quick)' if args.quick else ''}: 3-RRR alpha1=alpha2=90, beta1=60, beta2=45 deg")
    print(f"  GCI+GSI (W-Frobenius and 2-norm, Euler and Haar) over {grid.size} poses: "
          f"1 core {t_gci1:.2f} s ({1e6 * t_gci1 / grid.size:.2f} us/pose), 2 cores {t_gci2:.2f} s, "
          f"speed-up {t_gci1 / t_gci2:.2f}x   [GCI = {ref.gci:.4f}]")
    print(f"  atlas {atlas_n}x{atlas_n} ({cells} designs x {math.prod(atlas_grid)} poses): "
          f"1 core {t_at1:.2f} s, 2 cores {t_at2:.2f} s, speed-up {t_at1 / t_at2:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
