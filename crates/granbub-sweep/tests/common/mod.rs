//! Shared helpers: a stand-in for `granbub run` (a bash script writing a summary.json) so that
//! the pool, resume, failure and collect logic is tested without the simulator.
#![allow(dead_code)]

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// A stand-in runner: `SCRIPT run CASE --out DIR [--threads T]`. It appends the point name to
/// `SWEEP/runs.log`; fails with `error: injected failure` when `SWEEP/fail-when` holds the
/// point's name; sleeps 30 s when `SWEEP/slow` exists (to be interrupted); when
/// `SWEEP/checkpointing` exists, writes its pid to `RUN/pid`, waits for a signal and takes 3 s
/// to write `RUN/checkpoint` (a second SIGINT/SIGTERM ends it at once without); otherwise writes a
/// summary.json whose regime follows (d*, Δρ*): Δρ* < 1 rising bubble, d* > 1 and Δρ* ≤ 1.5
/// stagnant cone, else sinking droplet.
pub fn fake_runner(dir: &Path) -> PathBuf {
    executable(
        &dir.join("fake-granbub.sh"),
        r#"#!/bin/bash
set -eu
[ "$1" = run ] || { echo "error: fake runner: expected run" >&2; exit 2; }
case_file="$2"; out="$4"
point="$(dirname "$case_file")"; name="$(basename "$point")"; sweep="$(dirname "$(dirname "$point")")"
echo "$name" >> "$sweep/runs.log"
if [ -f "$sweep/fail-when" ] && [ "$(cat "$sweep/fail-when")" = "$name" ]; then
  echo "preparing" ; echo "error: injected failure" >&2; exit 3
fi
if [ -f "$sweep/checkpointing" ]; then
  # a run that writes its checkpoint in 3 s after its first SIGINT/SIGTERM/SIGUSR1 and ends at
  # once, without one, on a second SIGINT/SIGTERM (as `granbub run` does)
  mkdir -p "$out"; echo $$ > "$out/pid"
  stopping=0
  on_signal() { if [ "$stopping" = 1 ] && [ "$1" != USR1 ]; then exit 143; fi; stopping=1; }
  trap 'on_signal TERM' TERM; trap 'on_signal INT' INT; trap 'on_signal USR1' USR1
  while [ "$stopping" = 0 ]; do sleep 0.05; done
  for _ in $(seq 60); do sleep 0.05; done
  touch "$out/checkpoint"; exit 143
fi
if [ -f "$sweep/slow" ]; then sleep 30; fi
d=$(grep -E '^d_star = ' "$case_file" | head -1 | sed 's/.*= //')
r=$(grep -E '^drho_star = ' "$case_file" | head -1 | sed 's/.*= //')
ws=$(awk '/^\[/ { sec = $0 } /^width = / { if (sec == "[geometry]") W = $3; if (sec == "[cluster]") c = $3 } END { print c / W }' "$case_file")
w=$(awk -v d="$d" -v r="$r" 'BEGIN { if (r < 1) print "rising_bubble"; else if (d > 1 && r <= 1.5) print "stagnant_cone"; else print "sinking_droplet" }')
mkdir -p "$out"
cat > "$out/summary.json" <<JSON
{"case": "$name", "regime": "$w", "confidence": "high", "d_star": $d, "drho_star": $r, "w_star": $ws,
 "u_c_star_sim": 1.1, "u_c_star_model": 1.2, "analytic_regime": "rising_bubble", "wall_seconds": 0.1}
JSON
"#,
    )
}

/// Writes an executable script to `path` and returns the path.
fn executable(path: &Path, script: &str) -> PathBuf {
    std::fs::write(path, script).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path.to_path_buf()
}

/// Writes a sweep file into `dir` and returns its path.
pub fn sweep_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A 2×2 grid over d* and Δρ* of the demo case.
pub const GRID_2X2: &str = r#"
base = "demo"
[set]
time.end_time = 0.1
[axes]
cluster.d_star = [0.5, 1.5]
cluster.drho_star = { start = 0.5, stop = 1.5, step = 1.0 }
"#;

pub fn runs_logged(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("runs.log"))
        .unwrap_or_default()
        .lines()
        .map(str::to_string)
        .collect()
}

/// A stand-in for `granbub run` and `granbub resume` that keeps checkpoints:
/// `SCRIPT run CASE --out DIR` copies the case to `DIR/case.toml`, writes
/// `DIR/checkpoints/checkpoint-000000000001.ckpt` and a summary.json of a run that reached its
/// `time.end_time` (or, when `SWEEP/decided` holds the point's name, one stopped as decided);
/// `SCRIPT resume DIR [--end-time T]` sets `DIR/case.toml`'s end time to T and writes the
/// summary of a run that reached it. Each call appends `run NAME T` or `resume NAME T` to
/// `SWEEP/runs.log`.
pub fn extending_runner(dir: &Path) -> PathBuf {
    executable(
        &dir.join("fake-granbub-extending.sh"),
        r#"#!/bin/bash
set -eu
end_of() { awk '/^\[/ { sec = $0 } /^end_time = / { if (sec == "[time]") print $3 }' "$1"; }
summary() {
  cat > "$1/summary.json" <<JSON
{"case": "$2", "regime": "rising_bubble", "confidence": "high", "stop_reason": "$3",
 "simulated_time": $4, "wall_seconds": 0.1, "d_star": 1, "drho_star": 0.5, "w_star": 0.33}
JSON
}
case "$1" in
  run)
    case_file="$2"; out="$4"
    point="$(dirname "$case_file")"; name="$(basename "$point")"; sweep="$(dirname "$(dirname "$point")")"
    t=$(end_of "$case_file")
    echo "run $name $t" >> "$sweep/runs.log"
    mkdir -p "$out/checkpoints"; cp "$case_file" "$out/case.toml"
    touch "$out/checkpoints/checkpoint-000000000001.ckpt"
    stop=end_time
    if [ -f "$sweep/decided" ] && [ "$(cat "$sweep/decided")" = "$name" ]; then stop=decided; fi
    summary "$out" "$name" "$stop" "$t" ;;
  resume)
    out="$2"; point="$(dirname "$out")"; name="$(basename "$point")"; sweep="$(dirname "$(dirname "$point")")"
    t=$(end_of "$out/case.toml")
    if [ "${3:-}" = --end-time ]; then
      t="$4"; sed -i "s/^end_time = .*/end_time = $t/" "$out/case.toml"
    fi
    echo "resume $name $t" >> "$sweep/runs.log"
    summary "$out" "$name" end_time "$t" ;;
  *) echo "error: fake runner: expected run or resume" >&2; exit 2 ;;
esac
"#,
    )
}
