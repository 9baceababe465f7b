"""The whole training run as one jitted program: `make_train(env, config)`.

    trainer = make_train(envs.make("pointmaze"), TrainConfig(algo="hiro"))
    state, metrics = jax.jit(trainer.train)(key)               # one seed
    state, metrics = jax.jit(jax.vmap(trainer.train))(keys)    # a seed sweep in one program
    state, metrics = jax.jit(vmap_seeds(trainer.train))(keys)  # the same; 1 seed runs unbatched

Time is organised in *iterations* and *blocks*. One iteration collects `segments_per_iter`
segments of `c` env steps in every one of `num_envs` environments, adds them to the buffers and
then runs the updates those steps are owed under the paper's schedule (low critic every step,
low actor every 2; high critic every c steps, high actor every 2c), scaled by `update_ratio`.
A block is `eval_every` env steps of iterations followed by a noise-free evaluation. `train`
scans `block` over the run; the runner calls `block` itself to run long jobs in chunks.

Static configuration (shapes, schedules, algorithm switches) is `TrainConfig`, a frozen
dataclass; numeric hyperparameters are `Hyper`, a pytree whose leaves may be vmapped.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from hirl_jax import hac, hiro, hirl
from hirl_jax.agent import Batch, TD3Hyper, TD3Nets, TD3State, actor_step, critic_step, td3_init
from hirl_jax.buffer import (ReplayBuffer, buffer_add, buffer_init, buffer_sample,
                             buffer_sample_recent)

ALGOS = ("td3", "hac", "hiro", "hiro_norelabel", "hirl", "hirl_norelabel", "hirl_noex")
STUDENT_ALGOS = ("hirl", "hirl_norelabel", "hirl_noex")
STUDENT_INITS = ("fresh", "teacher")  # TrainConfig.student_init
# The student's random numbers are folded off the keys HIRO's code path would use anyway, with
# this tag (not a small integer: fold_in(k, i) equals split(k, n)[i]), so that HiRL with its
# additions switched off (beta 0, p_threshold 1) draws HIRO's random numbers and is HIRO up to
# float rounding (tests/test_hirl.py).
STUDENT_STREAM = 0x53545544

# `jax.jit(f, compiler_options=QUICK_COMPILE)`: XLA's CPU backend optimisation off (LLVM at -O0,
# no fusion emitters). Same float32 maths, not always the same bits. On the 2-core CPU of
# docs/ci-profile.md (session 8) training programs compiled ~30 % faster and ran ~2x slower:
# for smoke runs (experiments/run.py's compile=quick) and the tests' short programs.
QUICK_COMPILE = {"xla_backend_optimization_level": 0, "xla_cpu_use_fusion_emitters": False}


@dataclasses.dataclass(frozen=True)
class TrainConfig:
  """Static settings: they fix shapes or the program's structure (SPEC §2 defaults)."""

  algo: str = "hiro"
  num_envs: int = 1  # environments per seed, stepped in lockstep
  total_steps: int = 1_000_000  # env steps per seed, warm-up included
  eval_every: int = 50_000  # env steps per seed between evaluations
  eval_episodes: int = 50  # noise-free episodes per eval goal
  warmup_steps: int = 2_500  # random actions and no updates before this many env steps
  c: int = 10  # env steps per subgoal
  batch_size: int = 100
  buffer_size: int = 200_000  # per level, in that level's transitions
  hidden_lo: tuple[int, ...] = (300, 300)
  hidden_hi: tuple[int, ...] = (300, 300)
  critic_loss: str = "huber"  # HIRO's; "mse" is what most ports use
  goal_space: str = "full"  # "full": qpos[0:15]; "xy": x, y (and z on Fall)
  update_ratio: float = 1.0  # 1.0 keeps the paper's updates per env step; less trades it for speed
  policy_delay: int = 2  # critic steps per actor step, at both levels
  segments_per_iter: int = 2  # so that one iteration owes whole high-level actor steps
  relabel: bool = True  # HIRO's off-policy correction (False for the *_norelabel ablations)
  correction_random: int = 8  # the correction's random candidates (SPEC §2: 8, plus the stored
  # goal and s_{t+c} - s_t); fewer are cheaper (docs/schedules.md, "Fewer correction candidates")
  correction_fraction: float = 1.0  # the share of each high-level batch the correction relabels
  # (SPEC §2: all of it); the other rows keep their stored goals. Less is cheaper: it sets how
  # much relabeling each update gets (docs/schedules.md, "Relabeling part of each batch")
  # HiRL (SPEC §3; the paper gives no values: docs/hirl-defaults.md)
  t_init: int = 200_000  # env steps of plain HIRO before the first student
  t_student: int = 100_000  # env steps per student phase
  multi_policy: bool = True  # eq. 12: the student proposes subgoals (False for hirl_noex)
  recent_window: int = 10_000  # hirl_norelabel: the student samples the newest high transitions
  merge_targets: bool = True  # eq. 10-11 merge applied to the target networks as well
  student_init: str = "fresh"  # SPEC §3: each phase's student is a new random init ("fresh");
  # "teacher" starts it as a copy of the high level (networks and targets; fresh Adam states),
  # so that the merge interpolates between a network and its own fine-tuned copy
  # (docs/deviations.md, docs/hirl-defaults.md)
  # HAC (SPEC §4): each bounded critic's value at initialisation, as HAC's reference sets it
  # (its critic.py: q_init = -0.067, an optimistic start near 0); None starts at -H / 2
  hac_q_init: float | None = -0.067
  fused_critics: bool = False  # twin critics as one stacked network (same maths; td3.TwinCritic)
  shared_first_layer: bool = True  # the correction's first layer from per-step and per-candidate
  # parts, not from 100x10x10 built inputs (same maths up to rounding; hiro.correction_first_layer)

  @property
  def hierarchical(self) -> bool:
    return self.algo != "td3"

  @property
  def student(self) -> bool:
    return self.algo in STUDENT_ALGOS

  @property
  def n_phases(self) -> int:
    """Student phases that fit the run: phase k runs from t_init + k t_student to
    t_init + (k + 1) t_student, and a phase that cannot finish by total_steps is not started.
    It depends on total_steps, and so does each merge's beta (Trainer.merge_beta)."""
    return max((self.total_steps - self.t_init) // self.t_student, 0)

  @property
  def steps_per_iter(self) -> int:
    return self.segments_per_iter * self.c * self.num_envs


@struct.dataclass
class Hyper:
  """Numeric hyperparameters: every leaf can carry a vmapped axis for a sweep."""

  lo: TD3Hyper = TD3Hyper()  # the low level (or the flat agent for algo="td3")
  hi: TD3Hyper = TD3Hyper()
  high_reward_scale: float = 0.1  # SPEC §2: high-level reward is 0.1 x the sum of task rewards
  # HiRL (SPEC §3; docs/hirl-defaults.md)
  alpha_pi: float = 0.5  # eq. 6: weight of the policy distillation
  alpha_q_max: float = 1.0  # eq. 9: alpha_Q rises from 0 to this over each phase
  beta_start: float = 0.5  # eq. 10-11: merge weight at the first merge ...
  beta_end: float = 0.1  # ... falling linearly to this at the end of training
  p_threshold: float = 0.5  # eq. 12: probability that the high level, not the student, acts
  # HAC (SPEC §4)
  hac_threshold: float = 1.0  # a subgoal counts as reached within this distance on its dims
  hac_test_prob: float = 0.3  # probability that a subgoal is tested (noise-free low level)
  her_ratio: float = 0.5  # share of sampled transitions relabeled with a future achieved goal


@struct.dataclass
class PolicyCarry:
  """What the acting policy carries from one control step to the next (Trainer.policy_step)."""

  t: jax.Array  # control steps since the episode started
  subgoal: jax.Array  # the current subgoal (empty for flat TD3)
  prev_obs: jax.Array  # the previous step's obs, for the goal transition


@struct.dataclass
class TrainState:
  key: jax.Array
  hyper: Hyper
  lo: TD3State
  hi: TD3State | None
  student: TD3State | None  # HiRL's student high level (re-initialised every phase)
  lo_buf: ReplayBuffer
  hi_buf: ReplayBuffer | None
  env: Any  # the envs' State, leading axis num_envs
  steps: jax.Array  # env steps per seed so far


def goal_dims_and_limits(env, kind: str) -> tuple[np.ndarray, np.ndarray]:
  """The goal space on `env`'s state. A point robot has only x, y: both kinds are x, y ±10."""
  if kind not in ("full", "xy"):
    raise ValueError(f"goal_space={kind!r}; allowed: 'full', 'xy'")
  if getattr(env.task, "robot", None) == "point":
    return np.arange(2), np.array([10.0, 10.0], np.float32)
  return hiro.goal_space(kind, env.goal_size)


def _select(mask: jax.Array, a, b):
  """Per-env where over pytrees whose leaves lead with the env axis."""
  return jax.tree.map(lambda x, y: jnp.where(mask.reshape(mask.shape + (1,) * (x.ndim - 1)), x, y),
                      a, b)


def _uniform(key, shape, low, high):
  return jax.random.uniform(key, shape, minval=low, maxval=high)


class Trainer:
  """Built by `make_train`. `init`, `block` and `train` are pure functions of their inputs."""

  def __init__(self, env, config: TrainConfig):
    _validate(env, config)
    self.env, self.cfg = env, config
    cfg = config
    # `reset_lazy` (the maze envs) skips mjx.forward: the next step computes it anyway.
    self._reset = getattr(env, "reset_lazy", env.reset)
    self.task_goal_size = env.goal_size
    obs = env.observation_size
    act_lo = tuple(float(x) for x in np.asarray(env.action_low))
    act_hi = tuple(float(x) for x in np.asarray(env.action_high))
    if cfg.hierarchical:
      dims, lim = goal_dims_and_limits(env, cfg.goal_space)
      self.dims, self.limits = jnp.asarray(dims), jnp.asarray(lim)
      g = len(dims)
      # HAC: critics bounded to [-H, 0] (H: the level's steps per episode), no target networks
      is_hac = cfg.algo == "hac"
      episodes = env.config.episode_length
      self.lo_nets = TD3Nets(obs + g, env.action_size, act_lo, act_hi, cfg.hidden_lo,
                             cfg.critic_loss, q_bound=float(cfg.c) if is_hac else None,
                             q_init=cfg.hac_q_init if is_hac else None, use_targets=not is_hac,
                             fused_critic=cfg.fused_critics)
      self.hi_nets = TD3Nets(obs + self.task_goal_size, g, tuple(-lim), tuple(lim), cfg.hidden_hi,
                             cfg.critic_loss,
                             q_bound=float(episodes // cfg.c) if is_hac else None,
                             q_init=cfg.hac_q_init if is_hac else None, use_targets=not is_hac,
                             fused_critic=cfg.fused_critics)
    else:
      self.lo_nets = TD3Nets(obs + self.task_goal_size, env.action_size, act_lo, act_hi,
                             cfg.hidden_lo, cfg.critic_loss, fused_critic=cfg.fused_critics)
      self.hi_nets = None
    s = cfg.steps_per_iter
    self.n_lo_updates = int(round(cfg.update_ratio * s))
    self.n_hi_updates = int(round(cfg.update_ratio * cfg.segments_per_iter * cfg.num_envs))
    self.iters_per_block = cfg.eval_every // s
    self.n_blocks = cfg.total_steps // cfg.eval_every

  # ------------------------------------------------------------------------------------------
  def init(self, key: jax.Array, hyper: Hyper = Hyper()) -> TrainState:
    """Fresh networks, empty buffers and freshly reset environments."""
    cfg, env = self.cfg, self.env
    # Strongly typed, as a checkpoint restores them: a Hyper of Python floats would otherwise
    # give weak-typed leaves, and a resumed run a different program (a full recompile).
    hyper = jax.tree.map(lambda x: jnp.asarray(x, jnp.result_type(x)), hyper)
    k_lo, k_hi, k_env, key = jax.random.split(key, 4)
    n_obs, n_act = env.observation_size, env.action_size
    lo = td3_init(self.lo_nets, k_lo, hyper.lo)
    env_state = jax.vmap(self._reset)(jax.random.split(k_env, cfg.num_envs))
    hi = hi_buf = student = None
    f32 = jnp.float32
    if cfg.hierarchical:
      g = len(self.dims)
      k_hi, k_student = jax.random.split(k_hi)
      hi = td3_init(self.hi_nets, k_hi, hyper.hi)
      if cfg.student:  # replaced by a fresh one when the first phase starts
        student = td3_init(self.hi_nets, k_student, hyper.hi)
      lo_row = {"s": jnp.zeros(n_obs, f32), "g": jnp.zeros(g, f32), "a": jnp.zeros(n_act, f32),
                "r": jnp.zeros((), f32), "s2": jnp.zeros(n_obs, f32), "g2": jnp.zeros(g, f32),
                "d": jnp.zeros((), f32), "i": jnp.zeros((), jnp.int32)}
      hi_row = {"states": jnp.zeros((cfg.c + 1, n_obs), f32),
                "actions": jnp.zeros((cfg.c, n_act), f32), "g": jnp.zeros(g, f32),
                "r": jnp.zeros((), f32), "tg": jnp.zeros(self.task_goal_size, f32),
                "d": jnp.zeros((), f32), "tested": jnp.zeros((), bool),
                "seg": jnp.zeros((), jnp.int32)}
      hi_buf = buffer_init(hi_row, cfg.buffer_size)
    else:
      o = n_obs + self.task_goal_size
      lo_row = {"o": jnp.zeros(o, f32), "a": jnp.zeros(n_act, f32), "r": jnp.zeros((), f32),
                "o2": jnp.zeros(o, f32), "d": jnp.zeros((), f32)}
    return TrainState(key=key, hyper=hyper, lo=lo, hi=hi, student=student,
                      lo_buf=buffer_init(lo_row, cfg.buffer_size), hi_buf=hi_buf, env=env_state,
                      steps=jnp.zeros((), jnp.int32))

  # Acting -----------------------------------------------------------------------------------
  def _flat_obs(self, env_state):
    return jnp.concatenate([env_state.obs, env_state.info["goal"]], axis=-1)

  def _low_action(self, st: TrainState, obs, goal, key, warm, noise: bool, clean=None):
    """Low-level actions; with noise, exploration (uniform in the warm-up) except where the
    (N,) mask `clean` asks for the noise-free policy (HAC's subgoal tests)."""
    nets = self.lo_nets
    inp = hiro.low_level_input(obs, goal) if self.cfg.hierarchical else obs
    mean = nets.act(st.lo.actor, inp)
    if not noise:
      return mean
    k_n, k_u = jax.random.split(key)
    a = jnp.clip(mean + st.hyper.lo.explore_noise * jax.random.normal(k_n, mean.shape),
                 nets.lo, nets.hi)
    if clean is not None:
      a = jnp.where(clean[:, None], mean, a)
    return jnp.where(warm, _uniform(k_u, mean.shape, nets.lo, nets.hi), a)

  def _subgoal(self, st: TrainState, env_state, key, warm, noise: bool, student_on=False):
    """New subgoals (N, G) and where the student proposed them (N,) bool. Evaluation
    (noise=False) uses the high level alone."""
    nets, obs = self.hi_nets, self._flat_obs(env_state)
    mean = nets.act(st.hi.actor, obs)
    from_student = jnp.zeros(mean.shape[0], bool)
    if not noise:
      return mean, from_student
    k_n, k_u, k_src = jax.random.split(key, 3)
    if self.cfg.student and self.cfg.multi_policy:
      from_student = hirl.eq12_subgoal_source(k_src, mean.shape[0], st.hyper.p_threshold,
                                              student_on)
      mean = jnp.where(from_student[:, None], nets.act(st.student.actor, obs), mean)
    g = jnp.clip(mean + st.hyper.hi.explore_noise * jax.random.normal(k_n, mean.shape),
                 nets.lo, nets.hi)
    return jnp.where(warm, _uniform(k_u, mean.shape, nets.lo, nets.hi), g), from_student

  def _segment(self, st: TrainState, key, warm, student_on=False):
    """c env steps in every env: one subgoal each (hierarchical), then the low level acts.
    Returns (state, number of subgoals the student proposed)."""
    env, cfg = self.env, self.cfg
    k_goal, k_steps, k_reset, k_test = jax.random.split(key, 4)
    es0 = st.env
    tested = None
    if cfg.algo == "hac":  # subgoal testing (never in the warm-up)
      tested = jnp.logical_and(
          jnp.logical_not(warm), jax.random.uniform(k_test, (cfg.num_envs,)) < st.hyper.hac_test_prob)
    if cfg.hierarchical:
      with jax.named_scope("subgoal"):
        goal, from_student = self._subgoal(st, es0, k_goal, warm, True, student_on)
    else:
      goal, from_student = jnp.zeros((cfg.num_envs, 0)), jnp.zeros(cfg.num_envs, bool)

    def step(carry, k):
      es, g, n_bad = carry
      k_act, k_bad = jax.random.split(k)
      obs_in = es.obs if cfg.hierarchical else self._flat_obs(es)
      with jax.named_scope("act"):
        a = self._low_action(st, obs_in, g, k_act, warm, True, clean=tested)
      with jax.named_scope("physics"):
        es2 = jax.vmap(env.step)(es, a)
      # A physics blow-up (non-finite state) in one env: that env alone restarts from a fresh
      # reset; its transition is recorded as "no move, reward 0", so nothing non-finite
      # reaches the buffers, and it is counted.
      bad = jnp.logical_not(jnp.isfinite(es2.obs).all(-1) & jnp.isfinite(es2.reward))
      with jax.named_scope("reset"):
        es2 = _select(bad, jax.vmap(self._reset)(jax.random.split(k_bad, cfg.num_envs)), es2)
      s2 = jnp.where(bad[:, None], es.obs, es2.obs)
      o2 = jnp.where(bad[:, None], self._flat_obs(es), self._flat_obs(es2))
      task_r = jnp.where(bad, 0.0, es2.reward)
      g2 = hiro.goal_transition(es.obs, g, s2, self.dims) if cfg.hierarchical else g
      out = {"s": es.obs, "o": self._flat_obs(es), "o2": o2, "g": g, "a": a,
             "s2": s2, "g2": g2, "task_r": task_r, "done": es2.done}
      return (es2, jnp.where(bad[:, None], 0.0, g2) if cfg.hierarchical else g2,
              n_bad + bad.sum()), out

    (es_end, _, n_bad), tr = jax.lax.scan(step, (es0, goal, jnp.zeros((), jnp.int32)),
                                          jax.random.split(k_steps, cfg.c))
    # tr leaves: (c, num_envs, ...). Episodes last a whole number of segments (validated).
    with jax.named_scope("reset"):
      fresh = jax.vmap(self._reset)(jax.random.split(k_reset, cfg.num_envs))
      new_env = _select(es_end.done, fresh, es_end)
    flat = lambda x: x.reshape((-1,) + x.shape[2:])
    one = jnp.ones(cfg.c * cfg.num_envs)  # the time limit is not terminal (SPEC §1.4)
    if cfg.hierarchical:
      r_lo = hiro.intrinsic_reward(tr["s"], tr["g"], tr["s2"], self.dims)
      step_in_seg = jnp.repeat(jnp.arange(cfg.c, dtype=jnp.int32), cfg.num_envs)
      lo_rows = {"s": flat(tr["s"]), "g": flat(tr["g"]), "a": flat(tr["a"]), "r": flat(r_lo),
                 "s2": flat(tr["s2"]), "g2": flat(tr["g2"]), "d": one, "i": step_in_seg}
      states = jnp.concatenate([tr["s"], tr["s2"][-1:]], axis=0)  # (c + 1, num_envs, obs)
      hi_rows = {"states": jnp.swapaxes(states, 0, 1), "actions": jnp.swapaxes(tr["a"], 0, 1),
                 "g": goal, "r": st.hyper.high_reward_scale * tr["task_r"].sum(0),
                 "tg": es0.info["goal"], "d": jnp.ones(cfg.num_envs),
                 "tested": (tested if tested is not None else jnp.zeros(cfg.num_envs, bool)),
                 "seg": (es0.info["step"] // cfg.c).astype(jnp.int32)}
      with jax.named_scope("store"):
        st = st.replace(hi_buf=buffer_add(st.hi_buf, hi_rows))
    else:
      lo_rows = {"o": flat(tr["o"]), "a": flat(tr["a"]), "r": flat(tr["task_r"]),
                 "o2": flat(tr["o2"]), "d": one}
    with jax.named_scope("store"):
      lo_buf = buffer_add(st.lo_buf, lo_rows)
    return (st.replace(env=new_env, lo_buf=lo_buf),
            {"student": from_student.sum(), "resets": n_bad})

  # Learning ---------------------------------------------------------------------------------
  def _low_batch(self, rows) -> Batch:
    if self.cfg.hierarchical:
      return Batch(obs=hiro.low_level_input(rows["s"], rows["g"]), action=rows["a"],
                   reward=rows["r"], next_obs=hiro.low_level_input(rows["s2"], rows["g2"]),
                   discount=rows["d"])
    return Batch(obs=rows["o"], action=rows["a"], reward=rows["r"], next_obs=rows["o2"],
                 discount=rows["d"])

  def high_batch(self, st: TrainState, rows, key) -> Batch:
    """A high-level batch; with `relabel` its subgoals are replaced by HIRO's correction
    under the current low-level policy."""
    g = rows["g"]
    if self.cfg.relabel:
      policy = (self.lo_nets.act_split(st.lo.actor) if self.cfg.shared_first_layer
                else (lambda x: self.lo_nets.act(st.lo.actor, x)))
      # rows are uniform draws, so the first n are a uniform subset of them
      n = corrected_rows(self.cfg.correction_fraction, g.shape[0])
      with jax.named_scope("correction"):
        fixed = hiro.off_policy_correction(key, g[:n], rows["states"][:n], rows["actions"][:n],
                                           policy, self.dims, self.limits,
                                           self.cfg.correction_random)
      g = fixed if n == g.shape[0] else jnp.concatenate([fixed, g[n:]], 0)
    tg = rows["tg"]
    return Batch(obs=jnp.concatenate([rows["states"][:, 0], tg], -1), action=g, reward=rows["r"],
                 next_obs=jnp.concatenate([rows["states"][:, -1], tg], -1), discount=rows["d"])

  def _hac_low_batch(self, st: TrainState, key) -> Batch:
    """HAC's low-level batch: sparse rewards on the stored subgoal, a `her_ratio` share
    relabeled with a state reached later in the same subgoal attempt."""
    cfg, buf, hp = self.cfg, st.lo_buf, st.hyper
    k_i, k_f, k_h = jax.random.split(key, 3)
    idx = jax.random.randint(k_i, (cfg.batch_size,), 0, jnp.maximum(buf.size, 1))
    rows = jax.tree.map(lambda d: d[idx], buf.data)
    fut = hac.future_index(k_f, idx, cfg.c - 1 - rows["i"], cfg.num_envs, buf.capacity)
    g_h, g2_h, r_h, d_h = hac.hindsight_low(rows["s"], rows["s2"], buf.data["s2"][fut],
                                            self.dims, hp.hac_threshold)
    r_o, d_o = hac.sparse_reward(rows["g2"], hp.hac_threshold)
    her = jax.random.uniform(k_h, idx.shape) < hp.her_ratio
    pick = lambda a, b: jnp.where(her.reshape(her.shape + (1,) * (a.ndim - 1)), a, b)
    g, g2 = pick(g_h, rows["g"]), pick(g2_h, rows["g2"])
    return Batch(obs=hiro.low_level_input(rows["s"], g), action=rows["a"], reward=pick(r_h, r_o),
                 next_obs=hiro.low_level_input(rows["s2"], g2), discount=pick(d_h, d_o))

  def _hac_high_batch(self, st: TrainState, key) -> Batch:
    """HAC's high-level batch: hindsight action transitions, subgoal-testing penalties for
    tested subgoals the low level missed (half of those draws), and a `her_ratio` share with
    the task goal replaced by a position reached later in the same episode."""
    cfg, buf, hp, env = self.cfg, st.hi_buf, st.hyper, self.env
    k_i, k_f, k_h, k_p = jax.random.split(key, 4)
    idx = jax.random.randint(k_i, (cfg.batch_size,), 0, jnp.maximum(buf.size, 1))
    rows = jax.tree.map(lambda d: d[idx], buf.data)
    s0, s1 = rows["states"][:, 0], rows["states"][:, -1]
    n = cfg.num_envs
    age = (buf.ptr - 1 - idx) % buf.capacity  # rows written after this one
    left = jnp.minimum(env.config.episode_length // cfg.c - 1 - rows["seg"], age // n)
    fut = hac.future_index(k_f, idx, left, n, buf.capacity)
    task_dims = jnp.arange(self.task_goal_size)
    achieved = buf.data["states"][fut, -1][:, task_dims]
    her = jax.random.uniform(k_h, idx.shape) < hp.her_ratio
    tg = jnp.where(her[:, None], achieved, rows["tg"])
    missed = jnp.logical_not(hac.reached(hiro.goal_transition(s0, rows["g"], s1, self.dims),
                                         hp.hac_threshold))
    penalty = rows["tested"] & missed & (jax.random.uniform(k_p, idx.shape) < 0.5)
    action, reward, discount = hac.high_transition(
        s0, s1, rows["g"], tg, self.limits, self.dims, task_dims, env.config.success_radius,
        cfg.c, penalty)
    return Batch(obs=jnp.concatenate([s0, tg], -1), action=action, reward=reward,
                 next_obs=jnp.concatenate([s1, tg], -1), discount=discount)

  def _td3_updates(self, nets, ts: TD3State, hp: TD3Hyper, key, n_updates, sample):
    """n_updates critic steps with an actor step after every `policy_delay` of them.
    `sample(key) -> Batch`. Returns (state, mean critic loss, mean actor loss)."""
    delay = self.cfg.policy_delay

    def critic_body(ts, k):
      k_s, k_t = jax.random.split(k)
      with jax.named_scope("sample"):
        batch = sample(k_s)
      with jax.named_scope("critic"):
        ts, loss = critic_step(nets, ts, batch, k_t, hp)
      return ts, (loss, batch.obs)

    def body(ts, k):
      k_c, k_a = jax.random.split(k)
      ts, (closs, obs) = jax.lax.scan(critic_body, ts, jax.random.split(k_c, delay))
      with jax.named_scope("actor"):
        ts, aloss = actor_step(nets, ts, obs[-1], hp)  # on the last critic step's batch
      return ts, (closs.mean(), aloss)

    ts, (cl, al) = jax.lax.scan(body, ts, jax.random.split(key, n_updates // delay))
    return ts, cl.mean(), al.mean()

  def _update(self, st: TrainState, key, t):
    """The updates one iteration owes. `t` (env steps so far, unbatched) sets HiRL's alpha_Q."""
    k_lo, k_hi = jax.random.split(key)
    b = self.cfg.batch_size
    lo_sample = lambda k: self._low_batch(buffer_sample(st.lo_buf, k, b))
    if self.cfg.algo == "hac":
      lo_sample = lambda k: self._hac_low_batch(st, k)
    with jax.named_scope("lo"):
      lo, lo_cl, lo_al = self._td3_updates(self.lo_nets, st.lo, st.hyper.lo, k_lo,
                                           self.n_lo_updates, lo_sample)
    st = st.replace(lo=lo)
    losses = {"lo_critic": lo_cl, "lo_actor": lo_al}
    if self.cfg.algo == "hac":
      with jax.named_scope("hi"):
        hi, hi_cl, hi_al = self._td3_updates(self.hi_nets, st.hi, st.hyper.hi, k_hi,
                                             self.n_hi_updates,
                                             lambda k: self._hac_high_batch(st, k))
      st = st.replace(hi=hi)
      losses.update(hi_critic=hi_cl, hi_actor=hi_al)
    elif self.cfg.student:
      with jax.named_scope("hi"):
        st, hi_losses = self._high_updates_with_student(st, k_hi, t)
      losses.update(hi_losses)
    elif self.cfg.hierarchical:
      def hi_sample(k):
        k_s, k_r = jax.random.split(k)
        return self.high_batch(st, buffer_sample(st.hi_buf, k_s, b), k_r)
      with jax.named_scope("hi"):
        hi, hi_cl, hi_al = self._td3_updates(self.hi_nets, st.hi, st.hyper.hi, k_hi,
                                             self.n_hi_updates, hi_sample)
      st = st.replace(hi=hi)
      losses.update(hi_critic=hi_cl, hi_actor=hi_al)
    return st, losses

  def _high_updates_with_student(self, st: TrainState, key, t):
    """The high level's TD3 updates and the student's (eq. 6, 9) in lockstep. Both use the same
    sampled, relabeled batch, so the correction is computed once; hirl_norelabel's student
    samples its own batch from the newest `recent_window` high transitions instead."""
    cfg, nets, hp = self.cfg, self.hi_nets, st.hyper
    b = cfg.batch_size
    progress = ((t - cfg.t_init) % cfg.t_student) / cfg.t_student
    alpha_q = hirl.alpha_q_schedule(progress, hp.alpha_q_max)

    def critic_body(carry, k):  # keys as in _td3_updates (and hi_sample) for the high level
      hi, stu = carry
      k_s, k_h = jax.random.split(k)
      k_s, k_r = jax.random.split(k_s)
      k_st, k_w = jax.random.split(jax.random.fold_in(k, STUDENT_STREAM))
      with jax.named_scope("sample"):
        batch = self.high_batch(st, buffer_sample(st.hi_buf, k_s, b), k_r)
        s_batch = batch
        if not cfg.relabel:
          s_batch = self.high_batch(
              st, buffer_sample_recent(st.hi_buf, k_w, b, cfg.recent_window), k_r)
      with jax.named_scope("critic"):
        qh1, qh2 = nets.q(hi.critic, s_batch.obs, s_batch.action)  # before hi's step: a teacher
        hi, l_h = critic_step(nets, hi, batch, k_h, hp.hi)
      eq9 = lambda q1, q2, y: hirl.eq9_student_critic_loss(q1, q2, y, qh1, qh2, alpha_q, nets.loss)
      with jax.named_scope("student_critic"):
        stu, l_s = critic_step(nets, stu, s_batch, k_st, hp.hi, loss_of_q=eq9)
      return (hi, stu), (l_h, l_s, batch.obs, s_batch.obs)

    def body(carry, k):
      k_c, _ = jax.random.split(k)  # _td3_updates' actor key, which the actor step never uses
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
        body, (st.hi, st.student), jax.random.split(key, self.n_hi_updates // cfg.policy_delay))
    st = st.replace(hi=hi, student=stu)
    return st, {"hi_critic": l_h.mean(), "hi_actor": a_h.mean(), "student_critic": l_s.mean(),
                "student_actor": a_s.mean()}

  @property
  def n_phases(self) -> int:
    """TrainConfig.n_phases: the student phases that fit the run."""
    return self.cfg.n_phases

  @property
  def merge_steps(self) -> tuple[int, ...]:
    """The env steps at which phases end and their students are merged: t_init + k t_student,
    k = 1 .. n_phases (for an algorithm without a student, where they would be)."""
    cfg = self.cfg
    return tuple(cfg.t_init + k * cfg.t_student for k in range(1, self.n_phases + 1))

  def merge_beta(self, k, hp: Hyper):
    """beta of the merge that ends phase k (1 .. n_phases): beta_start at the first merge,
    beta_end at the last, linear in between (docs/hirl-defaults.md)."""
    progress = (k - 1) / max(self.n_phases - 1, 1)
    return hirl.beta_schedule(progress, hp.beta_start, hp.beta_end)

  def _start_phase(self, st: TrainState):
    """A phase starts: a fresh student (params and Adam state) from a key folded off the
    iteration's (STUDENT_STREAM), which leaves the loop's own stream as HIRO's. With
    student_init="teacher" its networks and targets are the high level's instead (Adam's state
    is fresh either way)."""
    k_new = jax.random.fold_in(st.key, STUDENT_STREAM)
    student = td3_init(self.hi_nets, k_new, st.hyper.hi)
    if self.cfg.student_init == "teacher":
      student = student.replace(actor=st.hi.actor, critic=st.hi.critic,
                                actor_target=st.hi.actor_target,
                                critic_target=st.hi.critic_target)
    return st.replace(student=student)

  def _end_phase(self, st: TrainState, k):
    """Phase k ends: merge its student into the high level (eq. 10-11)."""
    beta = self.merge_beta(k, st.hyper)
    hi, stu = st.hi, st.student
    hi = hi.replace(actor=hirl.eq10_11_merge(hi.actor, stu.actor, beta),
                    critic=hirl.eq10_11_merge(hi.critic, stu.critic, beta))
    if self.cfg.merge_targets:
      hi = hi.replace(actor_target=hirl.eq10_11_merge(hi.actor_target, stu.actor_target, beta),
                      critic_target=hirl.eq10_11_merge(hi.critic_target, stu.critic_target, beta))
    return st.replace(hi=hi)

  def _zero_losses(self):
    names = ["lo_critic", "lo_actor"]
    if self.cfg.hierarchical:
      names += ["hi_critic", "hi_actor"]
    if self.cfg.student:
      names += ["student_critic", "student_actor"]
    return {n: jnp.zeros(()) for n in names}

  def iteration(self, st: TrainState, it: jax.Array) -> tuple[TrainState, dict]:
    """Collect `segments_per_iter` segments, then update (after the warm-up). `it` is the global
    iteration index: unbatched, so that the warm-up and phase branches stay real branches
    under vmap."""
    cfg = self.cfg
    t = it * cfg.steps_per_iter
    warm = t < cfg.warmup_steps
    student_on = jnp.asarray(False)
    if cfg.student:  # a student acts and is merged only inside a phase (n_phases)
      phases_end = cfg.t_init + self.n_phases * cfg.t_student
      student_on = (t >= cfg.t_init) & (t < phases_end)
      phase_start = student_on & ((t - cfg.t_init) % cfg.t_student == 0)
      with jax.named_scope("new_student"):
        st = jax.lax.cond(phase_start, self._start_phase, lambda s: s, st)
    key, k_seg, k_upd = jax.random.split(st.key, 3)
    st = st.replace(key=key)

    def seg(i, carry):
      s, n = carry
      s, n_i = self._segment(s, jax.random.fold_in(k_seg, i), warm, student_on)
      return s, jax.tree.map(jnp.add, n, n_i)

    zero = jnp.zeros((), jnp.int32)
    st, counts = jax.lax.fori_loop(0, cfg.segments_per_iter, seg,
                                   (st, {"student": zero, "resets": zero}))
    n_student = counts["student"]
    st, losses = jax.lax.cond(warm, lambda s, k: (s, self._zero_losses()),
                              lambda s, k: self._update(s, k, t), st, k_upd)
    if cfg.student:  # the phase that ends with this iteration's updates is merged now
      t_next = t + cfg.steps_per_iter
      k_end = (t_next - cfg.t_init) // cfg.t_student
      phase_end = ((t_next > cfg.t_init) & (t_next <= phases_end)
                   & ((t_next - cfg.t_init) % cfg.t_student == 0))
      with jax.named_scope("merge"):
        st = jax.lax.cond(phase_end, self._end_phase, lambda s, _: s, st, k_end)
    st = st.replace(steps=st.steps + cfg.steps_per_iter)
    bad_loss = jnp.logical_not(jnp.all(jnp.isfinite(jnp.stack(list(losses.values())))))
    logs = {**losses, "updated": jnp.logical_not(warm), "physics_resets": counts["resets"],
            "nonfinite_losses": bad_loss.astype(jnp.int32)}
    if cfg.student:
      logs["student_subgoals"] = n_student / (cfg.segments_per_iter * cfg.num_envs)
    return st, logs

  # Evaluation -------------------------------------------------------------------------------
  def policy_init(self) -> PolicyCarry:
    """The acting policy's carry at an episode's start (one env, unbatched)."""
    g = len(self.dims) if self.cfg.hierarchical else 0
    return PolicyCarry(t=jnp.zeros((), jnp.int32), subgoal=jnp.zeros(g),
                       prev_obs=jnp.zeros(self.env.observation_size))

  def policy_step(self, st: TrainState, carry: PolicyCarry, obs: jax.Array, goal: jax.Array
                  ) -> tuple[jax.Array, PolicyCarry]:
    """The noise-free policy for one env: (action, next carry) from its obs and task goal. A
    hierarchy picks a subgoal with the high level every c steps and moves it by the goal
    transition in between; the low level acts on it: what `evaluate` does with `_subgoal` and
    `_low_action` per segment (tests/test_run.py checks the two agree), one step at a time
    for `hirl_jax.load_policy` and experiments/render.py."""
    flat = jnp.concatenate([obs, goal], axis=-1)
    if not self.cfg.hierarchical:
      return self.lo_nets.act(st.lo.actor, flat), carry.replace(t=carry.t + 1)
    new = self.hi_nets.act(st.hi.actor, flat)
    kept = hiro.goal_transition(carry.prev_obs, carry.subgoal, obs, self.dims)
    g = jnp.where(carry.t % self.cfg.c == 0, new, kept)
    action = self.lo_nets.act(st.lo.actor, hiro.low_level_input(obs, g))
    return action, PolicyCarry(t=carry.t + 1, subgoal=g, prev_obs=obs)

  def evaluate(self, st: TrainState, key: jax.Array) -> dict:
    """`eval_episodes` noise-free episodes per eval goal. Per goal: success at the final step,
    success at any step, and the mean return."""
    n_goals, n_ep = self.env.eval_goals.shape[0], self.cfg.eval_episodes
    es, ret, anyok, _ = self.eval_rollout(st, key, n_ep)
    per_goal = lambda x: x.reshape(n_goals, n_ep).astype(jnp.float32).mean(1)
    return {"success": per_goal(es.info["success"]), "any_success": per_goal(anyok),
            "return": per_goal(ret), "final_distance": per_goal(es.info["distance"])}

  def eval_rollout(self, st: TrainState, key: jax.Array, n_ep: int, record=None):
    """The evaluation's episodes: `n_ep` noise-free episodes per eval goal (goal-major), the
    high level alone choosing every subgoal. Returns the final env states, each episode's
    return and whether it succeeded at any step, and `record(env_state)` after every env step
    stacked on a leading time axis (None without `record`; experiments/endings.py)."""
    env, cfg = self.env, self.cfg
    goals = env.eval_goals
    n_goals = goals.shape[0]
    es = jax.vmap(self._reset)(jax.random.split(key, n_goals * n_ep), jnp.repeat(goals, n_ep, 0))
    length = env.config.episode_length

    def seg(carry, _):
      es, ret, anyok = carry
      g = (self._subgoal(st, es, None, False, False)[0] if cfg.hierarchical
           else jnp.zeros((es.obs.shape[0], 0)))

      def step(c2, _):
        es, g, ret, anyok = c2
        obs_in = es.obs if cfg.hierarchical else self._flat_obs(es)
        es2 = jax.vmap(env.step)(es, self._low_action(st, obs_in, g, None, False, False))
        g2 = hiro.goal_transition(es.obs, g, es2.obs, self.dims) if cfg.hierarchical else g
        return (es2, g2, ret + es2.reward, anyok | es2.info["success"]), (
            None if record is None else record(es2))

      (es, _, ret, anyok), rec = jax.lax.scan(step, (es, g, ret, anyok), None, cfg.c)
      return (es, ret, anyok), rec

    zeros = jnp.zeros(n_goals * n_ep)
    (es, ret, anyok), rec = jax.lax.scan(seg, (es, zeros, zeros.astype(bool)), None,
                                         length // cfg.c)
    if record is not None:  # (segments, c, ...) -> (env steps, ...)
      rec = jax.tree.map(lambda x: x.reshape((x.shape[0] * x.shape[1],) + x.shape[2:]), rec)
    return es, ret, anyok, rec

  # Blocks and the whole run -----------------------------------------------------------------
  def block(self, st: TrainState, block_idx: jax.Array) -> tuple[TrainState, dict]:
    """`eval_every` env steps of training, then an evaluation. `block_idx` is unbatched."""
    first = block_idx * self.iters_per_block
    st, logs = jax.lax.scan(self.iteration, st, first + jnp.arange(self.iters_per_block))
    n = jnp.maximum(logs["updated"].sum(), 1)
    counters = ("physics_resets", "nonfinite_losses")
    losses = {k: jnp.where(logs["updated"], v, 0.0).sum() / n
              for k, v in logs.items() if k not in ("updated", "student_subgoals") + counters}
    # fault counters: iterations with a non-finite loss, envs reset after a physics blow-up,
    # and whether any network parameter is non-finite at the block's end
    losses.update({k: logs[k].sum() for k in counters})
    nets = [st.lo.actor, st.lo.critic] + ([st.hi.actor, st.hi.critic] if st.hi is not None else [])
    nets += [st.student.actor, st.student.critic] if st.student is not None else []
    losses["nonfinite_params"] = sum(jnp.sum(~jnp.isfinite(x)) for x in jax.tree.leaves(nets))
    if "student_subgoals" in logs:  # fraction of the block's subgoals the student proposed
      losses["student_subgoals"] = logs["student_subgoals"].mean()
    key, k_eval = jax.random.split(st.key)
    st = st.replace(key=key)
    with jax.named_scope("evaluate"):
      metrics = self.evaluate(st, k_eval)
    return st, {**metrics, **losses, "steps": st.steps}

  def train(self, key: jax.Array, hyper: Hyper = Hyper()) -> tuple[TrainState, dict]:
    """The whole run: init, then every block. Metrics lead with the block axis."""
    st = self.init(key, hyper)
    return jax.lax.scan(self.block, st, jnp.arange(self.n_blocks))


def vmap_seeds(f, in_axes=(0, None)):
  """`jax.vmap(f, in_axes)` over a leading seed axis, except that one seed runs unbatched: its
  mapped arguments are squeezed, `f` runs on them and every output gets its axis of 1 back.

  Same maths, same shapes. On the 2-core CPU of docs/schedules.md, XLA ran a vmap of one seed
  ~15 % slower than the unbatched program (its matmuls become batched dots of one; HIRO on Ant
  Maze at the paper's schedule, `python benchmarks/seed_vmap.py`). The floats may differ from the
  vmapped program's in the last bits. `in_axes` entries are 0 (mapped) or None (broadcast)."""
  if any(ax not in (0, None) for ax in in_axes):
    raise ValueError(f"vmap_seeds: in_axes={in_axes!r}; allowed entries: 0, None")
  batched = jax.vmap(f, in_axes=in_axes)

  def g(*args):
    sizes = {jnp.shape(x)[0] for a, ax in zip(args, in_axes) if ax == 0
             for x in jax.tree.leaves(a)}
    if sizes != {1}:
      return batched(*args)
    squeezed = [jax.tree.map(lambda x: x[0], a) if ax == 0 else a for a, ax in zip(args, in_axes)]
    return jax.tree.map(lambda x: jnp.asarray(x)[None], f(*squeezed))

  return g


def stack_hypers(hypers: list[Hyper]) -> Hyper:
  """One Hyper whose leaves lead with a sweep axis: `jax.vmap(train)(keys, stack_hypers(hs))`."""
  return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x, jnp.float32) for x in xs]), *hypers)


def corrected_rows(fraction: float, batch: int) -> int:
  """How many of a `batch`-row high-level batch `correction_fraction` relabels (at least 1)."""
  return min(batch, max(1, round(fraction * batch)))


def make_train(env, config: TrainConfig = TrainConfig()) -> Trainer:
  """A `Trainer` for `env` (an `envs.make` environment or anything with its interface)."""
  return Trainer(env, config)


def _validate(env, cfg: TrainConfig) -> None:
  def bad(key, value, allowed):
    raise ValueError(f"{key}={value!r}: {allowed}")

  if cfg.algo not in ALGOS:
    bad("algo", cfg.algo, f"allowed: {list(ALGOS)}")
  if cfg.relabel and cfg.algo.endswith("_norelabel"):
    raise ValueError(f"algo={cfg.algo!r} needs relabel=False (use config_for_algo)")
  if cfg.relabel and cfg.algo == "hac":
    raise ValueError("algo='hac' relabels by hindsight: it needs relabel=False (use config_for_algo)")
  if cfg.multi_policy and cfg.algo == "hirl_noex":
    raise ValueError("algo='hirl_noex' needs multi_policy=False (use config_for_algo)")
  for k in ("num_envs", "total_steps", "eval_every", "eval_episodes", "c", "batch_size",
            "buffer_size", "policy_delay", "segments_per_iter"):
    if getattr(cfg, k) <= 0:
      bad(k, getattr(cfg, k), "must be > 0")
  for k in ("warmup_steps", "correction_random"):
    if getattr(cfg, k) < 0:
      bad(k, getattr(cfg, k), "must be >= 0")
  if not cfg.update_ratio > 0:
    bad("update_ratio", cfg.update_ratio, "must be > 0")
  if not 0 < cfg.correction_fraction <= 1:
    bad("correction_fraction", cfg.correction_fraction, "must be in (0, 1]")
  s = cfg.steps_per_iter
  if cfg.eval_every % s:
    bad("eval_every", cfg.eval_every,
        f"must be a multiple of the env steps per iteration, segments_per_iter x c x num_envs = {s}")
  if cfg.total_steps % cfg.eval_every:
    bad("total_steps", cfg.total_steps, f"must be a multiple of eval_every={cfg.eval_every}")
  length = env.config.episode_length
  if length % cfg.c:
    bad("c", cfg.c, f"must divide the episode length {length}")
  if cfg.batch_size > cfg.buffer_size:
    bad("batch_size", cfg.batch_size, f"must be <= buffer_size={cfg.buffer_size}")
  for name, n in (("low", cfg.update_ratio * s),
                  ("high", cfg.update_ratio * cfg.segments_per_iter * cfg.num_envs)):
    n_int = int(round(n))
    if not cfg.hierarchical and name == "high":
      continue
    if n_int < cfg.policy_delay or n_int % cfg.policy_delay:
      bad("update_ratio", cfg.update_ratio,
          f"gives {n} {name}-level critic updates per iteration; it must be a positive multiple "
          f"of policy_delay={cfg.policy_delay} (change update_ratio, num_envs or segments_per_iter)")
  if cfg.student_init not in STUDENT_INITS:
    bad("student_init", cfg.student_init, f"allowed: {list(STUDENT_INITS)}")
  if cfg.student:
    for k in ("t_init", "t_student"):
      v = getattr(cfg, k)
      if v <= 0 or v % s:
        bad(k, v, f"must be a positive multiple of the env steps per iteration ({s})")
    if cfg.t_init + cfg.t_student > cfg.total_steps:
      bad("t_init", cfg.t_init, f"+ t_student={cfg.t_student} must be <= total_steps="
          f"{cfg.total_steps}: no student phase would fit the run")
    if not 0 < cfg.recent_window <= cfg.buffer_size:
      bad("recent_window", cfg.recent_window, f"must be in [1, buffer_size={cfg.buffer_size}]")
  if cfg.algo == "hac" and cfg.hac_q_init is not None and not -cfg.c < cfg.hac_q_init < 0:
    bad("hac_q_init", cfg.hac_q_init, f"must be null or inside the low level's critic range "
        f"(-c, 0) = (-{cfg.c}, 0)")
  if cfg.hierarchical:
    goal_dims_and_limits(env, cfg.goal_space)
    if not hasattr(env, "task"):
      bad("algo", cfg.algo, "hierarchical algorithms need a maze env (envs.make)")


def config_for_algo(algo: str, **overrides) -> TrainConfig:
  """The TrainConfig an algorithm name stands for (e.g. hiro_norelabel: relabel=False)."""
  if algo not in ALGOS:
    raise ValueError(f"algo={algo!r}: allowed: {list(ALGOS)}")
  base = {"relabel": not algo.endswith("_norelabel"), "multi_policy": algo != "hirl_noex"}
  if algo == "hac":  # HAC relabels by hindsight, not by HIRO's correction; goals are positions;
    # its reference's critic loss is the squared TD error (critic.py), which a bounded critic
    # needs: the Huber loss caps the gradient the sigmoid then shrinks (docs/results/point/README.md)
    base.update(relabel=False, goal_space="xy", critic_loss="mse")
  return TrainConfig(algo=algo, **{**base, **overrides})
