"""What would a merge do now? A HiRL checkpoint's high level evaluated merged with its student at several β.

    python experiments/merge_probe.py OUT [--step K] [--seed S] [--beta 0,0.02,0.1,0.5,1]
        [--episodes N] [--repeats R] [--key K]

Loads checkpoint K of a HiRL run folder (run.py's index: evaluation blocks; default the last),
and for each β evaluates the high level with its actor replaced by βθ_s + (1 − β)θ_h (eq. 10, the
merge the phase's end applies; the critic does not act). β = 0 is the high level as it is, β = 1
the student alone. The evaluation is the run's own (`Trainer.evaluate`: noise-free episodes per
eval goal, the high level choosing every subgoal), with --episodes per goal (default the run's
eval_episodes), repeated R times under keys split from --key; every β gets the same keys, so
the β's differ by their parameters only. A checkpoint taken mid-phase holds a student part way
through its phase (the run's own merge comes at the phase's end, with the β the output names).
run.py keeps the newest `keep_checkpoints` only; `keep_every=K` also keeps those whose index is
a multiple of K (`keep_every=1`: all, ~250 MB each on the ant under `fast`). With 50k-step
blocks and 100k-step phases from t_init 200k, the odd indices from 5 are the mid-phase ones.
Prints, per β, the success at the episode's end per eval goal and the mean final distance.
"""

import argparse
import os
import sys



def merged_evaluations(trainer, st, betas, key, repeats=1) -> dict:
  """{β: {metric: per-goal array}}, each the mean over `repeats` evaluations of `st` (one seed's
  TrainState) with the high level's actor merged with the student's at β; the same keys for
  every β."""
  import jax
  import numpy as np

  from hirl_jax import hirl
  ev = jax.jit(trainer.evaluate)  # the parameters are arguments: one program for every β
  keys = jax.random.split(key, repeats)
  out = {}
  for b in betas:
    actor = hirl.eq10_11_merge(st.hi.actor, st.student.actor, b)
    m = st.replace(hi=st.hi.replace(actor=actor))
    runs = [jax.device_get(ev(m, k)) for k in keys]
    out[b] = {name: np.mean([r[name] for r in runs], axis=0) for name in runs[0]}
  return out


def phase_of(trainer, hyper, steps: int) -> str:
  """Where env step `steps` falls in the run's phases, and the β of that phase's merge."""
  a = trainer.algo
  ends = trainer.merge_steps
  for k, end in enumerate(ends, 1):
    if end - a.t_student <= steps < end:
      return (f"phase {k} of {len(ends)}, {steps - (end - a.t_student)} of its "
              f"{a.t_student} steps done; its merge at {end} uses beta "
              f"{float(trainer.algo.merge_beta(k, hyper, trainer.n_phases)):.3g}")
  return (f"not inside a phase (phases run from {a.t_init} to {ends[-1] if ends else '-'}): "
          f"the student is not one a merge would use")


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("out")
  p.add_argument("--step", type=int, default=None, help="checkpoint index (default: the last)")
  p.add_argument("--seed", type=int, default=0)
  p.add_argument("--beta", default="0,0.02,0.1,0.5,1",
                 help="comma-separated merge weights in [0, 1]")
  p.add_argument("--episodes", type=int, default=None, help="episodes per eval goal")
  p.add_argument("--repeats", type=int, default=1)
  p.add_argument("--key", type=int, default=0)
  a = p.parse_args(argv)
  try:
    betas = [float(b) for b in a.beta.split(",")]
  except ValueError:
    betas = None
  if not betas or any(not 0.0 <= b <= 1.0 for b in betas):
    print(f"merge_probe.py: --beta {a.beta}: must be comma-separated numbers in [0, 1]",
          file=sys.stderr)
    return 2
  for name, v in (("--episodes", a.episodes), ("--repeats", a.repeats)):
    if v is not None and v < 1:
      print(f"merge_probe.py: {name} {v}: must be a positive integer", file=sys.stderr)
      return 2
  import jax

  from hirl_jax import run_folder
  try:
    c = run_folder.read_config(a.out)
    if not str(c["algo"]).startswith("hirl"):
      raise ValueError(f"{a.out!r}: algo={c['algo']} has no student (merge_probe reads hirl, "
                       f"hirl_noex and hirl_norelabel runs)")
    _, _, state, step = run_folder.load_state(a.out, a.step)
  except (ValueError, FileNotFoundError) as e:
    print(f"merge_probe.py: {e}", file=sys.stderr)
    return 2
  n = jax.tree.leaves(state)[0].shape[0]
  if not 0 <= a.seed < n:
    print(f"merge_probe.py: --seed {a.seed}: the run has seeds 0 to {n - 1}", file=sys.stderr)
    return 2
  if a.episodes is not None:
    c["eval_episodes"] = a.episodes
  env, trainer, hyper, _ = run_folder.build_from_config(c)
  st = jax.tree.map(lambda x: x[a.seed], state)
  steps = int(st.steps)
  print(f"{c['algo']} {os.path.basename(os.path.normpath(a.out))}, seed {a.seed}, checkpoint "
        f"{step} at {steps} env steps: {phase_of(trainer, hyper, steps)}")
  print(f"{trainer.cfg.eval_episodes} episodes per goal x {a.repeats}, the same keys for every "
        f"beta")
  res = merged_evaluations(trainer, st, betas, jax.random.PRNGKey(a.key), a.repeats)
  goals = [",".join(f"{x:g}" for x in g) for g in env.eval_goals.tolist()]
  print(f"  {'beta':>6s} " + " ".join(f"{'(' + g + ')':>10s}" for g in goals)
        + f" {'final distance':>15s}")
  for b, r in res.items():
    print(f"  {b:6.3g} " + " ".join(f"{s:10.2f}" for s in r["success"])
          + f" {float(r['final_distance'].mean()):15.2f}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
