#!/usr/bin/env bash
# Side by side with the Python peer: PySPH 1.0b2's dam_break_2d against `sphval bench`, on the
# same machine in one sitting, interleaved, 1 and 2 threads, medians and ratios (issue 27,
# part 5; the recipe: ../shared/docs/measured-behaviour.md, "How to run the Python peer").
#
# PySPH lives in its own venv, and its example is not part of sphval (it is not committed
# here): install both, then make the edited copy of the example with --prepare.
#
#   python3 -m venv /tmp/pysph-venv
#   /tmp/pysph-venv/bin/pip install numpy cython mako 'setuptools<70' cyarray compyle wheel
#   /tmp/pysph-venv/bin/pip install --no-build-isolation pysph==1.0b2      # ~4 min
#   benchmarks/peer_pysph.sh --prepare /tmp/pysph-venv /tmp/pysph/db2d.py
#
# --prepare copies pysph/examples/dam_break_2d.py out of the venv's installed package and, in
# create_particles, replaces the module-level h and m with self.h and self.dx**2*ro (without
# that edit --dx does not change them). At --dx 0.01 the example has 25 153 particles, like
# sphval's dry-bed-1 at 1 mm (24.8 k).
#
# Then, from the repository root, on a quiet machine:
#
#   benchmarks/peer_pysph.sh /tmp/pysph-venv /tmp/pysph/db2d.py
#
# Each repetition runs, in this order: PySPH to LO and to HI steps on 1 thread, sphval on
# 1 thread, PySPH LO and HI with --openmp on 2 threads, sphval on 2 threads. PySPH's rate is
# particles x (HI - LO) / (t(HI) - t(LO)), t its own "Run took" time (the set-up, the first
# steps and n_damp's ramp of dt cancel); sphval's is `sphval bench`'s particle-steps/s
# (--steps SPHVAL_STEPS after its set-up). Settings (environment variables):
#   REPEAT=3  LO=50  HI=450  PYSPH_DX=0.01  SPHVAL_DX=0.001  SPHVAL_STEPS=100  THREADS="1 2"
#   SPHVAL="<repo>/.venv/bin/python -m sphval"   WORK=<a new temporary folder>
# A first PySPH run compiles its generated code (~45 s) before anything is timed.
set -euo pipefail

usage() {
    echo "usage: $0 PYSPH_VENV EXAMPLE.py | $0 --prepare PYSPH_VENV DEST.py" >&2
    exit 2
}

die() {
    echo "peer_pysph: error: $*" >&2
    exit 2
}

if [ "${1:-}" = "--prepare" ]; then
    [ $# -eq 3 ] || usage
    venv=$2 dest=$3
    [ -x "$venv/bin/python" ] || die "$venv/bin/python: no Python venv there"
    src=$("$venv/bin/python" -c 'import os, pysph.examples as e; print(os.path.join(os.path.dirname(e.__file__), "dam_break_2d.py"))') \
        || die "PySPH is not installed in $venv"
    version=$("$venv/bin/python" -c 'import pysph; print(pysph.__version__)')
    [ "$version" = "1.0b2" ] || echo "peer_pysph: warning: PySPH $version, the recipe is for 1.0b2" >&2
    n=$(grep -c 'h=h, m=m' "$src" || true)
    [ "$n" = "2" ] || die "$src: expected the two particle arrays with 'h=h, m=m', found $n"
    mkdir -p "$(dirname "$dest")"
    sed 's/h=h, m=m/h=self.h, m=self.dx**2*ro/' "$src" > "$dest"
    echo "wrote $dest from $src (PySPH $version): h=self.h, m=self.dx**2*ro in create_particles"
    exit 0
fi

[ $# -eq 2 ] || usage
venv=$1 example=$2
repo=$(cd "$(dirname "$0")/.." && pwd)
[ -x "$venv/bin/python" ] || die "$venv/bin/python: no Python venv there"
[ -f "$example" ] || die "$example: no such file; make it with: $0 --prepare $venv $example"
grep -q 'm=self.dx\*\*2\*ro' "$example" || die "$example: not the edited example (h=self.h, m=self.dx**2*ro); remake it with --prepare"

REPEAT=${REPEAT:-3} LO=${LO:-50} HI=${HI:-450}
PYSPH_DX=${PYSPH_DX:-0.01} SPHVAL_DX=${SPHVAL_DX:-0.001} SPHVAL_STEPS=${SPHVAL_STEPS:-100}
THREADS=${THREADS:-"1 2"}
SPHVAL=${SPHVAL:-"$repo/.venv/bin/python -m sphval"}
for v in REPEAT LO HI SPHVAL_STEPS; do
    [[ ${!v} =~ ^[1-9][0-9]*$ ]] || die "$v=${!v} is not a positive integer"
done
[ "$HI" -gt "$LO" ] || die "HI=$HI must be larger than LO=$LO"
for t in $THREADS; do [[ $t =~ ^[1-9][0-9]*$ ]] || die "THREADS: $t is not a positive integer"; done
WORK=${WORK:-$(mktemp -d)}
mkdir -p "$WORK"
results="$WORK/results.tsv"
: > "$results"

# PySPH to N steps on T threads: prints its "Run took" seconds and the particle count
pysph_run() {
    local steps=$1 threads=$2 out="$WORK/pysph-$1-$2" args=()
    [ "$threads" -gt 1 ] && args+=(--openmp)
    rm -rf "$out"
    OMP_NUM_THREADS=$threads "$venv/bin/python" "$example" --dx "$PYSPH_DX" --max-steps "$steps" \
        --disable-output -d "$out" "${args[@]}" > "$out.log" 2>&1 \
        || die "PySPH failed (log: $out.log)"
    local took total
    took=$(sed -n 's/^Run took: *\([0-9.eE+-]*\) secs.*/\1/p' "$out.log" | tail -1)
    total=$(sed -n 's/^ *Total: *\([0-9]*\).*/\1/p' "$out.log" | tail -1)
    [ -n "$took" ] && [ -n "$total" ] || die "no 'Run took' / 'Total' line in $out.log"
    echo "$took $total"
}

# sphval bench on T threads: prints particle-steps/s and the particle count
sphval_run() {
    local threads=$1 log="$WORK/sphval-$1.json"
    (cd "$repo" && NUMBA_NUM_THREADS=$threads $SPHVAL bench --dx "$SPHVAL_DX" \
        --steps "$SPHVAL_STEPS" --repeat 1 --backend numba --threads "$threads" --json) > "$log" \
        || die "sphval bench failed (output: $log)"
    python3 -c 'import json, sys; r = json.loads(open(sys.argv[1]).read().splitlines()[-1]); print(r["particle_steps_per_s"], r["n_particles"])' "$log"
}

echo "PySPH $PYSPH_DX m ($LO -> $HI steps) and sphval dry-bed-1 $SPHVAL_DX m ($SPHVAL_STEPS steps);" \
     "threads: $THREADS; $REPEAT repetitions; work folder $WORK"
# compile PySPH's generated code once per thread mode before anything is timed
for t in $THREADS; do pysph_run 1 "$t" > /dev/null; done
for rep in $(seq 1 "$REPEAT"); do
    for t in $THREADS; do
        res=$(pysph_run "$LO" "$t"); read -r t_lo n_py <<< "$res"
        res=$(pysph_run "$HI" "$t"); read -r t_hi _ <<< "$res"
        res=$(sphval_run "$t"); read -r rate_sv n_sv <<< "$res"
        rate_py=$(awk -v n="$n_py" -v a="$t_lo" -v b="$t_hi" -v lo="$LO" -v hi="$HI" \
            'BEGIN { if (b > a) print n * (hi - lo) / (b - a); else print "nan" }')
        printf '%s\t%s\tpysph\t%s\t%s\n' "$rep" "$t" "$rate_py" "$n_py" >> "$results"
        printf '%s\t%s\tsphval\t%s\t%s\n' "$rep" "$t" "$rate_sv" "$n_sv" >> "$results"
        awk -v r="$rep" -v t="$t" -v a="$t_lo" -v b="$t_hi" -v p="$rate_py" -v s="$rate_sv" \
            'BEGIN { printf "  run %s, %s thread(s): PySPH %.3g s -> %.3g s, %.2f M p-st/s; sphval %.2f M p-st/s\n", r, t, a, b, p / 1e6, s / 1e6 }'
    done
done

python3 - "$results" <<'EOF'
import statistics
import sys

rows = [line.split("\t") for line in open(sys.argv[1]).read().splitlines()]
threads = sorted({int(r[1]) for r in rows})
med = {}
print("medians, M particle-steps/s (particles: PySPH %s, sphval %s)" % (
    next(r[4] for r in rows if r[2] == "pysph"), next(r[4] for r in rows if r[2] == "sphval")))
print(f"  {'threads':>7}  {'PySPH':>8}  {'sphval':>8}  {'sphval / PySPH':>15}")
for t in threads:
    for code in ("pysph", "sphval"):
        med[code, t] = statistics.median(float(r[3]) for r in rows if r[2] == code and int(r[1]) == t)
    print(f"  {t:>7}  {med['pysph', t] / 1e6:>8.2f}  {med['sphval', t] / 1e6:>8.2f}  "
          f"{med['sphval', t] / med['pysph', t]:>15.2f}")
if len(threads) > 1:
    lo, hi = threads[0], threads[-1]
    print(f"  {hi} threads / {lo}: PySPH {med['pysph', hi] / med['pysph', lo]:.2f}x, "
          f"sphval {med['sphval', hi] / med['sphval', lo]:.2f}x")
EOF
