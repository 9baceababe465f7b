"""The algorithm registry (hirl_jax.algos): names, their ablations as constructor arguments, how
train_config routes settings, and a variant written outside the library that trains."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import quick
from doubles import FreePointMaze
from hirl_jax import algos
from hirl_jax.train import TrainConfig, make_train


def test_each_name_is_its_algorithm_with_the_ablation_as_an_argument():
  assert algos.get_algo("hiro_norelabel") == algos.Hiro(name="hiro_norelabel", relabel=False)
  assert algos.get_algo("hirl_noex") == algos.HiRL(name="hirl_noex", multi_policy=False)
  assert algos.get_algo("hirl_norelabel") == algos.HiRL(name="hirl_norelabel", relabel=False)
  assert type(algos.get_algo("hac")) is algos.Hac and type(algos.get_algo("td3")) is algos.TD3
  assert TrainConfig(algo="hiro").algo is algos.get_algo("hiro")
  with pytest.raises(ValueError, match=r"algo='hiroo'.*allowed.*'hirl_noex'"):
    algos.get_algo("hiroo")


def test_train_config_routes_each_setting_to_its_owner():
  cfg = algos.train_config("hirl", t_init=4_000, num_envs=4)
  assert cfg.algo.t_init == 4_000 and cfg.num_envs == 4 and cfg.algo.name == "hirl"
  # another algorithm's setting (a run config lists them all) is left out, not an error
  assert algos.train_config("td3", t_init=4_000, relabel=True).algo == algos.get_algo("td3")
  assert algos.train_config("hac").goal_space == "xy"  # Hac.config_defaults
  assert algos.train_config("hac", goal_space="full").goal_space == "full"
  with pytest.raises(ValueError, match=r"t_inti=5.*algo='hiro'.*allowed.*correction_random"):
    algos.train_config("hiro", t_inti=5)
  # the field that tells variants apart is the name's: no hiro with relabel=False
  with pytest.raises(ValueError, match=r"relabel=False.*algo='hiro'.*hiro_norelabel"):
    algos.train_config("hiro", relabel=False)
  assert not algos.train_config("hiro_norelabel", relabel=False).algo.relabel


@dataclasses.dataclass(frozen=True)
class FixedSubgoal(algos.Hiro):
  """HIRO whose high level always proposes the subgoal (2, -1) while acting (it still learns)."""

  name: str = "hiro_fixed"

  def subgoal(self, tr, st, env_state, key, warm, noise, student_on=False):
    n = env_state.obs.shape[0]
    return jnp.tile(jnp.array([2.0, -1.0]), (n, 1)), jnp.zeros(n, bool)


@pytest.fixture
def fixed_subgoal():
  algo = algos.register("hiro_fixed", FixedSubgoal())
  yield algo
  del algos.REGISTRY["hiro_fixed"]


def test_a_variant_registered_outside_the_library_trains_with_its_hooks(fixed_subgoal):
  """A variant is a subclass and a register line: the trainer calls its subgoal hook (every
  stored high-level subgoal is (2, -1), where HIRO's are drawn from the whole box), and the
  rest of HIRO runs as usual (finite losses, high-level updates, relabeled batches)."""
  assert "hiro_fixed" in algos.names()
  s = 2 * 10 * 2
  cfg = algos.train_config("hiro_fixed", total_steps=10 * s, eval_every=5 * s,
                           warmup_steps=2 * s, eval_episodes=2, batch_size=32, buffer_size=2_000,
                           hidden_lo=(32, 32), hidden_hi=(32, 32), num_envs=2, update_ratio=0.5)
  assert cfg.algo == fixed_subgoal
  trainer = make_train(FreePointMaze(episode_length=100), cfg)
  st, metrics = quick.jit(trainer.train)(jax.random.PRNGKey(0))
  n = int(st.hi_buf.size)
  assert n == 10 * s // 10
  np.testing.assert_array_equal(np.asarray(st.hi_buf.data["subgoal"][:n]),
                                np.tile([2.0, -1.0], (n, 1)))
  for k in ("lo_critic", "hi_critic", "hi_actor"):
    assert np.isfinite(np.asarray(metrics[k])).all() and np.asarray(metrics[k])[-1] != 0.0, k
