"""Pools the seeds of separate runs of one experiment into one run folder, for compare.py.

    python experiments/pool.py RUN1 RUN2 ... --out DIR [--at-step N] [--allow KEY ...]

A powered comparison needs more seeds than one run can hold in a working day: run the same
experiment again with another root seed (`seed=8 seeds=4` beside `seed=0 seeds=8`) and pool the
two. Every config value but the seeds and the runner's own settings (out, compile, logger,
checkpoints) must match, and so must the evaluation steps; the root seeds must differ, as two runs
with the same `seed` draw related streams (`jax.random.split(PRNGKey(seed), seeds)`). `--allow KEY`
lets one named setting differ (e.g. `train.shared_first_layer`, which a run made before it existed
lacks, and which changes rounding only); the pooled config.yaml lists each run's value of it under
`pooled_differences`. A run that lacks a key listed in `run_folder.ADDED_KEYS` (added since it
was written) is read at that key's old value, and keys since fixed by the algorithm's name
(`run_folder.REMOVED_KEYS`) are dropped.

DIR gets what run.py writes (config.yaml, metrics.csv, summary.json, both plots) over all the
pooled seeds, numbered in the order given; config.yaml's `pooled_from` names each run (its path
as given), its root seed, its seeds' numbers here and its `clock_seeds` (`results.clock_seeds`: how many
seeds ran at once on its clock); machine.json gathers each run's machines (`run_folder.machines`;
`{"run": path}` alone for a run made before machine.json). The `seconds` column stays each run's own wall clock: minutes
to success in a pool are comparable only where its runs share `clock_seeds` and like CPUs, and
compare.py marks a pool whose runs do not.
"""

import argparse
import os
import sys


from experiments import results  # noqa: E402
from hirl_jax import run_folder  # noqa: E402

# run.py's settings that do not change what a seed learns
RUNNER_KEYS = ("seed", "seeds", "out", "compile", "logger", "checkpoint_every",
               "keep_checkpoints", "keep_every", "resume", "workers", "pooled_from")


class PoolError(ValueError):
  pass


def _flat(d, prefix=""):
  out = {}
  for k, v in d.items():
    if isinstance(v, dict):
      out.update(_flat(v, f"{prefix}{k}."))
    else:
      out[f"{prefix}{k}"] = v
  return out


def _load_config(folder):
  import yaml
  with open(os.path.join(folder, "config.yaml")) as f:
    return run_folder.as_current(yaml.safe_load(f))


def check_poolable(folders, configs, allow=()) -> dict:
  """Raises PoolError naming the key and both values where two runs are not one experiment
  (but for the keys in `allow`); returns {allowed key: [each run's value]} where they differ."""
  if len(folders) < 2:
    raise PoolError(f"pool.py: give two or more runs to pool, got {len(folders)}")
  ref = {k: v for k, v in _flat(configs[0]).items() if k.split(".")[0] not in RUNNER_KEYS}
  roots, differences = {}, {}
  for folder, c in zip(folders, configs):
    if "pooled_from" in c:
      raise PoolError(f"pool.py: {folder} is itself a pool; give the runs it pooled "
                      f"({', '.join(r['out'] for r in c['pooled_from'])})")
    if c["seed"] in roots:
      raise PoolError(f"pool.py: {folder} and {roots[c['seed']]} both have seed={c['seed']}: "
                      "runs with the same root seed draw related streams; rerun with another "
                      "`seed=`")
    roots[c["seed"]] = folder
    flat = {k: v for k, v in _flat(c).items() if k.split(".")[0] not in RUNNER_KEYS}
    for k in sorted(set(ref) | set(flat)):
      if ref.get(k) != flat.get(k) and k in allow:
        differences[k] = [_flat(c).get(k) for c in configs]
      elif ref.get(k) != flat.get(k):
        raise PoolError(f"pool.py: {k} is {flat.get(k)!r} in {folder} but {ref.get(k)!r} in "
                        f"{folders[0]}: only runs of one experiment pool (allowed to differ: "
                        f"{', '.join(RUNNER_KEYS)}; more with --allow KEY)")
  return differences


def pool(folders, at_step=None, allow=()) -> tuple[dict, list[dict], dict]:
  """(config, rows, summary) of the pooled seeds of `folders` (see the module's docstring)."""
  configs = [_load_config(f) for f in folders]
  differences = check_poolable(folders, configs, allow)
  rows, pooled_from, offset, steps0 = [], [], 0, None
  for folder, c in zip(folders, configs):
    rs = run_folder.read_rows(os.path.join(folder, "metrics.csv"))
    if at_step is not None:
      try:
        rs = results.rows_up_to(rs, at_step, folder)
      except ValueError as e:
        raise PoolError(f"pool.py: {e}") from None
    steps = sorted({r["step"] for r in rs})
    if steps0 is None:
      steps0 = steps
    elif steps != steps0:
      raise PoolError(f"pool.py: {folder} evaluated at {len(steps)} steps up to {steps[-1]}, "
                      f"{folders[0]} at {len(steps0)} up to {steps0[-1]}: pool runs of one "
                      "length, or give --at-step N for a step both reached")
    seen = sorted({r["seed"] for r in rs})
    if seen != list(range(c["seeds"])):
      raise PoolError(f"pool.py: {folder} has rows for seeds {seen}, its config says "
                      f"seeds={c['seeds']}: is the run finished?")
    rows += [{**r, "seed": r["seed"] + offset} for r in rs]
    pooled_from.append({"out": os.path.normpath(folder), "seed": c["seed"],
                        "seeds": list(range(offset, offset + c["seeds"])),
                        "clock_seeds": results.clock_seeds(c)})
    offset += c["seeds"]
  goals = list(dict.fromkeys(r["goal"] for r in rows))
  config = {**configs[0], "seeds": offset, "pooled_from": pooled_from}
  if at_step is not None:
    config["pooled_at_step"] = at_step
  if differences:
    config["pooled_differences"] = differences
  config.pop("seed")
  return config, rows, results.summarize(rows, goals, offset)


def main(argv):
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("runs", nargs="+")
  p.add_argument("--out", required=True)
  p.add_argument("--at-step", type=int, default=None,
                 help="pool every run's rows up to this env step (a step all of them evaluated)")
  p.add_argument("--allow", action="append", default=[], metavar="KEY",
                 help="a setting (dotted, e.g. train.shared_first_layer) allowed to differ")
  a = p.parse_args(argv)
  for r in a.runs:
    for f in ("config.yaml", "metrics.csv"):
      if not os.path.exists(os.path.join(r, f)):
        print(f"pool.py: {r} is not a run folder (no {f})", file=sys.stderr)
        return 2
  if any(os.path.abspath(a.out) == os.path.abspath(r) for r in a.runs):
    print(f"pool.py: --out {a.out} is one of the pooled runs; give a new folder", file=sys.stderr)
    return 2
  try:
    config, rows, summary = pool(a.runs, a.at_step, a.allow)
  except PoolError as e:
    print(e, file=sys.stderr)
    return 2
  import yaml
  config["out"] = a.out
  os.makedirs(a.out, exist_ok=True)
  with open(os.path.join(a.out, "config.yaml"), "w") as f:
    yaml.safe_dump(config, f, sort_keys=False)
  run_folder.write_csv(os.path.join(a.out, "metrics.csv"), rows)
  run_folder.write_json(os.path.join(a.out, "summary.json"), summary)
  # the machines behind the pooled minutes; a run made before machine.json: an unknown one
  gathered = [{**m, "run": os.path.normpath(r)} for r in a.runs
              for m in (run_folder.machines(r) or [{}])]
  run_folder.write_json(os.path.join(a.out, "machine.json"), gathered)
  results.plot_learning_curves([(config["algo"], rows)], os.path.join(a.out, "learning_curves.png"))
  results.plot_best_final([(config["algo"], summary)], os.path.join(a.out, "best_final.png"))
  print(f"{config['algo']}: {summary['seeds']} seeds from {len(a.runs)} runs, to step "
        f"{summary['step']}, in {os.path.abspath(a.out)}/")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
