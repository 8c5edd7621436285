#!/usr/bin/env bash
# Side-by-side DEM throughput: granbub vs LIGGGHTS 3.8.0 (and LAMMPS) on the same settled bed.
#
# usage: bench/compare.sh [20k] [100k]        (default: 20k 100k)
# env:   STEPS   timed steps per code (default 2000)
#        WARM    untimed steps before the timed run, peers only (default 500; granbub does its own warm-up)
#        NP      MPI ranks for the peers = --threads for granbub (default 2)
#        LAMMPS  1 = also run LAMMPS (default 1), 0 = skip
#        GRANBUB path of the granbub binary (default target/release/granbub)
#        GRANBUB_ARGS extra arguments for 'granbub bench dem' (default none)
#        KEEP    1 = keep the temporary directory with logs (default 0)
#        ROUNDS  times each code runs on each bed (default 1); the order of the codes rotates from
#                round to round, and the summary gives each code's median and the median of the
#                per-round ratios: on a shared virtual machine whose speed drifts by 10-30 % within
#                minutes, codes timed in turns see the same machine
#        BED_DIR where beds are kept and made (default bench/data)
#
# Beds (TAG = 20k, 100k, ...: the particle count with k = 1000): $BED_DIR/bed_TAG.data, else
# $BED_DIR/bed_TAG.data.gz, else bench/peers/data/bed_TAG.data.gz (the 20k bed LAMMPS settled, shipped);
# else the bed is made once with `granbub bench bed --particles N --out $BED_DIR/bed_TAG.data`.
# The LIGGGHTS container mesh box_TAG.stl: $BED_DIR, then bench/peers/data, else it is written by
# bench/peers/liggghts/make_box_stl.py from the bed's box (W = xhi - 1 mm, T = yhi - 1 mm, H = zhi - 3 mm).
# Peers run the vibrated bed (A = 1 mm, f = 10 Hz, dt = 0.1/6500 s); throughput = N * steps / loop time of
# the timed run ("Loop time of X on P procs for S steps with N atoms", the last one in the log).
# Exits non-zero when granbub is missing or its bench fails (the peer numbers are still printed).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PEERS="$HERE/peers"
STEPS="${STEPS:-2000}"
WARM="${WARM:-500}"
NP="${NP:-2}"
LAMMPS="${LAMMPS:-1}"
GRANBUB="${GRANBUB:-$ROOT/target/release/granbub}"
GRANBUB_ARGS="${GRANBUB_ARGS:-}"
KEEP="${KEEP:-0}"
ROUNDS="${ROUNDS:-1}"
BED_DIR="${BED_DIR:-$HERE/data}"
SIZES=("$@")
[ ${#SIZES[@]} -eq 0 ] && SIZES=(20k 100k)

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
MPIRUN=(mpirun -np "$NP")
[ "$(id -u)" = 0 ] && MPIRUN=(mpirun --allow-run-as-root -np "$NP")

TMP="$(mktemp -d "${TMPDIR:-/tmp}/granbub-compare.XXXXXX")"
cleanup() { if [ "$KEEP" = 1 ]; then echo "logs kept in $TMP"; else rm -rf "$TMP"; fi; }
trap cleanup EXIT
RESULTS="$TMP/results.tsv"        # code tag N steps wall_s pss status round
: > "$RESULTS"

find_input() {   # find_input FILE -> path or empty
    local f
    for f in "$BED_DIR/$1" "$PEERS/data/$1"; do
        if [ -f "$f" ]; then echo "$f"; return 0; fi
    done
    return 0
}

# bed_file TAG -> path of an uncompressed data file of that bed (found, unpacked or made)
bed_file() {
    local tag="$1" gz n
    if [ -f "$BED_DIR/bed_$tag.data" ]; then echo "$BED_DIR/bed_$tag.data"; return 0; fi
    gz="$(find_input "bed_$tag.data.gz")"
    if [ -n "$gz" ]; then zcat "$gz" > "$TMP/bed_$tag.data"; echo "$TMP/bed_$tag.data"; return 0; fi
    case "$tag" in
        *k) n=$(( ${tag%k} * 1000 )) ;;
        *) n="$tag" ;;
    esac
    if ! [[ "$n" =~ ^[0-9]+$ ]]; then
        echo "bed size '$tag': expected a particle count such as 20k or 100000" >&2
        return 2
    fi
    if [ ! -x "$GRANBUB" ]; then
        echo "no bed_$tag.data in $BED_DIR and no granbub to make it: $GRANBUB (cargo build --release)" >&2
        return 2
    fi
    mkdir -p "$BED_DIR"
    echo "  making bed_$tag.data: $GRANBUB bench bed --particles $n --threads $NP --out $BED_DIR/bed_$tag.data" >&2
    "$GRANBUB" bench bed --particles "$n" --threads "$NP" --out "$BED_DIR/bed_$tag.data" >&2 || return 2
    echo "$BED_DIR/bed_$tag.data"
}

# stl_file TAG BED -> path of the LIGGGHTS container mesh for that bed (found or written)
stl_file() {
    local tag="$1" bed="$2" f
    f="$(find_input "box_$tag.stl")"
    if [ -n "$f" ]; then echo "$f"; return 0; fi
    mkdir -p "$BED_DIR"
    # LAMMPS axes, z up: the bed's box is the container plus 1 mm on the sides and 2 mm below
    read -r W T H < <(awk '$3 == "xlo" {w = $2 - 0.001} $3 == "ylo" {t = $2 - 0.001} $3 == "zlo" {h = $2 - 0.003}
        /^Atoms/ {exit} END {printf "%.9g %.9g %.9g\n", w, t, h}' "$bed")
    python3 "$PEERS/liggghts/make_box_stl.py" "$W" "$T" "$H" "$BED_DIR/box_$tag.stl" >&2 || return 2
    echo "$BED_DIR/box_$tag.stl"
}

# "Loop time of X on P procs for S steps with N atoms" (last one) -> "X S N"
loop_time() {
    grep -E "^Loop time of [0-9.eE+-]+ on [0-9]+ procs for [0-9]+ steps with [0-9]+ atoms" "$1" | tail -1 |
        sed -E 's/^Loop time of ([0-9.eE+-]+) on [0-9]+ procs for ([0-9]+) steps with ([0-9]+) atoms.*/\1 \2 \3/'
}

record_peer() {  # record_peer CODE TAG LOG ROUND
    local lt
    lt="$(loop_time "$3" || true)"
    if [ -z "$lt" ]; then
        echo "  $1: no 'Loop time' line in $3" >&2
        printf '%s\t%s\t-\t-\t-\t-\tfailed\t%s\n' "$1" "$2" "$4" >> "$RESULTS"
        return 0
    fi
    read -r wall steps natoms <<< "$lt"
    python3 -c 'import sys; w,s,n=float(sys.argv[1]),int(sys.argv[2]),int(sys.argv[3]); print("%s\t%s\t%d\t%d\t%.6g\t%.6g\tok\t%s" % (sys.argv[4], sys.argv[5], n, s, w, n*s/w, sys.argv[6]))' \
        "$wall" "$steps" "$natoms" "$1" "$2" "$4" >> "$RESULTS"
}

run_liggghts() {
    local log="$TMP/liggghts_${TAG}_$ROUND.log"
    echo "  LIGGGHTS ($NP ranks) ..."
    ( cd "$TMP" && "${MPIRUN[@]}" liggghts -in "$PEERS/liggghts/in.liggghts" -var data "$BED" -var stl "$STL" \
        -var vib 1 -var warm "$WARM" -var steps "$STEPS" -log "$log" \
        > "$TMP/liggghts_${TAG}_$ROUND.out" 2>&1 ) || echo "  LIGGGHTS exited non-zero (see $TMP/liggghts_${TAG}_$ROUND.out)" >&2
    record_peer LIGGGHTS "$TAG" "$log" "$ROUND"
}

run_lammps() {
    local log="$TMP/lammps_${TAG}_$ROUND.log"
    echo "  LAMMPS ($NP ranks) ..."
    ( cd "$PEERS" && "${MPIRUN[@]}" lmp -in in.run_data.lmp -var data "$BED" -var mode vib \
        -var warm "$WARM" -var steps "$STEPS" -log "$log" \
        > "$TMP/lammps_${TAG}_$ROUND.out" 2>&1 ) || echo "  LAMMPS exited non-zero (see $TMP/lammps_${TAG}_$ROUND.out)" >&2
    record_peer LAMMPS "$TAG" "$log" "$ROUND"
}

run_granbub() {
    local out="$TMP/granbub_${TAG}_$ROUND.json"
    echo "  granbub ($NP threads) ..."
    if [ ! -x "$GRANBUB" ]; then
        echo "  granbub missing: $GRANBUB (build it with: cargo build --release)" >&2
        printf 'granbub\t%s\t-\t-\t-\t-\tmissing\t%s\n' "$TAG" "$ROUND" >> "$RESULTS"
        GB_FAILED=1
    # shellcheck disable=SC2086
    elif "$GRANBUB" bench dem --bed "$BED" --steps "$STEPS" --threads "$NP" --json $GRANBUB_ARGS \
            > "$out" 2> "$out.err" &&
         python3 - "$out" "$TAG" "$ROUND" >> "$RESULTS" <<'EOF'
import json, sys
text = open(sys.argv[1]).read()
obj = json.loads(text[text.index("{"):text.rindex("}") + 1])      # tolerate log lines around the object
n, s, w = int(obj["particles"]), int(obj["steps"]), float(obj["wall_seconds"])
pss = float(obj.get("particle_steps_per_second", n * s / w))
print("granbub\t%s\t%d\t%d\t%.6g\t%.6g\tok\t%s" % (sys.argv[2], n, s, w, pss, sys.argv[3]))
extra = {k: obj[k] for k in ("threads", "kernels", "neighbours_per_particle", "bytes_per_particle") if k in obj}
open(sys.argv[1] + ".extra", "w").write("granbub %s: %s\n" % (sys.argv[2], json.dumps(extra)))
EOF
    then :
    else
        echo "  granbub bench failed; stderr tail:" >&2
        tail -5 "$out.err" >&2 || true
        printf 'granbub\t%s\t-\t-\t-\t-\tfailed\t%s\n' "$TAG" "$ROUND" >> "$RESULTS"
        GB_FAILED=1
    fi
}

GB_FAILED=0
echo "CPU: $(lscpu | sed -n 's/^Model name:[[:space:]]*//p' | head -1), $(nproc) cores visible; load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "steps = $STEPS (peers: + $WARM untimed warm-up steps), ranks/threads = $NP, vibrated bed"

for TAG in "${SIZES[@]}"; do
    BED="$(bed_file "$TAG")" || exit 2
    STL="$(stl_file "$TAG" "$BED")" || exit 2
    echo "== $TAG: $BED (mesh $STL)"

    for ((ROUND = 1; ROUND <= ROUNDS; ROUND++)); do
        ORDER=(liggghts lammps granbub)
        for ((k = 1; k < ROUND; k++)); do ORDER=("${ORDER[@]:1}" "${ORDER[0]}"); done
        if [ "$ROUNDS" -gt 1 ]; then echo "  round $ROUND of $ROUNDS: ${ORDER[*]}"; fi
        for CODE in "${ORDER[@]}"; do
            case "$CODE" in
                liggghts) run_liggghts ;;
                lammps) if [ "$LAMMPS" = 1 ]; then run_lammps; fi ;;
                granbub) run_granbub ;;
            esac
        done
    done
done

echo
python3 - "$RESULTS" <<'EOF'
import sys
from statistics import median
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
multi = len({r[7] for r in rows}) > 1
print("%-9s %5s %5s %8s %6s %9s %14s  %s" % ("code", "bed", "round", "N", "steps", "wall s", "particle-st/s", "granbub / best peer"))
best, natoms = {}, {}     # best peer of each (bed, round)
for code, tag, n, s, w, pss, status, rnd in rows:
    if code != "granbub" and status == "ok":
        best[tag, rnd] = max(best.get((tag, rnd), 0.0), float(pss))
        natoms[tag] = n
ratios = {}
for code, tag, n, s, w, pss, status, rnd in rows:
    if status != "ok":
        print("%-9s %5s %5s %8s %6s %9s %14s  %s" % (code, tag, rnd, "-", "-", "-", "-", status))
        continue
    ratio = ""
    if code == "granbub":
        if (tag, rnd) in best:
            r = float(pss) / best[tag, rnd]
            ratios.setdefault(tag, []).append(r)
            ratio = "%.2f" % r
        else:
            ratio = "(no peer)"
        if tag in natoms and natoms[tag] != n:
            ratio += "  (WARNING: granbub N %s != peer N %s)" % (n, natoms[tag])
    print("%-9s %5s %5s %8s %6s %9.3f %14.4g  %s" % (code, tag, rnd, n, s, float(w), float(pss), ratio))
if multi:
    print()
    print("medians over the rounds:")
    for tag in dict.fromkeys(r[1] for r in rows):
        per = {}
        for code, t, n, s, w, pss, status, rnd in rows:
            if t == tag and status == "ok":
                per.setdefault(code, []).append(float(pss))
        line = ", ".join("%s %.4g" % (c, median(v)) for c, v in per.items())
        peers = [median(v) for c, v in per.items() if c != "granbub"]
        extra = ""
        if "granbub" in per and peers:
            extra = "; granbub / best peer: %.2f of the medians, %.2f median of the rounds' ratios (%s)" % (
                median(per["granbub"]) / max(peers), median(ratios.get(tag, [0])),
                " ".join("%.2f" % r for r in ratios.get(tag, [])))
        print("  %s: %s%s" % (tag, line, extra))
EOF
cat "$TMP"/granbub_*.json.extra 2>/dev/null || true
echo "load average at end: $(cut -d' ' -f1-3 /proc/loadavg) (shared machine: compare within one run, as ratios)"
if [ "$GB_FAILED" = 1 ]; then
    echo "granbub missing or its bench failed: only peer numbers above" >&2
    exit 1
fi
