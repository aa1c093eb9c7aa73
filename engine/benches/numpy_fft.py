"""numpy.fft.fftn on a 128^3 float64 grid, for comparison with `fft 128^3 complex` in analysis.rs.

numpy's fftn of a real array is a full complex transform (pocketfft, one thread), the same work
as Fft3::forward. Prints the median of the timed repetitions. Run without OpenBLAS tuning
variables, e.g. `env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 numpy_fft.py`.
"""

import statistics
import sys
import time

import numpy as np

n = int(sys.argv[1]) if len(sys.argv) > 1 else 128
reps = int(sys.argv[2]) if len(sys.argv) > 2 else 20
grid = np.random.default_rng(1).standard_normal((n, n, n))
cgrid = grid.astype(np.complex128)
np.fft.fftn(grid)  # warm-up: plan caches, page faults
for name, a in (("real input", grid), ("complex input", cgrid)):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        np.fft.fftn(a)
        times.append(time.perf_counter() - t0)
    print(f"numpy {np.__version__} fftn {n}^3 {name}: median {statistics.median(times) * 1e3:.1f} ms "
          f"(min {min(times) * 1e3:.1f}, {reps} runs)")
