#!/usr/bin/env bash
# Time LIGGGHTS 3.8 (and, if installed, LAMMPS) on the shipped dense packing
# benches/data/dense7500.dump with the dense7500 contact model, on 1 and 2 MPI ranks,
# then run the workspace's own `dense_throughput` example on 1 and 2 threads (if it
# exists) and print particle-steps/s, coordination numbers and ratios side by side.
# See benches/liggghts/README.md. Run from anywhere; paths resolve from this file.
set -euo pipefail

usage() {
    cat <<'EOF'
usage: benches/liggghts/run.sh [options]

  --steps N        timed steps per timed run (two timed runs per code and rank count; default 5000)
  --warmup N       untimed warm-up steps before the timed runs (default 1000)
  --ranks "1 2"    MPI rank counts for LIGGGHTS/LAMMPS, also the thread counts for the Rust example
  --dump PATH      packing in LAMMPS dump format "id radius x y z", periodic box (default benches/data/dense7500.dump)
  --no-lammps      skip LAMMPS even if `lmp` is installed
  --no-rust        skip `cargo run --release --example dense_throughput`
  --rust-steps N   pass --steps N to the Rust example (default: the example's own default)
  --keep           keep the work directory (logs, data file) under /tmp
  -h, --help       this text

Environment: MPIRUN_ARGS (extra words for mpirun), CARGO_TARGET_DIR (honoured by cargo).
Install: apt-get install -y liggghts openmpi-bin   (optional: lammps)
EOF
}

die() { echo "run.sh: error: $*" >&2; exit 1; }

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)

STEPS=5000
WARMUP=1000
RANKS="1 2"
DUMP="$ROOT/benches/data/dense7500.dump"
WITH_LAMMPS=auto
WITH_RUST=auto
RUST_STEPS=""
KEEP=0

while [ $# -gt 0 ]; do
    case "$1" in
        --steps) [ $# -ge 2 ] || die "--steps needs a value"; STEPS=$2; shift 2 ;;
        --warmup) [ $# -ge 2 ] || die "--warmup needs a value"; WARMUP=$2; shift 2 ;;
        --ranks) [ $# -ge 2 ] || die "--ranks needs a value"; RANKS=$2; shift 2 ;;
        --dump) [ $# -ge 2 ] || die "--dump needs a value"; DUMP=$2; shift 2 ;;
        --no-lammps) WITH_LAMMPS=0; shift ;;
        --no-rust) WITH_RUST=0; shift ;;
        --rust-steps) [ $# -ge 2 ] || die "--rust-steps needs a value"; RUST_STEPS=$2; shift 2 ;;
        --keep) KEEP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument '$1'" ;;
    esac
done

is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
is_uint "$STEPS" && [ "$STEPS" -gt 0 ] || die "--steps must be a positive integer, got '$STEPS'"
is_uint "$WARMUP" || die "--warmup must be a non-negative integer, got '$WARMUP'"
[ -z "$RUST_STEPS" ] || { is_uint "$RUST_STEPS" && [ "$RUST_STEPS" -gt 0 ]; } ||
    die "--rust-steps must be a positive integer, got '$RUST_STEPS'"
[ -n "${RANKS// /}" ] || die "--ranks must list at least one rank count"
for n in $RANKS; do
    is_uint "$n" && [ "$n" -gt 0 ] || die "--ranks entries must be positive integers, got '$n'"
done
read -r FIRST_NP _ <<<"$RANKS"
case "$DUMP" in /*) ;; *) DUMP="$PWD/$DUMP" ;; esac
[ -r "$DUMP" ] || die "packing dump '$DUMP' not found or not readable"

command -v python3 >/dev/null || die "python3 is required for the dump -> data converter"
command -v liggghts >/dev/null ||
    die "'liggghts' not found in PATH. Install LIGGGHTS 3.8 and Open MPI (Debian/Ubuntu, as root):
    apt-get update && apt-get install -y liggghts openmpi-bin"
command -v mpirun >/dev/null ||
    die "'mpirun' not found in PATH. Install Open MPI: apt-get install -y openmpi-bin"
if [ "$WITH_LAMMPS" = auto ]; then
    if command -v lmp >/dev/null; then WITH_LAMMPS=1; else WITH_LAMMPS=0; fi
fi
if [ "$WITH_RUST" = auto ]; then
    if [ -f "$ROOT/examples/dense_throughput.rs" ] && command -v cargo >/dev/null; then
        WITH_RUST=1
    else
        WITH_RUST=0
    fi
fi

# Open MPI refuses to start as root without these flags; --oversubscribe lets a rank
# count above the detected slot count still run (it would then time contention).
# LAMMPS may be built with OpenMP; one thread per rank keeps ranks = cores.
MPI_BASE=(env OMP_NUM_THREADS=1 mpirun)
if mpirun --version 2>&1 | grep -qi "open mpi"; then
    [ "$(id -u)" -eq 0 ] && MPI_BASE+=(--allow-run-as-root)
    MPI_BASE+=(--oversubscribe)
fi
# shellcheck disable=SC2206  # word splitting of user-supplied extra mpirun words is intended
[ -n "${MPIRUN_ARGS:-}" ] && MPI_BASE+=($MPIRUN_ARGS)

WORK=$(mktemp -d /tmp/dem-liggghts-bench.XXXXXX)
cleanup() {
    rc=$?
    if [ "$KEEP" = 1 ] || [ $rc -ne 0 ]; then
        echo "run.sh: work directory kept: $WORK" >&2
    else
        rm -rf "$WORK"
    fi
}
trap cleanup EXIT

loadavg() { cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo "n/a"; }
CPU_MODEL=$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -1)
echo "== dense packing throughput: $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "   machine: ${CPU_MODEL:-unknown CPU}, $(getconf _NPROCESSORS_ONLN) logical CPUs; load average at start: $(loadavg)"
# MPI ranks busy-wait on each other: with other work on the cores, 2-rank figures collapse.
if awk -v l="$(cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo 0)" -v n="$(getconf _NPROCESSORS_ONLN)" \
        'BEGIN { exit !(l > 0.25 * n) }'; then
    echo "   warning: the machine is busy (1-min load average above a quarter of the CPUs);" \
         "figures, above all the multi-rank ones, will be low and noisy"
fi
echo "   packing: $DUMP"
echo "   warm-up $WARMUP steps, then 2 x $STEPS timed steps per run; ranks/threads: $RANKS"

# dump -> data file, with an independent overlap count of the input packing
CONV=$(python3 "$HERE/dump2data.py" "$DUMP" "$WORK/dense.data") || die "dump conversion failed"
echo "   converter: $CONV"
NATOMS=$(sed -n 's/.*n=\([0-9]*\).*/\1/p' <<<"$CONV")
Z_DUMP=$(sed -n 's/.* z=\([0-9.]*\).*/\1/p' <<<"$CONV")

# Parse one LIGGGHTS/LAMMPS log: sums "Loop time of T on P procs for S steps with N atoms"
# over the runs between the BENCH_TIMED_BEGIN/END markers; prints
#   atoms steps seconds particle_steps_per_s z_start z_end p_end_Pa pair_pct neigh_builds per_run_rates
parse_log() {
    awk '
    /^BENCH_TIMED_BEGIN/ { timed = 1; next }
    /^BENCH_TIMED_END/   { timed = 0; done = 1; next }
    /^Loop time of / && timed {
        t += $4; s += $9; n = $12; rates = rates sprintf("%s%.3f", (runs ? "," : ""), $12 * $9 / $4 / 1e6); runs++
    }
    # LIGGGHTS: "Pair  time (%) = 0.24 (90.7)"; LAMMPS: "Pair | min | avg | max | var | %total"
    /^Pair +time/ && timed { gsub(/[()]/, "", $NF); pair = sprintf("%.1f", $NF) }
    /^Pair +\|/ && timed { pair = sprintf("%.1f", $NF) }
    /^Neighbor list builds = / && timed { builds += $NF }
    /^BENCH_STATE/ {
        for (i = 2; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
        if (!have0) { z0 = v["z"]; have0 = 1 }
        zl = v["z"]; pl = v["p"]
    }
    END {
        if (!done || runs < 1 || t <= 0) exit 1
        printf "%d %d %.6g %.6g %s %s %s %s %d %s\n", n, s, t, n * s / t, z0, zl, pl, (pair == "" ? "n/a" : pair), builds, rates
    }' "$1"
}

RESULTS=()   # lines: label count rate_Mps z_start z_end extra
run_mpi() {  # $1 label, $2 binary, $3 input script, $4 ranks
    local label=$1 bin=$2 input=$3 np=$4 log out rec n s t rate z0 zl pl pair builds rates
    log="$WORK/log.${bin}.np${np}"
    out="$WORK/screen.${bin}.np${np}"
    echo "-- $label, $np rank(s) ..."
    if ! (cd "$WORK" && "${MPI_BASE[@]}" -np "$np" "$bin" -in "$input" -log "$log" \
            -var data dense.data -var warmup "$WARMUP" -var steps "$STEPS" >"$out" 2>&1); then
        tail -n 25 "$out" >&2
        die "$label on $np rank(s) failed (full output: $out)"
    fi
    rec=$(parse_log "$log") || { tail -n 25 "$out" >&2; die "could not parse timings from $log"; }
    read -r n s t rate z0 zl pl pair builds rates <<<"$rec"
    [ "$n" = "$NATOMS" ] || die "$label reports $n atoms, the dump has $NATOMS"
    # the step-0 contact count must reproduce the converter's independent count of the dump
    awk -v a="$z0" -v b="$Z_DUMP" 'BEGIN { exit !((a - b) ^ 2 < 1e-6) }' ||
        die "$label: Z at step 0 is $z0 but the dump gives $Z_DUMP: the packing was not read as written"
    printf '   %s steps in %s s on %s rank(s): %.3f M particle-steps/s (runs: %s M/s); pair %s %%; neighbour rebuilds %s; Z %.4f -> %.4f; p %.4g Pa\n' \
        "$s" "$t" "$np" "$(awk -v r="$rate" 'BEGIN{print r/1e6}')" "$rates" "$pair" "$builds" "$z0" "$zl" "$pl"
    RESULTS+=("$label|$np|$rate|$z0|$zl")
}

for np in $RANKS; do
    run_mpi "LIGGGHTS" liggghts "$HERE/in.liggghts_dense" "$np"
done
LIGG_VERSION=$(head -1 "$WORK/log.liggghts.np$FIRST_NP" | grep -o 'LIGGGHTS-PUBLIC [0-9.]*' || true)
echo "   LIGGGHTS version: ${LIGG_VERSION:-unknown}"
if [ "$WITH_LAMMPS" = 1 ]; then
    for np in $RANKS; do
        run_mpi "LAMMPS" lmp "$HERE/in.lammps_dense" "$np"
    done
    LMP_VERSION=$(head -1 "$WORK/log.lmp.np$FIRST_NP" | sed -n 's/^LAMMPS (\(.*\)).*/\1/p')
    echo "   LAMMPS version: ${LMP_VERSION:-unknown} (rolling model approximates epsd2, see in.lammps_dense)"
fi

RUST_FAILED=0
if [ "$WITH_RUST" = 1 ]; then
    echo "-- building the dense_throughput example (cargo build --release) ..."
    if ! (cd "$ROOT" && cargo build --release --example dense_throughput >"$WORK/cargo-build.log" 2>&1); then
        tail -n 30 "$WORK/cargo-build.log" >&2
        echo "run.sh: warning: cargo build of examples/dense_throughput failed; Rust figures skipped" >&2
        RUST_FAILED=1
    else
        for th in $RANKS; do
            args=(--threads "$th" --file "$DUMP")
            [ -n "$RUST_STEPS" ] && args+=(--steps "$RUST_STEPS")
            echo "-- cargo run --release --example dense_throughput -- ${args[*]}"
            if ! (cd "$ROOT" && cargo run --release --example dense_throughput -- "${args[@]}" \
                    >"$WORK/rust.t$th" 2>"$WORK/rust.t$th.err"); then
                tail -n 20 "$WORK/rust.t$th.err" >&2
                echo "run.sh: warning: dense_throughput --threads $th failed" >&2
                RUST_FAILED=1
                continue
            fi
            line=$(grep -E '^particle_steps_per_s=' "$WORK/rust.t$th" | tail -1 || true)
            if [ -z "$line" ]; then
                cat "$WORK/rust.t$th" >&2
                echo "run.sh: warning: no 'particle_steps_per_s=... threads=... coordination=...' line from the example" >&2
                RUST_FAILED=1
                continue
            fi
            echo "   $line"
            rate=$(sed -n 's/.*particle_steps_per_s=\([^ ]*\).*/\1/p' <<<"$line")
            z=$(sed -n 's/.*coordination=\([^ ]*\).*/\1/p' <<<"$line")
            RESULTS+=("dem-core (Rust)|$th|$rate|-|${z:--}")
        done
    fi
elif [ -f "$ROOT/examples/dense_throughput.rs" ]; then
    echo "-- Rust example skipped (--no-rust or cargo missing)"
else
    echo "-- examples/dense_throughput.rs not found: Rust figures skipped"
fi

echo
echo "== summary (load average at end: $(loadavg); Z of the input packing from the converter: $Z_DUMP)"
printf '%s\n' "${RESULTS[@]}" | awk -F'|' '
    { label[NR] = $1; cnt[NR] = $2; rate[NR] = $3; z0[NR] = $4; z1[NR] = $5
      if ($1 ~ /^LIGGGHTS/) ref[$2] = $3 }
    END {
        printf "%-22s %6s %18s %9s %9s %14s\n", "code", "ranks/", "M particle-steps/s", "Z start", "Z end", "vs LIGGGHTS"
        printf "%-22s %6s %18s %9s %9s %14s\n", "", "threads", "", "", "", "(same count)"
        for (i = 1; i <= NR; i++) {
            r = (cnt[i] in ref && ref[cnt[i]] > 0) ? sprintf("%.2f", rate[i] / ref[cnt[i]]) : "n/a"
            zs = (z0[i] == "-") ? "-" : sprintf("%.3f", z0[i]); ze = (z1[i] == "-") ? "-" : sprintf("%.3f", z1[i])
            printf "%-22s %6s %18.3f %9s %9s %14s\n", label[i], cnt[i], rate[i] / 1e6, zs, ze, r
        }
    }'
echo "particle-steps/s = particles x timed steps / loop time. Compare only figures from the same sitting."
[ "$WITH_RUST" = 1 ] && echo "dem-core row: Z is the example's own 'coordination=' figure (same definition, 2 Nc / N)."
[ "$RUST_FAILED" = 0 ] || die "the Rust example did not produce figures (see warnings above)"
