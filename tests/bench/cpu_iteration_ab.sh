#!/usr/bin/env bash
# Two builds of the CLI, A and B, timed on the cpu preset's training iteration in interleaved
# runs (A, B, A, B, ...), so that the host's load hits both alike. Each run trains 25 iterations
# from scratch; printed per run: the median iteration of 6 to 25 and its stages, in seconds.
#
#   bash tests/bench/cpu_iteration_ab.sh OLD_BINARY NEW_BINARY [PAIRS=3] [THREADS=2]
#
# DATA (default "data/sym-sh3d-chair data/sym-synth-chair") names the preprocessed datasets.
set -euo pipefail
a=$1 b=$2 pairs=${3:-3} threads=${4:-2}
read -r -a folders <<< "${DATA:-data/sym-sh3d-chair data/sym-synth-chair}"
data=()
for f in "${folders[@]}"; do data+=(--data "$f"); done
run=$(mktemp -d)
trap 'rm -rf "$run"' EXIT
for _ in $(seq "$pairs"); do
  for bin in "$a" "$b"; do
    rm -rf "$run/out"
    RAYON_NUM_THREADS=$threads "$bin" train "${data[@]}" --out "$run/out" --category chair \
      --preset cpu --iterations 25 --checkpoint-every 25 > /dev/null 2>&1
    python3 - "$bin" "$run/out/log.jsonl" <<'PY'
import json, statistics, sys
logs = [json.loads(line) for line in open(sys.argv[2])][5:]
median = lambda values: statistics.median(values)
stages = " ".join(f"{k} {median([x['stages'][k] for x in logs]):.3f}" for k in logs[0]["stages"])
print(f"{sys.argv[1]}: {median([x['seconds'] for x in logs]):.3f} s ({stages})")
PY
  done
done
