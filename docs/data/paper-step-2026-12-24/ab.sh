#!/bin/bash
# A/B of two binaries on the paper case, Fig. 5a point, 3300 steps from the cached bed, 2 threads,
# order alternating per round; prints one line per run: round, binary, time-loop rate, hash
A=/root/granbub-runs/granbub-9921fd9
B=${B:-/root/granbub-runs/granbub-bin5}
ROUNDS=${ROUNDS:-5}
OUT=/root/granbub-runs/ab
mkdir -p $OUT
export GRANBUB_CACHE=/root/granbub-runs/fig5-paper/bed-cache
for r in $(seq 1 $ROUNDS); do
  if [ $((r % 2)) = 1 ]; then order="A B"; else order="B A"; fi
  for x in $order; do
    bin=$A; [ $x = B ] && bin=$B
    d=$OUT/$x-$r
    rm -rf $d
    $bin run --case paper --set cluster.d_star=1.75 --set cluster.drho_star=0.5 --set time.end_time=0.05 --threads 2 --out $d > $d.log 2>&1
    python3 -c "import json; s=json.load(open('$d/summary.json')); print($r, '$x', s['steps'], '%.4e' % s['particle_steps_per_second'], s['state_hash'], '%.1f' % s['wall_seconds'])"
  done
done
