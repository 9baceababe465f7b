"""The jitted trainer: flat TD3 learning, vmap over seeds, sharding, validation. (HIRO's learning
test is tests/test_schedules.py's.)"""

import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import quick
from doubles import FreePointMaze
from envs.pendulum import Pendulum
from hirl_jax import hiro
from hirl_jax.learner import TD3Hyper
from hirl_jax.buffer import buffer_sample
from hirl_jax import algos
from hirl_jax.train import (Hyper, TrainConfig, make_train, stack_hypers,
                             vmap_seeds)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def point_env():
  """The trainer's mechanics are tested on the point maze's test double (tests/doubles.py)."""
  return FreePointMaze(episode_length=100)


def test_td3_learns_pendulum():
  """Flat TD3 (the same TD3 code) swings the pendulum up: Pendulum-v1's known level is about
  -120 to -200 return; a random policy gets about -1,200."""
  cfg = TrainConfig(algo="td3", total_steps=12_000, eval_every=2_000, eval_episodes=10,
                    warmup_steps=1_000, hidden_lo=(256, 256), critic_loss="mse",
                    buffer_size=50_000)
  # TD3's usual Pendulum settings: noises scaled to the +-2 torque (0.1 and 0.2 of it).
  hyper = Hyper(lo=TD3Hyper(actor_lr=1e-3, explore_noise=0.2, policy_noise=0.4, noise_clip=1.0))
  trainer = make_train(Pendulum(), cfg)
  _, m = jax.jit(trainer.train)(jax.random.PRNGKey(0), hyper)
  ret = np.asarray(m["return"])[:, 0]
  assert ret[0] < -700, ret  # first evaluation, right after the warm-up: not learned yet
  # its known level in the best of the last 3 evaluations, and no collapse on average (TD3's
  # evaluations dip now and then: one seed's sequence was -357, -134, -415, -122)
  assert ret[-3:].max() > -200 and ret[-3:].mean() > -300, ret


def _tiny(algo="hiro", total_steps=1_600, **overrides):
  env = point_env()
  cfg = algos.train_config(algo, total_steps=total_steps, eval_every=800, warmup_steps=400,
                        eval_episodes=2, batch_size=32, buffer_size=2_000, hidden_lo=(32, 32),
                        hidden_hi=(32, 32), num_envs=2, update_ratio=0.5, **overrides)
  return make_train(env, cfg)


# One vmapped program over seeds and hyperparameters, shared by the tests below (and by the
# sharded run's comparison): entry 0 is seed 0 at the defaults, entry 1 seed 1 with the low
# critic's learning rate 0.
SWEEP = [Hyper(), Hyper(lo=TD3Hyper(critic_lr=0.0))]


def _entry(hyper, i):
  return jax.tree.map(lambda x: x[i], hyper)


@pytest.fixture(scope="module")
def vmapped_tiny():
  """One block of `_tiny` (400 warm-up steps, then 5 iterations of 20 low and 2 high updates),
  vmapped over SWEEP's two entries."""
  trainer = _tiny(total_steps=800)
  keys, hyper = jax.random.split(jax.random.PRNGKey(1), 2), stack_hypers(SWEEP)
  st_v, m_v = quick.jit(jax.vmap(trainer.train))(keys, hyper)
  return trainer, keys, hyper, st_v, m_v


def test_vmap_over_seeds_and_hyperparameters_equals_separate_runs(vmapped_tiny):
  """vmap(train) over 2 (key, hyper) entries against train on each. The initial states agree to
  1e-6 (vmapped elementwise code may round an ulp differently). After updates they agree to
  rounding: vmapped and single matmuls round differently, and Adam's m / sqrt(v) turns that
  rounding into steps of up to lr (1e-3) on weights whose gradient is near 0, so params are
  compared to 2e-3 absolute; the two entries' params differ by more than 0.1, so a swapped or
  shared seed fails. Numeric hyperparameters are leaves: the entry with critic lr 0 leaves its
  low critic where it started, the other moves it."""
  trainer, keys, hyper, st_v, m_v = vmapped_tiny
  train = quick.jit(trainer.train)
  init_v = quick.jit(jax.vmap(trainer.init))(keys, hyper)  # eager: ~240 op-by-op compiles
  params = lambda st: [np.asarray(x) for x in jax.tree.leaves((st.lo.actor, st.lo.critic,
                                                                 st.hi.actor, st.hi.critic))]
  for i in range(2):
    init_i = quick.jit(trainer.init)(keys[i], _entry(hyper, i))
    for a, b in zip(jax.tree.leaves(init_i), jax.tree.leaves(init_v)):
      np.testing.assert_allclose(np.asarray(a), np.asarray(b[i]), rtol=1e-6, atol=1e-7)
    st_i, m_i = train(keys[i], _entry(hyper, i))
    for a, b in zip(params(st_i), params(st_v)):
      np.testing.assert_allclose(a, b[i], atol=2e-3)
    for k in m_i:
      np.testing.assert_allclose(np.asarray(m_i[k]), np.asarray(m_v[k][i]), rtol=1e-3,
                                 atol=1e-4, err_msg=k)
  assert max(np.abs(a[0] - a[1]).max() for a in params(st_v)) > 0.1
  assert not np.allclose(np.asarray(m_v["lo_critic"][0]), np.asarray(m_v["lo_critic"][1]))
  moved = [max(float(jnp.abs(a[i] - b[i]).max()) for a, b in
               zip(jax.tree.leaves(st_v.lo.critic), jax.tree.leaves(init_v.lo.critic)))
           for i in range(2)]
  assert moved[0] > 1e-3 and moved[1] == 0.0, moved


def _dot_batch_dims(fn, *args):
  """Batch dimensions of every dot_general in fn's jaxpr."""
  eqns = jax.make_jaxpr(fn)(*args).jaxpr.eqns
  return [e.params["dimension_numbers"][1][0] for e in eqns if e.primitive.name == "dot_general"]


def test_vmap_seeds_runs_one_seed_unbatched_and_otherwise_vmaps():
  """vmap_seeds: with one seed the matmul runs without a batch dimension and the outputs (a
  pytree) carry the seed axis of 1 with jax.vmap's values; with two seeds it is jax.vmap. The
  broadcast argument (in_axes None) reaches f as it is; other in_axes are an error."""
  def f(state, scale):
    return {"y": jnp.tanh(state["x"] @ state["w"]) * scale, "n": jnp.sum(state["x"])}

  k = jax.random.split(jax.random.PRNGKey(0), 3)
  for seeds in (1, 2):
    state = {"x": jax.random.normal(k[0], (seeds, 5, 4)),
             "w": jax.random.normal(k[1], (seeds, 4, 3))}
    want = jax.vmap(f, in_axes=(0, None))(state, 2.0)
    got = jax.jit(vmap_seeds(f))(state, 2.0)
    assert jax.tree.structure(got) == jax.tree.structure(want)
    for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(want)):
      assert a.shape == b.shape
      np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-6, atol=1e-6)
    assert _dot_batch_dims(vmap_seeds(f), state, 2.0) == [(() if seeds == 1 else (0,))]
  with pytest.raises(ValueError, match="in_axes=.*allowed entries: 0, None"):
    vmap_seeds(f, in_axes=(1, None))


def test_sharded_seeds_equal_unsharded(vmapped_tiny, tmp_path):
  """The same vmapped program with its entry axis sharded over 2 (forced) CPU devices, in a
  process of its own, gives the unsharded run's metrics (tolerances: see above)."""
  code = textwrap.dedent("""
    import jax, numpy as np
    from jax.sharding import Mesh, NamedSharding, PartitionSpec as P
    sys_path = __import__("sys").path.insert(0, %r)
    import quick
    from hirl_jax.train import stack_hypers
    from tests.test_train import SWEEP, _tiny
    assert len(jax.devices()) == 2, jax.devices()
    trainer = _tiny(total_steps=800)
    sh = NamedSharding(Mesh(np.array(jax.devices()), ("seed",)), P("seed"))
    keys = jax.device_put(jax.random.split(jax.random.PRNGKey(1), 2), sh)
    hyper = jax.device_put(stack_hypers(SWEEP), sh)
    _, m = quick.jit(jax.vmap(trainer.train))(keys, hyper)
    assert len(m["lo_critic"].sharding.device_set) == 2
    np.savez(%r, **{k: np.asarray(v) for k, v in m.items()})
    print("SHARDED_OK")
  """ % (ROOT, str(tmp_path / "sharded.npz")))
  flags = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2"
  env = {**os.environ, "XLA_FLAGS": flags,
         "PYTHONPATH": os.pathsep.join([ROOT, os.path.join(ROOT, "tests")])}
  r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                     cwd=ROOT, timeout=900)
  assert "SHARDED_OK" in r.stdout, r.stdout[-3000:] + r.stderr[-3000:]
  m_sh, m_ref = np.load(tmp_path / "sharded.npz"), vmapped_tiny[4]
  assert sorted(m_sh.files) == sorted(m_ref)
  for k in m_ref:
    np.testing.assert_allclose(np.asarray(m_ref[k]), m_sh[k], rtol=1e-3, atol=1e-4, err_msg=k)


def test_norelabel_keeps_stored_goals_and_relabel_changes_them():
  # one block, the program test_vmap_over_seeds_and_hyperparameters_equals_separate_runs runs
  on, off = _tiny("hiro", total_steps=800), _tiny("hiro_norelabel", total_steps=800)
  st, _ = quick.jit(on.train)(jax.random.PRNGKey(4), _entry(stack_hypers(SWEEP), 0))
  rows = buffer_sample(st.hi_buf, jax.random.PRNGKey(5), 64)
  b_off = off.algo.high_batch(off, st, rows, jax.random.PRNGKey(6))
  np.testing.assert_array_equal(np.asarray(b_off.action), np.asarray(rows["subgoal"]))
  b_on = on.algo.high_batch(on, st, rows, jax.random.PRNGKey(6))
  assert not np.allclose(np.asarray(b_on.action), np.asarray(rows["subgoal"]))
  # ... to exactly HIRO's correction of these rows under the current low-level actor, with the
  # first layer shared (the default) or on the built inputs (shared_first_layer=False)
  assert on.algo.shared_first_layer
  policy = lambda x: on.lo_nets.act(st.lo.actor, x)
  want = hiro.off_policy_correction(jax.random.PRNGKey(6), rows["subgoal"], rows["states"],
                                    rows["actions"], policy, on.dims, on.limits)
  np.testing.assert_allclose(np.asarray(b_on.action), np.asarray(want), rtol=1e-6, atol=1e-6)
  built = _tiny("hiro", total_steps=800, shared_first_layer=False)
  b_built = built.algo.high_batch(built, st, rows, jax.random.PRNGKey(6))
  np.testing.assert_allclose(np.asarray(b_built.action), np.asarray(want), rtol=1e-6, atol=1e-6)
  # train.correction_random sets the candidates the trainer's correction draws (reference: 8)
  few = _tiny("hiro", total_steps=800, correction_random=2)
  want_few = hiro.off_policy_correction(jax.random.PRNGKey(6), rows["subgoal"], rows["states"],
                                        rows["actions"], policy, on.dims, on.limits, 2)
  assert not np.allclose(np.asarray(want_few), np.asarray(want))
  np.testing.assert_allclose(np.asarray(few.algo.high_batch(few, st, rows, jax.random.PRNGKey(6)).action),
                             np.asarray(want_few), rtol=1e-6, atol=1e-6)
  # train.correction_fraction relabels the first share of the (uniformly drawn) rows only; the
  # rest keep their stored goals (reference: all rows)
  half = _tiny("hiro", total_steps=800, correction_fraction=0.5)
  got_half = np.asarray(half.algo.high_batch(half, st, rows, jax.random.PRNGKey(6)).action)
  want_half = hiro.off_policy_correction(jax.random.PRNGKey(6), rows["subgoal"][:32],
                                         rows["states"][:32], rows["actions"][:32], policy,
                                         on.dims, on.limits)
  np.testing.assert_allclose(got_half[:32], np.asarray(want_half), rtol=1e-6, atol=1e-6)
  assert not np.allclose(got_half[:32], np.asarray(rows["subgoal"][:32]))
  np.testing.assert_array_equal(got_half[32:], np.asarray(rows["subgoal"][32:]))
  # the high-level transition: s_t and s_{t+c} with the task goal, reward 0.1 x sum of rewards
  np.testing.assert_array_equal(np.asarray(b_on.obs[:, :5]), np.asarray(rows["states"][:, 0]))
  np.testing.assert_array_equal(np.asarray(b_on.next_obs[:, :5]),
                                np.asarray(rows["states"][:, -1]))


def test_collected_transitions_follow_hiro():
  """Low rows carry the intrinsic reward and the goal transition; high rows hold c + 1 states
  whose ends are the low rows' s and s', and high_reward_scale x the sum of the c task rewards
  (-||xy - goal|| after each step), at the default scale and another."""
  trainer = _tiny()
  init = quick.jit(trainer.init)
  segment = quick.jit(lambda s: trainer._segment(s, jax.random.PRNGKey(8), True)[0])
  for scale in (0.1, 0.37):
    _check_collected(trainer, segment(init(jax.random.PRNGKey(7), Hyper(high_reward_scale=scale))),
                     scale)


def _check_collected(trainer, st, scale):
  lo, hi = st.lo_buf.data, st.hi_buf.data
  n = 10 * 2
  s, g, s2, g2 = (np.asarray(lo[k][:n]) for k in ("obs", "subgoal", "next_obs", "next_subgoal"))
  np.testing.assert_allclose(g2, s[:, :2] + g - s2[:, :2], atol=1e-5)
  np.testing.assert_allclose(np.asarray(lo["reward"][:n]), -np.linalg.norm(g2, axis=1), atol=1e-5)
  states = np.asarray(hi["states"][:2])  # (envs, c + 1, obs); low rows are (step, env)
  np.testing.assert_allclose(states[:, 0], s[:2], atol=0)
  np.testing.assert_allclose(states[:, -1], s2[-2:], atol=0)
  np.testing.assert_allclose(np.asarray(hi["subgoal"][:2]), g[:2], atol=0)
  task_r = -np.linalg.norm(states[:, 1:, :2] - np.asarray(hi["task_goal"][:2])[:, None], axis=-1)
  np.testing.assert_allclose(np.asarray(hi["reward"][:2]), scale * task_r.sum(1), rtol=1e-5)
  assert (np.asarray(hi["reward"][:2]) < 0).all()
  assert int(st.hi_buf.size) == 2 and int(st.lo_buf.size) == n


@pytest.mark.parametrize("change, key", [
    (dict(algo="nope"), "algo"), (dict(eval_every=810), "eval_every"),
    (dict(batch_size=5000), "batch_size"), (dict(num_envs=0), "num_envs"),
    (dict(goal_space="xyz"), "goal_space"), (dict(update_ratio=0.3), "update_ratio"),
    (dict(c=7), "c"), (dict(algo=algos.Hac(hac_q_init=-10.0), goal_space="xy"), "hac_q_init")])
def test_bad_config_names_the_key(change, key):
  base = dict(total_steps=1_600, eval_every=800, num_envs=2, buffer_size=2_000)
  with pytest.raises(ValueError, match=key):
    make_train(point_env(), TrainConfig(**{**base, **change}))


class BlowsUp:
  """A point maze whose physics blows up (NaN state) at step 5 in the envs whose goal has
  x > 8 (about half of them): the others must not notice."""

  def __init__(self, env):
    self._env = env

  def __getattr__(self, name):
    return getattr(self._env, name)

  def reset_lazy(self, key, goal=None):
    return self._env.reset_lazy(key, goal)

  def step(self, state, action):
    s = self._env.step(state, action)
    boom = (s.info["step"] == 5) & (state.info["goal"][0] > 8.0)
    return s.replace(obs=jnp.where(boom, jnp.nan, s.obs),
                     data=s.data.replace(qpos=jnp.where(boom, jnp.nan, s.data.qpos)))


def test_physics_blowup_resets_only_that_env_and_is_counted():
  env = BlowsUp(point_env())
  cfg = algos.train_config("hiro", total_steps=800, eval_every=800, warmup_steps=400,
                        eval_episodes=2, batch_size=32, buffer_size=2_000, hidden_lo=(32, 32),
                        hidden_hi=(32, 32), num_envs=4, update_ratio=0.25)
  tr = make_train(env, cfg)
  st, m = quick.jit(tr.train)(jax.random.PRNGKey(9))
  assert int(m["physics_resets"][0]) > 0
  for leaf in jax.tree.leaves((st.lo_buf.data, st.hi_buf.data, st.env.obs, st.lo, st.hi)):
    assert np.isfinite(np.asarray(leaf, dtype=np.float64)).all()
  assert int(m["nonfinite_losses"][0]) == 0 and int(m["nonfinite_params"][0]) == 0
