"""The README's code for reusing the losses runs as written."""

import os
import re

README = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "README.md")


def test_reuse_the_losses_example_runs():
  text = open(README).read()
  section = text.split("## Reusing the losses", 1)[1].split("\n## ", 1)[0]
  (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
  scope = {}
  exec(compile(code, "README.md", "exec"), scope)
  import jax
  import numpy as np
  assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(scope["q_h"]))
  assert float(scope["student_critic_loss"](scope["q_s"], 0.0)) > 0.0


def test_training_example_uses_the_point_maze_config():
  """The README's first training snippet builds the trainer and Hyper that the runner builds for
  the README's point-maze results (env=pointmaze, 48k steps, eval every 4k); its training
  lines are not run here (test_train.py runs that program)."""
  import dataclasses
  import sys

  text = open(README).read()
  section = text.split("## Training", 1)[1].split("\n## ", 1)[0]
  code = re.findall(r"```python\n(.*?)```", section, re.S)[0]
  setup = code.split("state, metrics =", 1)[0]
  scope = {}
  exec(compile(setup, "README.md", "exec"), scope)
  from experiments import run

  cfg = run.compose(["env=pointmaze", "algo=hiro", "steps=48000", "eval_every=4000"])
  env, trainer, hyper, _ = run.build(cfg)
  hirl_only = {"t_init", "t_student", "recent_window"}  # HiRL's phases: unused by algo=hiro
  mine, theirs = (dataclasses.asdict(c) for c in (scope["trainer"].cfg, trainer.cfg))
  assert {k: v for k, v in mine.items() if k not in hirl_only} == {
      k: v for k, v in theirs.items() if k not in hirl_only}
  assert scope["hyper"] == hyper
  assert scope["env"].config == env.config
  assert re.search(r"python experiments/run\.py env=pointmaze algo=hiro seeds=\d+ steps=48000 "
                   r"eval_every=4000", text)
