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
