#!/bin/bash
# Lone HiRL fast runs on Maze's default physics (env_defaults=3), on the machine that ran
# HIRO's seed 0 (hiro-seed0/), each stopped at its first evaluation where (16, 16) >= 0.8 or
# whose clock is past 2700 s. Seed 0 as written; seed 1 with seed=1, out=.../hirl-seed1 and
# 1800 s.
export MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa JAX_COMPILATION_CACHE_DIR=/work/main/.jax_cache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=1
cd /work/runner
out=/work/runs/s39/hirl-seed0
echo "start $(date)"
/work/main/.venv/bin/python experiments/run.py env=antmaze algo=hirl schedule=fast steps=1500000 seed=0 out=$out > $out.log 2>&1 &
pid=$!
while kill -0 $pid 2>/dev/null; do
  sleep 15
  f=$out/metrics.csv; [ -f $f ] || continue
  if python3 - "$f" <<'P'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
hit = any(r["goal"] == "16,16" and float(r["success"]) >= 0.8 for r in rows)
late = rows and float(rows[-1]["seconds"]) >= 2700
sys.exit(0 if (hit or late) else 1)
P
  then
    sleep 20; echo "stopping at $(date)"; kill -TERM $pid; wait $pid; break
  fi
done
echo "done $(date)"
