#!/bin/bash
# A lone HIRO fast run on Maze's default physics (env_defaults=3), seed 0, for the (0, 16)
# stretch target: stopped at the first evaluation where (0, 16) >= 0.8 or whose clock is past
# 5700 s (90 min and a cold compile's margin).
export MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa JAX_COMPILATION_CACHE_DIR=/work/main/.jax_cache JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=1
cd /work/runner
out=/work/runs/s39/hiro-seed0
echo "start $(date)"
/work/main/.venv/bin/python experiments/run.py env=antmaze algo=hiro schedule=fast steps=4000000 seed=0 out=$out > $out.log 2>&1 &
pid=$!
while kill -0 $pid 2>/dev/null; do
  sleep 15
  f=$out/metrics.csv; [ -f $f ] || continue
  if python3 - "$f" <<'P'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
hit = any(r["goal"] == "0,16" and float(r["success"]) >= 0.8 for r in rows)
late = rows and float(rows[-1]["seconds"]) >= 5700
sys.exit(0 if (hit or late) else 1)
P
  then
    sleep 20; echo "stopping at $(date)"; kill -TERM $pid; wait $pid; break
  fi
done
echo "done $(date)"
