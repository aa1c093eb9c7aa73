#!/usr/bin/env bash
# Build PHANTOM with the forcing trace and run the comparison box (reference/phantom/README.md).
#   run-phantom.sh build PHANTOM_DIR [mm]     build (mm: Morris & Monaghan, nalpha = 1)
#   run-phantom.sh run PHANTOM_DIR RUN_DIR SEED TMAX ALPHA ALPHAMAX BETA   (DUMPS=0.1: dump interval)
# Needs gfortran and make (Debian: apt-get install gfortran make).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
case "$1" in
build)
    src="$2"
    f="$src/src/main/forcing.f90"
    if ! grep -q trace_forcing "$f"; then
        python3 - "$f" "$here/trace_forcing.f90" <<'PY'
import sys
path, sub = sys.argv[1], open(sys.argv[2]).read()
s = open(path).read()
call = " call st_calcAccel(npart,xyzh,fxyzu)\n"
assert s.count(call) == 1, "forceit changed: insert the call by hand"
s = s.replace(call, call + " call trace_forcing(t,npart,xyzh,fxyzu,update_accel)\n")
end = s.rstrip().rfind("end module forcing")
s = s[:end] + sub + "\nend module forcing\n"
open(path, "w").write(s)
PY
    fi
    if [ "${3:-}" = mm ]; then
        sed -i 's/ integer, parameter :: nalpha = 3/ integer, parameter :: nalpha = 1/' \
            "$src/src/main/config.F90"
        # PHANTOM's make does not rebuild what depends on a changed parameter of config.F90:
        # without a clean build, objects compiled for Cullen & Dehnen stay in.
        (cd "$src" && make SETUP=turbdrive SYSTEM=gfortran clean)
    fi
    (cd "$src" && make SETUP=turbdrive SYSTEM=gfortran && make SETUP=turbdrive SYSTEM=gfortran setup)
    ;;
run)
    src="$2"; dir="$3"; seed="$4"; tmax="$5"; alpha="$6"; alphamax="$7"; beta="$8"
    mkdir -p "$dir" && cd "$dir"
    cat > turb.setup <<SETUP
 mass_unit = solarm
 dist_unit = pc
 xmin = -0.5
 xmax = 0.5
 ymin = -0.5
 ymax = 0.5
 zmin = -0.5
 zmax = 0.5
 nx = 32
 rhozero = 1.0
 cs0 = 1.0
 ilattice = 1
SETUP
    "$src/bin/phantomsetup" turb < /dev/null > setup.log
    python3 - "$seed" "$tmax" "$alpha" "$alphamax" "$beta" "${DUMPS:-0.1}" <<'PY'
import re, sys
seed, tmax, alpha, alphamax, beta, dumps = sys.argv[1:]
s = open("turb.in").read()
def put(key, value):
    global s
    s, n = re.subn(rf"^(\s*){key} =\s*\S+", rf"\g<1>{key} = {value}", s, flags=re.M)
    assert n == 1, key
for k, v in [("tmax", tmax), ("dtmax", dumps), ("nfulldump", "1"), ("alpha", alpha),
             ("alphamax", alphamax), ("beta", beta), ("stir_from_file", "F")]:
    put(k, v)
s = s.replace(" st_amplfac", "\n".join(f" {k} = {v}" for k, v in [
    ("st_spectform", 2), ("st_stirmin", 6.28), ("st_stirmax", 18.85), ("st_decay", 1.0),
    ("st_energy", 1.2e-4), ("st_dtfreq", 0.005), ("st_solweight", 1.0), ("st_seed", seed)])
    + "\n st_amplfac", 1)
open("turb.in", "w").write(s)
PY
    PHANTOM_TRACE=1 OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}" "$src/bin/phantom" turb.in > run.log
    ;;
*)
    echo "usage: run-phantom.sh build DIR [mm] | run DIR RUN_DIR SEED TMAX ALPHA ALPHAMAX BETA" >&2
    exit 2
    ;;
esac
