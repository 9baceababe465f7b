"""HiRL (docs/tasks.md §3): the equations, the phases, the merge, multi-policy interaction."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import quick
from doubles import FreePointMaze
from hirl_jax import hirl
from hirl_jax.learner import TD3Hyper, TD3Nets, actor_step, td3_init
from hirl_jax import algos
from hirl_jax.algos.hirl import STUDENT_STREAM
from hirl_jax.train import Hyper, make_train, stack_hypers

S = 2 * 10 * 2  # env steps per iteration in the tiny config (2 segments x c x 2 envs)
T_INIT, T_STUDENT = 10 * S, 5 * S


def tiny(algo="hirl", **kw):
  env = FreePointMaze(episode_length=100)  # the point maze's test double (tests/doubles.py)
  cfg = algos.train_config(algo, **{**dict(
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

  @quick.jit
  def steps(stu, alpha):
    eq6 = lambda a, q1: hirl.eq6_student_actor_loss(q1, pi_h, a, alpha)
    return jax.lax.fori_loop(
        0, 20, lambda i, s: actor_step(nets, s, obs, hp, loss_of_action=eq6)[0], stu)

  gap = lambda s: float(hirl.eq5_policy_distillation(pi_h, nets.act(s.actor, obs)))
  assert gap(steps(stu, 1.0)) < 0.5 * gap(stu)
  # alpha_pi = 0: the student's step is exactly TD3's plain actor step
  plain = quick.jit(lambda s: jax.lax.fori_loop(
      0, 20, lambda i, s: actor_step(nets, s, obs, hp)[0], s))(stu)
  for a, b in zip(jax.tree.leaves(steps(stu, 0.0).actor), jax.tree.leaves(plain.actor)):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def _run_iterations_vmapped(trainer, hypers, until):
  """States after each iteration up to env step `until`, one seed per hyper setting (same key)."""
  n = len(hypers)
  st = quick.jit(jax.vmap(trainer.init))(jnp.stack([jax.random.PRNGKey(4)] * n),
                                         stack_hypers(hypers))
  it = quick.jit(jax.vmap(trainer.iteration, in_axes=(0, None)))
  states, logs = [], []
  for i in range(until // S):
    st, log = it(st, jnp.int32(i))
    states.append(st)
    logs.append(log)
  return states, logs


# Six settings of one tiny run (same key), vmapped; two phases fit (t_init 10S, t_student 4S,
# 20S in all: phases 10S-14S and 14S-18S; the tail 18S-20S starts none):
# 0: beta = 0 at both merges (no-op merges: the reference); 1: beta_start = 0.4 at the first
# merge only; 2: beta_end = 0.2 at the last merge only; 3: the defaults; 4: frozen learners
# (learning rates 0, and tau 0 so that no target moves: tau theta + (1 - tau) theta rounds to
# theta only where the compiler fuses it into one FMA), no high-level noise and only the
# student proposing (p_threshold 0);
# 5: only the high level proposing (p_threshold 1).
FROZEN = Hyper(p_threshold=0.0, hi=TD3Hyper(actor_lr=0.0, critic_lr=0.0, tau=0.0,
                                            explore_noise=0.0))
PHASE_HYPERS = [Hyper(beta_start=0.0, beta_end=0.0), Hyper(beta_start=0.4, beta_end=0.0),
                Hyper(beta_start=0.0, beta_end=0.2), Hyper(), FROZEN, Hyper(p_threshold=1.0)]
I_START, I_TAIL = T_INIT // S, (T_INIT + 8 * S) // S  # first phase's and the tail's iterations
PHASE_STARTS = (I_START, I_START + 4)


@functools.lru_cache(maxsize=1)
def _phase_run():
  trainer = tiny("hirl", t_student=4 * S)
  assert trainer.n_phases == 2
  return (trainer, *_run_iterations_vmapped(trainer, PHASE_HYPERS, trainer.cfg.total_steps))


def _leaves(p, j):
  return np.concatenate([np.ravel(x[j]) for x in jax.tree.leaves(p)])


def test_phases_merge_in_the_loop_with_the_scheduled_beta():
  """Settings 1 and 2 must equal the reference at every step before their merge (so nothing
  merges at t_init or elsewhere) and, right after it, beta theta_s + (1 - beta) theta_h of the
  reference's state at that iteration."""
  trainer, states, logs = _phase_run()
  parts = ("actor", "critic", "actor_target", "critic_target")
  end1, end2 = (T_INIT + 4 * S) // S - 1, (T_INIT + 8 * S) // S - 1  # iterations ending phases
  for j, merge_at, beta in ((1, end1, 0.4), (2, end2, 0.2)):
    for i in range(merge_at):
      for part in parts:
        np.testing.assert_array_equal(_leaves(getattr(states[i].hi, part), j),
                                      _leaves(getattr(states[i].hi, part), 0), err_msg=f"{i}")
    ref = states[merge_at]
    for part in parts:
      h, s = _leaves(getattr(ref.hi, part), 0), _leaves(getattr(ref.student, part), 0)
      np.testing.assert_allclose(_leaves(getattr(ref.hi, part), j), beta * s + (1 - beta) * h,
                                 rtol=1e-6, atol=1e-7)
  assert float(trainer.algo.merge_beta(1, PHASE_HYPERS[1], trainer.n_phases)) == pytest.approx(0.4)
  assert float(trainer.algo.merge_beta(2, PHASE_HYPERS[2], trainer.n_phases)) == pytest.approx(0.2)
  # the student acts only inside the phases, and trains there
  frac = np.array([np.asarray(l["student_subgoals"])[3] for l in logs])
  assert (frac[:I_START] == 0).all() and (frac[I_TAIL:] == 0).all()
  assert frac[I_START:I_TAIL].mean() > 0.2
  assert np.isfinite([float(np.asarray(l["student_critic"])[3]) for l in logs[I_START:]]).all()


def test_students_are_fresh_at_phase_starts_only():
  """With frozen learners (setting 4) the student changes only when a phase starts, and then
  equals td3_init from the key the loop split at that iteration. Adam's state is reset with
  it: the default setting's student step counters restart at each phase start."""
  trainer, states, _ = _phase_run()
  parts = ("actor", "critic", "actor_target", "critic_target")
  for i in range(1, len(states)):
    fresh = i in PHASE_STARTS
    for part in parts:
      same = np.array_equal(_leaves(getattr(states[i].student, part), 4),
                            _leaves(getattr(states[i - 1].student, part), 4))
      assert same != fresh, (i, part)
    if fresh:
      key_before = states[i - 1].key[4]
      want = quick.jit(lambda k: td3_init(trainer.hi_nets, k, FROZEN.hi))(
          jax.random.fold_in(key_before, STUDENT_STREAM))  # compiled as the loop is: same bits
      for part in parts:
        np.testing.assert_array_equal(_leaves(getattr(states[i].student, part), 4),
                                      np.concatenate([np.ravel(x) for x in
                                                      jax.tree.leaves(getattr(want, part))]))
  n_hi = trainer.n_hi_updates
  count = lambda i, part: int(getattr(states[i].student, f"{part}_opt").count[3])
  for i in range(1, len(states)):
    for part, n in (("critic", n_hi), ("actor", n_hi // trainer.cfg.policy_delay)):
      if i in PHASE_STARTS:
        assert count(i, part) == n, (i, part)
      elif i >= 4:  # after the warm-up (4S steps) every iteration takes n steps
        assert count(i, part) == count(i - 1, part) + n, (i, part)


def test_teacher_init_students_start_as_copies_of_the_high_level():
  """student_init="teacher": at each phase start the student's networks and targets are the
  high level's as they are then, and its Adam state is fresh. With frozen learners (setting 0)
  it stays that copy through the iteration; with learning (setting 1) a phase start replaces
  a student that has drifted from the high level by a copy of it. A value other than the two
  is refused by name."""
  trainer = tiny("hirl", t_student=4 * S, student_init="teacher")
  states, _ = _run_iterations_vmapped(trainer, [FROZEN, Hyper()], PHASE_STARTS[1] * S + S)
  parts = ("actor", "critic", "actor_target", "critic_target")
  for i in PHASE_STARTS:
    for part in parts:
      np.testing.assert_array_equal(_leaves(getattr(states[i].student, part), 0),
                                    _leaves(getattr(states[i].hi, part), 0), err_msg=f"{i} {part}")
  n_hi = trainer.n_hi_updates
  i = PHASE_STARTS[1]
  for part, n in (("critic", n_hi), ("actor", n_hi // trainer.cfg.policy_delay)):
    assert int(getattr(states[i].student, f"{part}_opt").count[1]) == n, part
  # learning (setting 1): where the old student and the merged high level differ, a phase
  # start replaces the student by that high level, with Adam's step counts at 0
  before = jax.tree.map(lambda x: x[1], states[i - 1])
  after = quick.jit(lambda s: trainer.algo.start_phase(trainer, s))(before)
  for part in parts:
    h = np.concatenate([np.ravel(x) for x in jax.tree.leaves(getattr(before.hi, part))])
    assert not np.array_equal(np.concatenate([np.ravel(x) for x in jax.tree.leaves(
        getattr(before.student, part))]), h), part
    np.testing.assert_array_equal(np.concatenate([np.ravel(x) for x in jax.tree.leaves(
        getattr(after.student, part))]), h, err_msg=part)
  assert int(after.student.actor_opt.count) == int(after.student.critic_opt.count) == 0
  with pytest.raises(ValueError, match="student_init='copy'.*allowed: \\['fresh', 'teacher'\\]"):
    tiny("hirl", student_init="copy")


def test_hirl_with_its_additions_off_is_hiro():
  """beta 0 at both merges and p_threshold 1 (the student never acts): from the same key, HiRL's
  program draws HIRO's random numbers and leaves both levels' networks and optimisers, both
  buffers and the envs as HIRO's, through both phases, their fresh students and their merges.
  Not bit for bit: the two programs compile differently (the student's steps sit beside the
  high level's), so from the first update the floats differ in their last bits: measured here,
  by at most 1.5e-6 of a part's scale, while the defaults (the same run's second setting,
  identical until t_init) end 0.15 to 0.75 of its scale away."""
  hirl_run = tiny("hirl", t_student=4 * S)
  hiro_run = tiny("hiro", t_student=4 * S)
  off = Hyper(beta_start=0.0, beta_end=0.0, p_threshold=1.0)
  until = hirl_run.cfg.total_steps
  hirl_states, _ = _run_iterations_vmapped(hirl_run, [off, Hyper()], until)
  hiro_states, _ = _run_iterations_vmapped(hiro_run, [Hyper(), Hyper()], until)

  def gaps(i, j):
    """Per part: the largest |HiRL - HIRO| of setting j after iteration i, over the part's
    largest |HIRO| (integer leaves, the keys among them, must match exactly: inf if not)."""
    a, b = hirl_states[i], hiro_states[i]
    out = {}
    for name in ("lo", "hi", "lo_buf", "hi_buf", "env", "key"):
      gap, scale = 0.0, 1e-30
      for x, y in zip(jax.tree.leaves(getattr(a, name)), jax.tree.leaves(getattr(b, name))):
        x, y = np.asarray(x)[j], np.asarray(y)[j]
        if not np.issubdtype(y.dtype, np.floating):
          gap = max(gap, 0.0 if np.array_equal(x, y) else np.inf)
        elif y.size:
          gap = max(gap, float(np.abs(x - y).max()))
          scale = max(scale, float(np.abs(y).max()))
      out[name] = gap / scale
    return out

  for i in range(len(hirl_states)):
    assert max(gaps(i, 0).values()) < 1e-5, (i, gaps(i, 0))
  for i in range(I_START):  # the defaults before the first phase
    assert max(gaps(i, 1).values()) < 1e-5, (i, gaps(i, 1))
  end = gaps(len(hirl_states) - 1, 1)
  assert min(end[k] for k in ("lo", "hi", "lo_buf", "hi_buf")) > 1e-2, end


def test_student_subgoals_are_the_student_actors_output():
  """Setting 4: inside a phase every stored subgoal is the (frozen) student actor's output on
  its row's observation, and before t_init (after the warm-up) the high level's."""
  trainer, states, _ = _phase_run()
  rows_per_iter = trainer.cfg.segments_per_iter * trainer.cfg.num_envs
  buf = jax.tree.map(lambda x: np.asarray(x[4]), states[-1].hi_buf.data)
  def check(i, learner):
    sl = slice(i * rows_per_iter, (i + 1) * rows_per_iter)
    obs = np.concatenate([buf["states"][sl, 0], buf["task_goal"][sl]], -1)
    actor = jax.tree.map(lambda x: x[4], getattr(states[i], learner).actor)
    np.testing.assert_allclose(buf["subgoal"][sl], np.asarray(trainer.hi_nets.act(actor, obs)),
                               rtol=1e-6, atol=1e-6, err_msg=f"{i} {learner}")
  for i in range(I_START, I_TAIL):
    check(i, "student")
  for i in range(4, I_START):
    check(i, "hi")
  # the two proposers really differ, so the checks above tell them apart
  assert not np.allclose(_leaves(states[I_START].student.actor, 4),
                         _leaves(states[I_START].hi.actor, 4))


def test_no_phase_fits_is_a_clear_error():
  with pytest.raises(ValueError, match="t_init=.*no student phase would fit"):
    tiny("hirl", t_init=18 * S)


def test_p_threshold_decides_who_acts():
  """p_threshold = 1 (setting 5): only the high level proposes subgoals, phases or not;
  0 (setting 4): only the student, in every iteration of a phase, and the high level outside
  them (before t_init and in the tail no student exists). The same vmapped run as above."""
  _, _, logs = _phase_run()
  frac = np.array([np.asarray(l["student_subgoals"]) for l in logs])  # (iterations, settings)
  assert (frac[:, 5] == 0.0).all(), frac[:, 5]
  assert (frac[I_START:I_TAIL, 4] == 1.0).all() and (frac[:I_START, 4] == 0.0).all()
  assert (frac[I_TAIL:, 4] == 0.0).all(), frac[:, 4]
  for k in ("hi_critic", "hi_actor", "student_critic", "student_actor", "lo_critic"):
    assert np.isfinite(np.array([np.asarray(l[k])[5] for l in logs])).all(), k


@pytest.mark.parametrize("algo", ["hirl_noex", "td3"])  # hirl_norelabel: the test below
def test_variants_train_with_finite_losses(algo):
  trainer = tiny(algo)
  _, m = quick.jit(trainer.train)(jax.random.PRNGKey(6))
  for k, v in m.items():
    assert np.isfinite(np.asarray(v)).all(), k
  if algo == "hirl_noex":
    assert float(np.asarray(m["student_subgoals"]).max()) == 0.0
    assert float(np.asarray(m["student_critic"])[-1]) != 0.0  # the student still trains


def test_hirl_norelabel_student_samples_only_the_newest_window():
  """Inside the loop: the buffer's rows older than the newest recent_window (50) get a reward
  of 1e6. With frozen learners (learning rates 0, so nothing diverges) the high level, which
  samples the whole buffer, logs a huge TD loss; the student's stays at the normal scale.
  Before that, every level's losses stay finite in every iteration (the low level learns)."""
  trainer = tiny("hirl_norelabel")
  assert trainer.algo.recent_window == 50 and not trainer.algo.relabel
  st = quick.jit(trainer.init)(jax.random.PRNGKey(4),
                               Hyper(hi=TD3Hyper(actor_lr=0.0, critic_lr=0.0)))
  it = quick.jit(trainer.iteration)
  last = trainer.cfg.total_steps // S - 1  # inside the second phase
  for i in range(last):
    st, log = it(st, jnp.int32(i))
    for k, v in log.items():
      assert np.isfinite(np.asarray(v)).all(), (i, k)
  assert float(log["student_critic"]) != 0.0 and float(log["lo_critic"]) != 0.0
  rows_per_iter = trainer.cfg.segments_per_iter * trainer.cfg.num_envs
  old = int(st.hi_buf.size) + rows_per_iter - 50  # rows outside the window at update time
  assert old >= 20 and int(st.hi_buf.size) + rows_per_iter <= st.hi_buf.capacity
  data = dict(st.hi_buf.data)
  data["reward"] = data["reward"].at[:old].set(1e6)
  _, log = it(st.replace(hi_buf=st.hi_buf.replace(data=data)), jnp.int32(last))
  assert float(log["hi_critic"]) > 1e4, float(log["hi_critic"])
  assert float(log["student_critic"]) < 1e3, float(log["student_critic"])
