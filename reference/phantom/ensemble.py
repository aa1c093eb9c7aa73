#!/usr/bin/env python3
"""PHANTOM's rms Mach number and mean alpha averaged over t = 4-8 (the 17 dumps at 4, 4.25, ...,
8), one row per run, as the comparison test reads them (reference/phantom/ensemble-t4-8.csv).

    ensemble.py SWITCH:SEED:RUN_DIR ... > rows.csv

Each RUN_DIR holds the dumps (turb_NNNNN) of a run to t = 8 with dumps every 0.25 (DUMPS=0.25).
Reads the dumps with sarracen (pip install sarracen scikit-learn); cs = 1, equal masses.
"""
import sys

import numpy as np
import sarracen

print("switch,seed,mach_rms,alpha_mean")
for spec in sys.argv[1:]:
    switch, seed, run = spec.split(":")
    mach, alpha = [], []
    for k in range(17):
        t = 4.0 + 0.25 * k
        sdf = sarracen.read_phantom(f"{run}/turb_{int(round(t / 0.25)):05d}")
        assert abs(sdf.params["time"] - t) < 1e-6, (run, t, sdf.params["time"])
        v2 = sdf["vx"] ** 2 + sdf["vy"] ** 2 + sdf["vz"] ** 2
        mach.append(np.sqrt(v2.mean()))
        alpha.append(sdf["alpha"].mean())
    print(f"{switch},{seed},{np.mean(mach):.5f},{np.mean(alpha):.5f}")
