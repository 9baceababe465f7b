"""When HiRL's seeds lose (32, 0): per offset since the last merge, evaluations that start a
pair at >= 0.8 and how many of those fall below 0.8 at the next evaluation."""
import collections, sys
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), *[".."] * 5, "experiments"))
import results
run = sys.argv[1]; t_init, t_student = 12000, 8000
rows = [r for r in results.read_rows(run + "/metrics.csv") if r["goal"] == "32,0"]
by = collections.defaultdict(dict)
for r in rows: by[int(r["seed"])][int(r["step"])] = float(r["success"])
held, drops = collections.Counter(), collections.Counter()
for d in by.values():
  st = sorted(d)
  for a, b in zip(st, st[1:]):
    if b < t_init + t_student or d[a] < 0.8: continue
    off = (b - t_init - t_student) % t_student
    held[off] += 1; drops[off] += d[b] < 0.8
print(f"{run}: {len(by)} seeds; offset of the later evaluation since the last merge")
print("offset  held-before  fell  share")
for off in sorted(held):
  print(f"{off:6d} {held[off]:12d} {drops[off]:5d}  {drops[off] / held[off]:.2f}")
tot = sum(held.values()); fell = sum(drops.values())
print(f"all    {tot:12d} {fell:5d}  {fell / tot:.2f}")
