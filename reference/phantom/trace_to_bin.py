#!/usr/bin/env python3
"""Convert PHANTOM's forcing trace (text, written by trace_forcing.f90) to the binary format
that reynolds_engine::phantom_trace reads, keeping the records up to --tend; and PHANTOM's
energy file (.ev) to a CSV of t, ekin, rms Mach and alpha max.

    trace_to_bin.py TRACE.txt OUT.bin --tend 2.0
    trace_to_bin.py --ev RUN.ev OUT.csv --tend 2.0
"""
import argparse
import struct

import numpy as np


def trace(path, out, tend):
    words = open(path).read().split()
    i, records = 0, []
    nmodes = None
    while i < len(words):
        t, n = float(words[i]), int(words[i + 2])
        phases = np.array(words[i + 3 : i + 3 + 6 * n], dtype=np.float64)
        i += 3 + 6 * n
        nmodes = n
        if t > tend + 1e-12:
            break
        records.append((t, phases))
    with open(out, "wb") as f:
        f.write(b"RYNDPHT1")
        f.write(struct.pack("<I", nmodes))
        for t, phases in records:
            f.write(struct.pack("<d", t))
            f.write(phases.astype("<f4").tobytes())
    print(f"{len(records)} records of {nmodes} modes to t = {records[-1][0]}")


def ev(path, out, tend):
    d = np.loadtxt(path)
    d = d[d[:, 0] <= tend + 1e-12]
    # PHANTOM's energy file columns: 1 time, 2 ekin, 14 rmsmach, 19 alpha max.
    np.savetxt(out, d[:, [0, 1, 13, 18]], delimiter=",", fmt="%.10e",
               header="t,kinetic_energy,mach_rms,alpha_max", comments="")
    print(f"{len(d)} rows to t = {d[-1, 0]}")


if __name__ == "__main__":
    a = argparse.ArgumentParser()
    a.add_argument("src")
    a.add_argument("out")
    a.add_argument("--tend", type=float, default=2.0)
    a.add_argument("--ev", action="store_true")
    args = a.parse_args()
    (ev if args.ev else trace)(args.src, args.out, args.tend)
