#!/usr/bin/env python3
"""Convert PHANTOM's forcing traces (text, written by trace_forcing.f90) to what
reynolds_engine::phantom_trace reads, and PHANTOM's energy file to a CSV.

    trace_to_bin.py phases OUT.bin SWITCH=TRACE.txt ... [--tend 8]
        One seed's OU phase sequence, shared by runs of several switches with that seed (PHANTOM
        draws the same random numbers for every switch; only the times of the updates differ,
        one per step), checked identical between the traces, and for each SWITCH a schedule
        SWITCH-schedule.csv beside OUT.bin: `t,phase`, the time of each PHANTOM derivative
        evaluation that used a new entry of the sequence, and its index.
    trace_to_bin.py ev RUN.ev OUT.csv [--tend 8]
        t, kinetic_energy, mach_rms, alpha_max from PHANTOM's energy file.
"""
import argparse
import os
import struct

import numpy as np


def records(path, tend):
    """(t, update flag, phases) per evaluation up to tend."""
    words = open(path).read().split()
    i = 0
    while i < len(words):
        t, upd, n = float(words[i]), words[i + 1] == "T", int(words[i + 2])
        if i + 3 + 6 * n > len(words) or t > tend + 1e-12:
            return
        yield t, upd, np.array(words[i + 3 : i + 3 + 6 * n], dtype=np.float64)
        i += 3 + 6 * n


def phases(out, traces, tend):
    table = []
    for spec in traces:
        switch, path = spec.split("=")
        rows, used, index = [], None, 0
        for t, upd, ph in records(path, tend):
            if index == len(table):
                table.append(ph)
            # The same seed gives the same sequence whatever the switch: to the last bit.
            assert np.array_equal(table[index], ph), (switch, t, index)
            if index != used:
                rows.append((t, index))
                used = index
            if upd:
                index += 1
        with open(os.path.join(os.path.dirname(out), f"{switch}-schedule.csv"), "w") as f:
            f.write("t,phase\n")
            for t, k in rows:
                f.write(f"{t!r},{k}\n")
        print(f"{switch}: {len(rows)} changes to t = {rows[-1][0]}")
    n = len(table[0]) // 6
    with open(out, "wb") as f:
        f.write(b"RYNDOUP1")
        f.write(struct.pack("<II", n, len(table)))
        for ph in table:
            f.write(ph.astype("<f4").tobytes())
    print(f"{len(table)} phase vectors of {n} modes")


def ev(path, out, tend):
    d = np.loadtxt(path)
    d = d[d[:, 0] <= tend + 1e-12]
    # PHANTOM's energy file columns: 1 time, 2 ekin, 14 rmsmach, 19 alpha max.
    np.savetxt(out, d[:, [0, 1, 13, 18]], delimiter=",", fmt="%.10e",
               header="t,kinetic_energy,mach_rms,alpha_max", comments="")
    print(f"{len(d)} rows to t = {d[-1, 0]}")


if __name__ == "__main__":
    a = argparse.ArgumentParser()
    a.add_argument("mode", choices=["phases", "ev"])
    a.add_argument("args", nargs="+")
    a.add_argument("--tend", type=float, default=8.0)
    o = a.parse_args()
    if o.mode == "phases":
        phases(o.args[0], o.args[1:], o.tend)
    else:
        ev(o.args[0], o.args[1], o.tend)
