#!/bin/bash
# Lone HIRO fast runs on Maze's default physics (env_defaults=3), each stopped at the first
# evaluation where (16, 16) >= 0.8 or whose clock is past 2900 s (45 min and a cold compile).
export MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa JAX_COMPILATION_CACHE_DIR=/work/main/.jax_cache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=1
cd /work/runner
watch() {  # $1 = out dir, $2 = pid
  while kill -0 $2 2>/dev/null; do
    sleep 15
    f=$1/metrics.csv; [ -f $f ] || continue
    if python3 - "$f" <<'P'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
hit = any(r["goal"] == "16,16" and float(r["success"]) >= 0.8 for r in rows)
late = rows and float(rows[-1]["seconds"]) >= 2900
sys.exit(0 if (hit or late) else 1)
P
    then
      sleep 20; echo "stopping $1 at $(date)"; kill -TERM $2; wait $2; return
    fi
  done
}
for s in "$@"; do
  echo "seed $s start $(date)"
  /work/main/.venv/bin/python experiments/run.py env=antmaze algo=hiro schedule=fast steps=1500000 seed=$s out=/work/runs/s38/hiro-seed$s > /work/runs/s38/hiro-seed$s.log 2>&1 &
  watch /work/runs/s38/hiro-seed$s $!
done
echo "chain done $(date)"
