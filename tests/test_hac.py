"""HAC (docs/tasks.md §4): hindsight action and goal transitions, subgoal testing, bounded critics."""


import jax
import jax.numpy as jnp
import numpy as np

import quick
from doubles import FreePointMaze
from hirl_jax import hac, td3
from hirl_jax.learner import Batch, TD3Hyper, TD3Nets, td3_init, td3_target
from hirl_jax import algos
from hirl_jax.train import Hyper, make_train

from experiments import run  # noqa: E402

DIMS = jnp.arange(2)
LIM = jnp.array([10.0, 10.0])


def test_hindsight_low_on_a_hand_built_step():
  s, s2 = jnp.array([[0.0, 0.0, 9.0]]), jnp.array([[1.0, 0.0, 9.0]])
  g, g2, r, d = hac.hindsight_low(s, s2, jnp.array([[3.0, 0.0, 5.0]]), DIMS, 1.0)
  np.testing.assert_allclose(g, [[3.0, 0.0]])
  np.testing.assert_allclose(g2, [[2.0, 0.0]])
  assert float(r[0]) == -1.0 and float(d[0]) == 1.0  # 2 away: missed, not terminal
  g, g2, r, d = hac.hindsight_low(s, s2, s2, DIMS, 1.0)  # the goal "reach where you got"
  np.testing.assert_allclose(g2, [[0.0, 0.0]])
  assert float(r[0]) == 0.0 and float(d[0]) == 0.0


def test_high_transition_hindsight_action_and_penalty():
  s0 = jnp.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
  s1 = jnp.array([[4.0, 3.0], [30.0, 0.0], [1.0, 1.0]])
  g = jnp.array([[9.0, 9.0], [9.0, 9.0], [9.0, 9.0]])
  task_goal = jnp.array([[4.0, 3.0], [50.0, 0.0], [50.0, 0.0]])
  penalty = jnp.array([False, False, True])
  a, r, d = hac.high_transition(s0, s1, g, task_goal, LIM, DIMS, DIMS, 5.0, 10, penalty)
  np.testing.assert_allclose(a[0], [4.0, 3.0])  # the offset achieved replaces the subgoal
  assert float(r[0]) == 0.0 and float(d[0]) == 0.0  # task goal reached: terminal
  np.testing.assert_allclose(a[1], [10.0, 0.0])  # achieved 30, clipped to the goal limit
  assert float(r[1]) == -1.0 and float(d[1]) == 1.0
  np.testing.assert_allclose(a[2], [9.0, 9.0])  # a missed test keeps its subgoal ...
  assert float(r[2]) == -10.0 and float(d[2]) == 0.0  # ... with penalty -H, terminal


def test_future_index_stays_in_the_same_env_and_attempt():
  rows = jnp.array([5, 5, 5, 98] * 250)
  left = jnp.array([0, 3, 3, 2] * 250)
  fut = np.asarray(hac.future_index(jax.random.PRNGKey(0), rows, left, 4, 100))
  steps = ((fut - np.asarray(rows)) % 100) // 4
  assert ((fut - np.asarray(rows)) % 4 == 0).all()
  assert (steps <= np.asarray(left)).all() and steps.max() == 3


def _trainer(**kw):
  env = FreePointMaze(episode_length=100)  # the point maze's test double (tests/doubles.py)
  cfg = algos.train_config("hac", **{**dict(
      total_steps=1_600, eval_every=800, warmup_steps=400, eval_episodes=2, batch_size=64,
      buffer_size=2_000, hidden_lo=(32, 32), hidden_hi=(32, 32), num_envs=2,
      update_ratio=0.5), **kw})
  return make_train(env, cfg)


def test_hac_batches_from_collected_segments():
  tr = _trainer()
  st = quick.jit(tr.init)(jax.random.PRNGKey(1), Hyper(her_ratio=1.0, hac_test_prob=1.0))
  seg = quick.jit(lambda s, k: tr._segment(s, k, False)[0])
  for i in range(3):
    st = seg(st, jax.random.PRNGKey(i))
  lo = jax.tree.map(np.asarray, st.lo_buf.data)
  b = quick.jit(lambda s, k: tr.algo.low_batch(tr, s, k))(st, jax.random.PRNGKey(7))
  # her_ratio 1: every goal is s2[j] - s[i] for a step j >= i of the same env and segment
  n, c = 2, 10
  for k in range(64):
    s_in = np.asarray(b.obs[k, :5])
    g = np.asarray(b.obs[k, 5:])
    i = int(np.nonzero((np.abs(lo["action"][:60] - np.asarray(b.action[k])).sum(1) == 0))[0][0])
    base, step = i - (i % (n * c)), (i % (n * c)) // n
    later = [base + j * n + i % n for j in range(step, c)]
    assert any(np.allclose(lo["next_obs"][j, :2] - lo["obs"][i, :2], g, atol=1e-5) for j in later)
    assert s_in[0] == 0.0 and s_in[1] == 0.0  # the low level still has its x, y zeroed
  assert set(np.unique(np.asarray(b.reward))) <= {0.0, -1.0}
  hb = quick.jit(lambda s, k: tr.algo.high_sample(tr, s, k))(st, jax.random.PRNGKey(8))
  r, d = np.asarray(hb.reward), np.asarray(hb.discount)
  assert set(np.unique(r)) <= {0.0, -1.0, -10.0} and (d[r == -10.0] == 0).all()
  assert (r == -10.0).any()  # every subgoal was tested; the untrained low level misses some


def test_hac_trains_with_bounded_critics():
  tr = _trainer()
  st, m = quick.jit(tr.train)(jax.random.PRNGKey(2))
  for k, v in m.items():
    assert np.isfinite(np.asarray(v)).all(), k
  b = tr.algo.high_sample(tr, st, jax.random.PRNGKey(3))
  q1, q2 = tr.hi_nets.q(st.hi.critic, b.obs, b.action)
  h = 100 // 10
  assert float(jnp.min(q1)) >= -h and float(jnp.max(q1)) <= 0.0
  assert st.hi.critic_target is not None and tr.hi_nets.use_targets is False


def test_bounded_critic_starts_at_q_init_and_clips_its_targets():
  """HAC's reference critic (critic.py): -H sigmoid(f + offset) reads q_init where its MLP
  outputs f = 0, and its TD targets are clipped to [-H, 0]."""
  for q_init in (-0.067, -3.0):
    crit = td3.TwinCritic((8,), bound=10.0, q_init=q_init)
    p = crit.init(jax.random.PRNGKey(0), jnp.zeros((1, 3)), jnp.zeros((1, 2)))
    p = jax.tree.map(jnp.zeros_like, p)  # f = 0 for every input
    q1, q2 = crit.apply(p, jnp.ones((4, 3)), jnp.ones((4, 2)))
    np.testing.assert_allclose(q1, q_init, rtol=1e-5)
    np.testing.assert_allclose(q2, q_init, rtol=1e-5)
  assert td3.bounded_offset(10.0, None) == 0.0  # no q_init: -H / 2 at f = 0
  nets = TD3Nets(3, 2, (-1.0, -1.0), (1.0, 1.0), (8,), "mse", q_bound=10.0, q_init=-0.067,
                 use_targets=False)
  st = td3_init(nets, jax.random.PRNGKey(1), TD3Hyper())
  obs = jnp.ones((3, 3))
  b = Batch(obs=obs, action=jnp.zeros((3, 2)), reward=jnp.array([-25.0, 0.0, -1.0]),
            next_obs=obs, discount=jnp.array([0.0, 0.0, 1.0]))
  y = np.asarray(td3_target(nets, st, b, jax.random.PRNGKey(2), TD3Hyper()))
  assert y[0] == -10.0 and y[1] == 0.0  # a penalty below the range is clipped to -H
  assert -10.0 <= y[2] < -1.0
  unclipped = TD3Nets(3, 2, (-1.0, -1.0), (1.0, 1.0), (8,), "mse", use_targets=False)
  st_u = td3_init(unclipped, jax.random.PRNGKey(1), TD3Hyper())
  assert float(td3_target(unclipped, st_u, b, jax.random.PRNGKey(2), TD3Hyper())[0]) == -25.0


def test_hac_learns_the_point_mazes_first_goal():
  """HAC as the runner builds it (`env=pointmaze algo=hac`: the reference's squared TD error
  and optimistic critic initialisation, 4 envs, 128-128) on the real MJX point U-maze, 2 seeds
  vmapped for 24k steps: at least one seed has success >= 0.8 at (16, 0) at the last evaluation,
  and at the first (4k steps, 1.5k after the warm-up) the seeds' mean success there is at most
  0.5. When written, the two seeds read 0, 0, 1.0, 0, 0, 1.0 and 0, 0, 0, 0.8, 0.8, 1.0.

  With a Huber loss and critics starting at -H / 2, HAC's high critic saturated at 0
  within 6k steps on this maze, and none of 4 seeds had a successful episode on any goal to
  48k (docs/results/point/README.md, HAC). With the reference's critics 4 of 4 seeds reached
  0.8 at (16, 0) by 18k in that run, and 3 of 4 by 20k in another (one peaked at 0.5); success
  oscillates between evaluations, so the test asks for one of two seeds. Flat TD3 and HIRO need
  ~20k."""
  cfg = run.compose(["env=pointmaze", "algo=hac", "steps=24000", "eval_every=4000",
                     "eval_episodes=10"])
  env, trainer, hyper, _ = run.build(cfg)
  assert trainer.cfg.critic_loss == "mse" and trainer.hi_nets.q_init == -0.067
  keys = jax.random.split(jax.random.PRNGKey(0), 2)
  _, m = jax.jit(jax.vmap(trainer.train, in_axes=(0, None)))(keys, hyper)
  succ = np.asarray(m["success"])[:, :, env.eval_goal_names.index("16,0")]  # (seeds, blocks)
  assert succ[:, 0].mean() <= 0.5, succ
  assert succ[:, -1].max() >= 0.8, succ
  for k in ("lo_critic", "lo_actor", "hi_critic", "hi_actor"):
    assert np.isfinite(np.asarray(m[k])).all()
