"""Every algorithm name trains to the numbers recorded in tests/data/golden_runs.json
(tests/golden.py): a refactor of the trainer or of an algorithm that moves a random-key split,
reorders an update or changes a loss fails here.

After the first block (one iteration of updates) the networks and losses agree on any CPU to
1e-4; rounding differs across CPUs, but too little for 20 updates to grow it. The whole run
(800 env steps, with HiRL's two merges) agrees bit for bit on the machine that recorded it
(golden.machine(): CPU model and feature flags, JAX and jaxlib), where one moved key changes
every later number; elsewhere only the first block binds."""

import json

import numpy as np
import pytest

import golden

with open(golden.PATH) as f:
  RECORD = json.load(f)
SAME_MACHINE = RECORD["machine"] == golden.machine()


@pytest.mark.parametrize("algo", golden.ALGOS)
def test_training_matches_the_record(algo):
  got, want = golden.run(algo), RECORD["runs"][algo]
  assert got["first"].keys() == want["first"].keys()
  for k, v in want["first"].items():
    np.testing.assert_allclose(got["first"][k], v, rtol=1e-4, err_msg=f"{algo} {k}")
  losses = [k for k in want["metrics"] if k.endswith(("_critic", "_actor"))]
  assert {"lo_critic", "lo_actor"} <= set(losses), losses
  for k in losses:
    np.testing.assert_allclose(got["metrics"][k][0], want["metrics"][k][0], rtol=1e-4,
                               atol=1e-6, err_msg=f"{algo} {k}")
  if SAME_MACHINE:
    assert got["metrics"].keys() == want["metrics"].keys()
    for k, v in want["metrics"].items():
      np.testing.assert_array_equal(got["metrics"][k], v, err_msg=f"{algo} {k}")
    assert got["last"] == want["last"], algo
