#!/bin/bash
# A/B of two binaries at their own default time steps on the paper case, Fig. 5a point, 0.05 s of
# simulated time from the cached bed, 2 threads, order alternating per round (A B, B A, ...).
# A: the code of 2026-12-22 (9921fd9, 0.15 T_R); B: this code (0.2 T_R).
# Prints per run: round, binary, steps, dt [s], time-loop particle-steps/s, time-loop seconds per
# simulated second, state hash.
A=${A:-/root/granbub-runs/granbub-9921fd9}
B=${B:-/root/granbub-runs/granbub-bin11}
ROUNDS=${ROUNDS:-6}
OUT=${OUT:-/root/granbub-runs/ab-dt}
mkdir -p $OUT
export GRANBUB_CACHE=/root/granbub-runs/fig5-paper/bed-cache
for r in $(seq 1 $ROUNDS); do
  if [ $((r % 2)) = 1 ]; then order="A B"; else order="B A"; fi
  for x in $order; do
    bin=$A; [ $x = B ] && bin=$B
    d=$OUT/$x-$r
    rm -rf $d
    $bin run --case paper --set cluster.d_star=1.75 --set cluster.drho_star=0.5 --set time.end_time=0.05 --threads 2 --out $d > $d.log 2>&1
    python3 -c "
import json; s=json.load(open('$d/summary.json'))
loop = s['particles'] * s['steps'] / s['particle_steps_per_second']
print($r, '$x', s['steps'], '%.4e' % s['dt'], '%.4e' % s['particle_steps_per_second'], '%.0f' % (loop / s['simulated_time']), s['state_hash'])"
  done
done
