"""HiRL (docs/tasks.md §3): HIRO plus a student high level. After `t_init` env steps of HIRO, every
phase of `t_student` steps starts a fresh student, trains it on the same (relabeled) high-level
batches by TD plus distillation from the high level (eq. 6, 9), lets it propose a share of the
subgoals (eq. 12, multi-policy interaction) and at the phase's end merges it into the high level
(eq. 10-11: theta_h <- beta theta_s + (1 - beta) theta_h). The equations are hirl_jax/hirl.py.

    HiRL()                    # algo=hirl
    HiRL(relabel=False)       # algo=hirl_norelabel: the student samples the newest transitions
    HiRL(multi_policy=False)  # algo=hirl_noex: only the high level proposes subgoals
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp

from hirl_jax import hirl
from hirl_jax.learner import actor_step, critic_step, td3_init
from hirl_jax.algos.hiro import Hiro
from hirl_jax.buffer import buffer_sample, buffer_sample_recent

STUDENT_INITS = ("fresh", "teacher")
# The student's random numbers are folded off the keys HIRO's code path would use anyway, with
# this tag (not a small integer: fold_in(k, i) equals split(k, n)[i]), so that HiRL with its
# additions switched off (beta 0, p_threshold 1) draws HIRO's random numbers and is HIRO up to
# float rounding (tests/test_hirl.py).
STUDENT_STREAM = 0x53545544


@dataclasses.dataclass(frozen=True)
class HiRL(Hiro):
  name: str = "hirl"
  t_init: int = 200_000  # env steps of plain HIRO before the first student
  t_student: int = 100_000  # env steps per student phase
  multi_policy: bool = True  # eq. 12: the student proposes subgoals (False for hirl_noex)
  recent_window: int = 10_000  # without relabel: the student samples the newest high transitions
  merge_targets: bool = True  # eq. 10-11 applied to the target networks as well
  student_init: str = "fresh"  # docs/tasks.md §3: each phase's student is a new random init; "teacher"
  # starts it as a copy of the high level (networks and targets; fresh Adam states), so that the
  # merge interpolates between a network and its own fine-tuned copy (docs/deviations.md)

  loss_names: ClassVar[tuple[str, ...]] = Hiro.loss_names + ("student_critic", "student_actor")
  variant_fields: ClassVar[tuple[str, ...]] = ("relabel", "multi_policy")

  def validate(self, env, cfg) -> None:
    super().validate(env, cfg)
    s = cfg.steps_per_iter
    if self.student_init not in STUDENT_INITS:
      raise ValueError(f"student_init={self.student_init!r}: allowed: {list(STUDENT_INITS)}")
    for k in ("t_init", "t_student"):
      v = getattr(self, k)
      if v <= 0 or v % s:
        raise ValueError(f"{k}={v!r}: must be a positive multiple of the env steps per "
                         f"iteration ({s})")
    if self.t_init + self.t_student > cfg.total_steps:
      raise ValueError(f"t_init={self.t_init!r}: + t_student={self.t_student} must be <= "
                       f"total_steps={cfg.total_steps}: no student phase would fit the run")
    if not 0 < self.recent_window <= cfg.buffer_size:
      raise ValueError(f"recent_window={self.recent_window!r}: must be in [1, buffer_size="
                       f"{cfg.buffer_size}]")

  # Phases -----------------------------------------------------------------------------------
  def n_phases(self, total_steps: int) -> int:
    """Phase k runs from t_init + k t_student to t_init + (k + 1) t_student; a phase that cannot
    finish by total_steps is not started. Each merge's beta depends on this count."""
    return max((total_steps - self.t_init) // self.t_student, 0)

  def merge_steps(self, total_steps: int) -> tuple[int, ...]:
    """The env steps at which phases end and their students are merged."""
    return tuple(self.t_init + k * self.t_student
                 for k in range(1, self.n_phases(total_steps) + 1))

  def merge_beta(self, k, hp, n_phases: int):
    """beta of the merge that ends phase k (1 .. n_phases): beta_start at the first merge,
    beta_end at the last, linear in between (docs/hirl-defaults.md)."""
    return hirl.beta_schedule((k - 1) / max(n_phases - 1, 1), hp.beta_start, hp.beta_end)

  def init_high(self, tr, key, hyper):
    k_hi, k_student = jax.random.split(key)  # the student is replaced when a phase starts
    return td3_init(tr.hi_nets, k_hi, hyper.hi), td3_init(tr.hi_nets, k_student, hyper.hi)

  def start_phase(self, tr, st):
    """A fresh student (params and Adam state) from a key folded off the iteration's, which
    leaves the loop's own stream as HIRO's; with student_init="teacher" its networks and
    targets are the high level's (Adam's state is fresh either way)."""
    student = td3_init(tr.hi_nets, jax.random.fold_in(st.key, STUDENT_STREAM), st.hyper.hi)
    if self.student_init == "teacher":
      student = student.replace(actor=st.hi.actor, critic=st.hi.critic,
                                actor_target=st.hi.actor_target,
                                critic_target=st.hi.critic_target)
    return st.replace(student=student)

  def end_phase(self, tr, st, k):
    """Phase k ends: its student is merged into the high level (eq. 10-11)."""
    beta = self.merge_beta(k, st.hyper, self.n_phases(tr.cfg.total_steps))
    merge = lambda h, s: hirl.eq10_11_merge(h, s, beta)
    hi, stu = st.hi, st.student
    hi = hi.replace(actor=merge(hi.actor, stu.actor), critic=merge(hi.critic, stu.critic))
    if self.merge_targets:
      hi = hi.replace(actor_target=merge(hi.actor_target, stu.actor_target),
                      critic_target=merge(hi.critic_target, stu.critic_target))
    return st.replace(hi=hi)

  def _phases_end(self, tr):
    return self.t_init + self.n_phases(tr.cfg.total_steps) * self.t_student

  def iteration_start(self, tr, st, t):
    """A student acts only inside a phase; a phase starting at t gets a fresh one."""
    student_on = (t >= self.t_init) & (t < self._phases_end(tr))
    phase_start = student_on & ((t - self.t_init) % self.t_student == 0)
    with jax.named_scope("new_student"):
      st = jax.lax.cond(phase_start, lambda s: self.start_phase(tr, s), lambda s: s, st)
    return st, student_on

  def iteration_end(self, tr, st, t):
    """The phase that ends with this iteration's updates is merged now."""
    t_next = t + tr.cfg.steps_per_iter
    k_end = (t_next - self.t_init) // self.t_student
    phase_end = ((t_next > self.t_init) & (t_next <= self._phases_end(tr))
                 & ((t_next - self.t_init) % self.t_student == 0))
    with jax.named_scope("merge"):
      return jax.lax.cond(phase_end, lambda s, k: self.end_phase(tr, s, k), lambda s, _: s, st,
                          k_end)

  def iteration_logs(self, tr, counts):
    """The share of the iteration's subgoals the student proposed."""
    return {"student_subgoals": counts["student"] / (tr.cfg.segments_per_iter * tr.cfg.num_envs)}

  def params(self, st):
    return super().params(st) + [st.student.actor, st.student.critic]

  # Acting and learning ----------------------------------------------------------------------
  def proposed_subgoal(self, tr, st, obs, key, student_on):
    mean, from_student = super().proposed_subgoal(tr, st, obs, key, student_on)
    if not self.multi_policy:
      return mean, from_student
    from_student = hirl.eq12_subgoal_source(key, mean.shape[0], st.hyper.p_threshold, student_on)
    student_mean = tr.hi_nets.act(st.student.actor, obs)
    return jnp.where(from_student[:, None], student_mean, mean), from_student

  def update_high(self, tr, st, key, t):
    """The high level's TD3 updates and the student's (eq. 6, 9) in lockstep, with the keys of
    HIRO's high-level updates. Both use the same sampled, relabeled batch, so the correction is
    computed once; without relabel the student samples its own batch from the newest
    `recent_window` high transitions."""
    cfg, nets, hp = tr.cfg, tr.hi_nets, st.hyper
    b = cfg.batch_size
    alpha_q = hirl.alpha_q_schedule(((t - self.t_init) % self.t_student) / self.t_student,
                                    hp.alpha_q_max)

    def critic_body(carry, k):
      hi, stu = carry
      k_s, k_h = jax.random.split(k)
      k_s, k_r = jax.random.split(k_s)
      k_st, k_w = jax.random.split(jax.random.fold_in(k, STUDENT_STREAM))
      with jax.named_scope("sample"):
        batch = s_batch = self.high_batch(tr, st, buffer_sample(st.hi_buf, k_s, b), k_r)
        if not self.relabel:
          s_batch = self.high_batch(
              tr, st, buffer_sample_recent(st.hi_buf, k_w, b, self.recent_window), k_r)
      with jax.named_scope("critic"):
        qh1, qh2 = nets.q(hi.critic, s_batch.obs, s_batch.action)  # before hi's step: a teacher
        hi, l_h = critic_step(nets, hi, batch, k_h, hp.hi)
      eq9 = lambda q1, q2, y: hirl.eq9_student_critic_loss(q1, q2, y, qh1, qh2, alpha_q, nets.loss)
      with jax.named_scope("student_critic"):
        stu, l_s = critic_step(nets, stu, s_batch, k_st, hp.hi, loss_of_q=eq9)
      return (hi, stu), (l_h, l_s, batch.obs, s_batch.obs)

    def body(carry, k):
      k_c, _ = jax.random.split(k)  # td3_updates' actor key, which the actor step never uses
      (hi, stu), (l_h, l_s, obs, s_obs) = jax.lax.scan(
          critic_body, carry, jax.random.split(k_c, cfg.policy_delay))
      with jax.named_scope("actor"):
        pi_h = nets.act(hi.actor, s_obs[-1])
        hi, a_h = actor_step(nets, hi, obs[-1], hp.hi)
      eq6 = lambda a, q1: hirl.eq6_student_actor_loss(q1, pi_h, a, hp.alpha_pi)
      with jax.named_scope("student_actor"):
        stu, a_s = actor_step(nets, stu, s_obs[-1], hp.hi, loss_of_action=eq6)
      return (hi, stu), (l_h.mean(), a_h, l_s.mean(), a_s)

    (hi, stu), (l_h, a_h, l_s, a_s) = jax.lax.scan(
        body, (st.hi, st.student), jax.random.split(key, tr.n_hi_updates // cfg.policy_delay))
    return st.replace(hi=hi, student=stu), {
        "hi_critic": l_h.mean(), "hi_actor": a_h.mean(), "student_critic": l_s.mean(),
        "student_actor": a_s.mean()}
