"""The runner's tiny run, shared by the tests of experiments/run.py and of its run folder: the
point maze's double (tests/doubles.py), 2 seeds, 2 evaluation blocks of 800 env steps, a
checkpoint after each; compile=quick, as these runs' cost is compiling (tests/quick.py)."""

import csv

TINY = ["env=pointmaze", "seeds=2", "steps=1600", "eval_every=800", "eval_episodes=2",
        "train.warmup_steps=800", "train.batch_size=32", "train.buffer_size=2000",
        "train.hidden_lo=[32,32]", "train.hidden_hi=[32,32]", "train.num_envs=2", "compile=quick"]

CLOCK_COLUMNS = ("seconds", "steal")  # what the machine's speed sets, not the run's numbers


def without_clock(path):
  """metrics.csv's cells as written (strings, header included), without the `seconds` and
  `steal` columns."""
  with open(path, newline="") as f:
    rows = list(csv.reader(f))
  keep = [i for i, k in enumerate(rows[0]) if k not in CLOCK_COLUMNS]
  assert len(keep) == len(rows[0]) - len(CLOCK_COLUMNS), rows[0]
  return [[row[i] for i in keep] for row in rows]
