"""HiRL (SPEC §3): the equations, the phases, the merge, multi-policy interaction."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from hirl_jax import hirl
from hirl_jax.agent import TD3Hyper, TD3Nets, actor_step, td3_init
from hirl_jax.train import Hyper, config_for_algo, make_train, stack_hypers

S = 2 * 10 * 2  # env steps per iteration in the tiny config (2 segments x c x 2 envs)
T_INIT, T_STUDENT = 10 * S, 5 * S


def tiny(algo="hirl", **kw):
  env = envs.make("pointmaze", episode_length=100)
  cfg = config_for_algo(algo, **{**dict(
      total_steps=20 * S, eval_every=10 * S, warmup_steps=4 * S, eval_episodes=2, batch_size=32,
      buffer_size=2_000, hidden_lo=(32, 32), hidden_hi=(32, 32), num_envs=2, update_ratio=0.5,
      t_init=T_INIT, t_student=T_STUDENT, recent_window=50), **kw})
  return make_train(env, cfg)


def test_equations_by_hand():
  pi_h = jnp.array([[1.0, 2.0], [0.0, -1.0]])
  pi_s = jnp.array([[0.0, 0.0], [1.0, 1.0]])
  # eq. 5: mean over the batch of the squared distance: ((1 + 4) + (1 + 4)) / 2
  assert float(hirl.eq5_policy_distillation(pi_h, pi_s)) == pytest.approx(5.0)
  # eq. 6: -mean Q + alpha_pi eq. 5
  q = jnp.array([3.0, 5.0])
  assert float(hirl.eq6_student_actor_loss(q, pi_h, pi_s, 0.5)) == pytest.approx(-4.0 + 2.5)
  # eq. 8: ((1-0)^2 + (2-4)^2 + (0-3)^2 + (1-1)^2) / 2 = 7
  qh1, qh2 = jnp.array([1.0, 0.0]), jnp.array([2.0, 1.0])
  qs1, qs2 = jnp.array([0.0, 3.0]), jnp.array([4.0, 1.0])
  assert float(hirl.eq8_critic_distillation(qh1, qh2, qs1, qs2)) == pytest.approx(7.0)
  # eq. 9 = eq. 7 (MSE: mean of 1/2 (q1-y)^2 + 1/2 (q2-y)^2) + alpha_Q eq. 8
  y = jnp.array([1.0, 1.0])
  td = (0.5 * (1 + 4) + 0.5 * (9 + 0)) / 2
  assert float(hirl.eq9_student_critic_loss(qs1, qs2, y, qh1, qh2, 0.25)) == pytest.approx(
      td + 0.25 * 7.0)
  # eq. 10-11 on a pytree
  merged = hirl.eq10_11_merge({"w": jnp.array([1.0, 2.0])}, {"w": jnp.array([3.0, 6.0])}, 0.25)
  np.testing.assert_allclose(np.asarray(merged["w"]), [1.5, 3.0])
  # schedules: alpha_Q starts at 0 and rises; beta falls
  assert float(hirl.alpha_q_schedule(0.0, 2.0)) == 0.0
  assert float(hirl.alpha_q_schedule(0.5, 2.0)) == pytest.approx(1.0)
  assert float(hirl.beta_schedule(0.0, 0.5, 0.1)) == pytest.approx(0.5)
  assert float(hirl.beta_schedule(1.0, 0.5, 0.1)) == pytest.approx(0.1)


def test_subgoal_source_eq12():
  key = jax.random.PRNGKey(0)
  assert not hirl.eq12_subgoal_source(key, 1000, 1.0, True).any()
  assert hirl.eq12_subgoal_source(key, 1000, 0.0, True).all()
  assert not hirl.eq12_subgoal_source(key, 1000, 0.0, False).any()  # no student, no student
  frac = float(hirl.eq12_subgoal_source(key, 10_000, 0.3, True).mean())
  assert abs(frac - 0.7) < 0.02


def test_distillation_pulls_the_student_and_vanishes_at_alpha_zero():
  nets = TD3Nets(7, 2, (-10.0, -10.0), (10.0, 10.0), (32, 32))
  hp = TD3Hyper(actor_lr=1e-3)
  hi = td3_init(nets, jax.random.PRNGKey(1), hp)
  stu = td3_init(nets, jax.random.PRNGKey(2), hp)
  obs = jax.random.normal(jax.random.PRNGKey(3), (64, 7))
  pi_h = nets.act(hi.actor, obs)

  @jax.jit
  def steps(stu, alpha):
    eq6 = lambda a, q1: hirl.eq6_student_actor_loss(q1, pi_h, a, alpha)
    return jax.lax.fori_loop(
        0, 20, lambda i, s: actor_step(nets, s, obs, hp, loss_of_action=eq6)[0], stu)

  gap = lambda s: float(hirl.eq5_policy_distillation(pi_h, nets.act(s.actor, obs)))
  assert gap(steps(stu, 1.0)) < 0.5 * gap(stu)
  # alpha_pi = 0: the student's step is exactly TD3's plain actor step
  plain = jax.jit(lambda s: jax.lax.fori_loop(
      0, 20, lambda i, s: actor_step(nets, s, obs, hp)[0], s))(stu)
  for a, b in zip(jax.tree.leaves(steps(stu, 0.0).actor), jax.tree.leaves(plain.actor)):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def _run_iterations_vmapped(trainer, hypers, until):
  """States after each iteration up to env step `until`, one seed per hyper setting (same key)."""
  n = len(hypers)
  st = jax.jit(jax.vmap(trainer.init))(jnp.stack([jax.random.PRNGKey(4)] * n),
                                       stack_hypers(hypers))
  it = jax.jit(jax.vmap(trainer.iteration, in_axes=(0, None)))
  states, logs = [], []
  for i in range(until // S):
    st, log = it(st, jnp.int32(i))
    states.append(st)
    logs.append(log)
  return states, logs


def test_phases_merge_in_the_loop_with_the_scheduled_beta():
  """Two phases fit (t_init 10S, t_student 4S, 20S in all: phases 10S-14S and 14S-18S; the
  tail 18S-20S starts none). Three settings share one key: beta = 0 at both merges (no-op
  merges: the reference), beta_start = 0.4 at the first merge only, beta_end = 0.2 at the last
  merge only. Each must equal the reference at every step before its merge (so nothing merges
  at t_init or elsewhere) and, right after it, beta theta_s + (1 - beta) theta_h of the
  reference's state at that iteration."""
  trainer = tiny("hirl", t_student=4 * S)
  assert trainer.n_phases == 2
  hypers = [Hyper(beta_start=0.0, beta_end=0.0), Hyper(beta_start=0.4, beta_end=0.0),
            Hyper(beta_start=0.0, beta_end=0.2)]
  states, logs = _run_iterations_vmapped(trainer, hypers, trainer.cfg.total_steps)
  leaves = lambda p, j: np.concatenate([np.ravel(x[j]) for x in jax.tree.leaves(p)])
  parts = ("actor", "critic", "actor_target", "critic_target")
  end1, end2 = (T_INIT + 4 * S) // S - 1, (T_INIT + 8 * S) // S - 1  # iterations ending phases
  for j, merge_at, beta in ((1, end1, 0.4), (2, end2, 0.2)):
    for i in range(merge_at):
      for part in parts:
        np.testing.assert_array_equal(leaves(getattr(states[i].hi, part), j),
                                      leaves(getattr(states[i].hi, part), 0), err_msg=f"{i}")
    ref = states[merge_at]
    for part in parts:
      h, s = leaves(getattr(ref.hi, part), 0), leaves(getattr(ref.student, part), 0)
      np.testing.assert_allclose(leaves(getattr(ref.hi, part), j), beta * s + (1 - beta) * h,
                                 rtol=1e-6, atol=1e-7)
  assert float(trainer.merge_beta(1, hypers[1])) == pytest.approx(0.4)
  assert float(trainer.merge_beta(2, hypers[2])) == pytest.approx(0.2)
  # a fresh student at each phase start, and the student acts only inside the phases
  frac = np.array([np.asarray(l["student_subgoals"])[0] for l in logs])
  i_start, i_tail = T_INIT // S, (T_INIT + 8 * S) // S
  assert (frac[:i_start] == 0).all() and (frac[i_tail:] == 0).all()
  assert frac[i_start:i_tail].mean() > 0.2
  for i in (i_start, i_start + 4):
    assert not np.allclose(leaves(states[i - 1].student.actor, 0),
                           leaves(states[i].student.actor, 0))
  assert np.isfinite([float(np.asarray(l["student_critic"])[0]) for l in logs[i_start:]]).all()


def test_no_phase_fits_is_a_clear_error():
  with pytest.raises(ValueError, match="t_init=.*no student phase would fit"):
    tiny("hirl", t_init=18 * S)


def test_p_threshold_decides_who_acts():
  """p_threshold = 1: only the high level proposes subgoals; 0: only the student (after
  t_init; before it no student exists). One vmapped program over the two values."""
  trainer = tiny("hirl")
  hyper = stack_hypers([Hyper(p_threshold=1.0), Hyper(p_threshold=0.0)])
  keys = jnp.stack([jax.random.PRNGKey(5)] * 2)
  _, m = jax.jit(jax.vmap(trainer.train))(keys, hyper)
  frac = np.asarray(m["student_subgoals"])  # (2 settings, 2 blocks); block 2 is all after t_init
  assert frac[0].tolist() == [0.0, 0.0]
  assert frac[1, 0] == 0.0 and frac[1, 1] == 1.0
  for k in ("hi_critic", "hi_actor", "student_critic", "student_actor", "lo_critic"):
    assert np.isfinite(np.asarray(m[k])).all(), k


@pytest.mark.parametrize("algo", ["hirl_noex", "hirl_norelabel", "td3"])
def test_variants_train_with_finite_losses(algo):
  trainer = tiny(algo)
  _, m = jax.jit(trainer.train)(jax.random.PRNGKey(6))
  for k, v in m.items():
    assert np.isfinite(np.asarray(v)).all(), k
  if algo == "hirl_noex":
    assert float(np.asarray(m["student_subgoals"]).max()) == 0.0
    assert float(np.asarray(m["student_critic"])[-1]) != 0.0  # the student still trains
