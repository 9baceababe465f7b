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

The trainer is the loop; what differs between algorithms (networks, subgoals, what is stored,
the updates, phases) is the algorithm object's hooks (hirl_jax/algos/, one family per file).
Static configuration is `TrainConfig`, a frozen dataclass holding the algorithm object with its
own static fields; numeric hyperparameters are `Hyper`, a pytree whose leaves may be vmapped.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from hirl_jax import algos
from hirl_jax.learner import TD3Hyper, TD3Nets, TD3State, actor_step, critic_step, td3_init
from hirl_jax.algos.base import Algorithm, check_update_count
from hirl_jax.algos.two_level import goal_dims_and_limits  # noqa: F401 (re-exported)
from hirl_jax.buffer import ReplayBuffer, buffer_init

# `jax.jit(f, compiler_options=QUICK_COMPILE)`: XLA's CPU backend optimisation off (LLVM at -O0,
# no fusion emitters). Same float32 maths, not always the same bits. On the 2-core CPU of
# docs/ci-profile.md) training programs compiled ~30 % faster and ran ~2x slower:
# for smoke runs (experiments/run.py's compile=quick) and the tests' short programs.
QUICK_COMPILE = {"xla_backend_optimization_level": 0, "xla_cpu_use_fusion_emitters": False}


@dataclasses.dataclass(frozen=True)
class TrainConfig:
  """Static settings every algorithm shares: they fix shapes or the program's structure (docs/tasks.md §2
  defaults). `algo` is an algorithm object (hirl_jax.algos) or a registered name; its own
  settings are its fields (algos.train_config builds both from one set of keywords)."""

  algo: Any = "hiro"  # an algos.Algorithm, or a name in algos.REGISTRY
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

  def __post_init__(self):
    if isinstance(self.algo, str):
      object.__setattr__(self, "algo", algos.get_algo(self.algo))
    elif not isinstance(self.algo, Algorithm):
      raise ValueError(f"algo={self.algo!r}: an algorithm name ({list(algos.names())}) or an "
                       f"algos.Algorithm")

  @property
  def hierarchical(self) -> bool:
    return self.algo.hierarchical

  @property
  def n_phases(self) -> int:
    """The algorithm's phases that fit the run (HiRL's student phases; 0 without phases)."""
    return self.algo.n_phases(self.total_steps)

  @property
  def steps_per_iter(self) -> int:
    return self.segments_per_iter * self.c * self.num_envs


@struct.dataclass
class Hyper:
  """Numeric hyperparameters: every leaf can carry a vmapped axis for a sweep."""

  lo: TD3Hyper = TD3Hyper()  # the low level (or the flat agent for algo="td3")
  hi: TD3Hyper = TD3Hyper()
  high_reward_scale: float = 0.1  # docs/tasks.md §2: high-level reward is 0.1 x the sum of task rewards
  # HiRL (docs/tasks.md §3; docs/hirl-defaults.md)
  alpha_pi: float = 0.5  # eq. 6: weight of the policy distillation
  alpha_q_max: float = 1.0  # eq. 9: alpha_Q rises from 0 to this over each phase
  beta_start: float = 0.5  # eq. 10-11: merge weight at the first merge ...
  beta_end: float = 0.1  # ... falling linearly to this at the end of training
  p_threshold: float = 0.5  # eq. 12: probability that the high level, not the student, acts
  # HAC (docs/tasks.md §4)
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
    self.env, self.cfg, self.algo = env, config, config.algo
    # `reset_lazy` (the maze envs) skips mjx.forward: the next step computes it anyway.
    self._reset = getattr(env, "reset_lazy", env.reset)
    self.task_goal_size = env.goal_size
    self.action_low = tuple(float(x) for x in np.asarray(env.action_low))
    self.action_high = tuple(float(x) for x in np.asarray(env.action_high))
    dims, limits = self.algo.goal_space(env, config)
    self.dims, self.limits = jnp.asarray(dims), jnp.asarray(limits)
    self.lo_nets, self.hi_nets = self.algo.networks(self)
    s = config.steps_per_iter
    self.n_lo_updates = int(round(config.update_ratio * s))
    self.n_hi_updates = int(round(config.update_ratio * config.segments_per_iter * config.num_envs))
    self.iters_per_block = config.eval_every // s
    self.n_blocks = config.total_steps // config.eval_every

  # ------------------------------------------------------------------------------------------
  def init(self, key: jax.Array, hyper: Hyper = Hyper()) -> TrainState:
    """Fresh networks, empty buffers and freshly reset environments."""
    cfg = self.cfg
    # Strongly typed, as a checkpoint restores them: a Hyper of Python floats would otherwise
    # give weak-typed leaves, and a resumed run a different program (a full recompile).
    hyper = jax.tree.map(lambda x: jnp.asarray(x, jnp.result_type(x)), hyper)
    k_lo, k_hi, k_env, key = jax.random.split(key, 4)
    lo = td3_init(self.lo_nets, k_lo, hyper.lo)
    env_state = jax.vmap(self._reset)(jax.random.split(k_env, cfg.num_envs))
    hi, student = self.algo.init_high(self, k_hi, hyper)
    lo_row, hi_row = self.algo.buffer_rows(self)
    hi_buf = None if hi_row is None else buffer_init(hi_row, cfg.buffer_size)
    return TrainState(key=key, hyper=hyper, lo=lo, hi=hi, student=student,
                      lo_buf=buffer_init(lo_row, cfg.buffer_size), hi_buf=hi_buf, env=env_state,
                      steps=jnp.zeros((), jnp.int32))

  # Acting -----------------------------------------------------------------------------------
  def flat_obs(self, env_state):
    """The task's observation and goal, concatenated: what a flat agent and a high level see."""
    return jnp.concatenate([env_state.obs, env_state.info["goal"]], axis=-1)

  def low_action(self, st: TrainState, obs, goal, key, warm, noise: bool, clean=None):
    """Low-level (or flat) actions on the algorithm's `acting_obs` and the subgoal; with noise,
    exploration (uniform in the warm-up) except where the (N,) mask `clean` asks for the
    noise-free policy (HAC's subgoal tests)."""
    nets = self.lo_nets
    mean = nets.act(st.lo.actor, self.algo.low_input(obs, goal))
    if not noise:
      return mean
    k_n, k_u = jax.random.split(key)
    a = jnp.clip(mean + st.hyper.lo.explore_noise * jax.random.normal(k_n, mean.shape),
                 nets.action_min, nets.action_max)
    if clean is not None:
      a = jnp.where(clean[:, None], mean, a)
    return jnp.where(warm, _uniform(k_u, mean.shape, nets.action_min, nets.action_max), a)

  def subgoal(self, st: TrainState, env_state, key, warm, noise: bool, student_on=False):
    """New subgoals (N, G) and (N,) bool where a student proposed them (the algorithm's)."""
    return self.algo.subgoal(self, st, env_state, key, warm, noise, student_on)

  def _segment(self, st: TrainState, key, warm, student_on=False):
    """c env steps in every env: one subgoal each (none for a flat agent), then the low level
    acts. Returns (state, {"student": subgoals a student proposed, "resets": physics resets})."""
    env, cfg, algo = self.env, self.cfg, self.algo
    k_goal, k_steps, k_reset, k_test = jax.random.split(key, 4)
    es0 = st.env
    tested = algo.subgoal_tests(self, st, k_test, warm)
    with jax.named_scope("subgoal"):
      goal, from_student = self.subgoal(st, es0, k_goal, warm, True, student_on)

    def step(carry, k):
      es, g, n_bad = carry
      k_act, k_bad = jax.random.split(k)
      with jax.named_scope("act"):
        a = self.low_action(st, algo.acting_obs(self, es), g, k_act, warm, True, clean=tested)
      with jax.named_scope("physics"):
        es2 = jax.vmap(env.step)(es, a)
      # A physics blow-up (non-finite state) in one env: that env alone restarts from a fresh
      # reset; its transition is recorded as "no move, reward 0", so nothing non-finite
      # reaches the buffers, and it is counted.
      bad = jnp.logical_not(jnp.isfinite(es2.obs).all(-1) & jnp.isfinite(es2.reward))
      with jax.named_scope("reset"):
        es2 = _select(bad, jax.vmap(self._reset)(jax.random.split(k_bad, cfg.num_envs)), es2)
      s2 = jnp.where(bad[:, None], es.obs, es2.obs)
      o2 = jnp.where(bad[:, None], self.flat_obs(es), self.flat_obs(es2))
      task_r = jnp.where(bad, 0.0, es2.reward)
      g2 = algo.next_subgoal(self, es.obs, g, s2)
      out = {"s": es.obs, "o": self.flat_obs(es), "o2": o2, "g": g, "a": a,
             "s2": s2, "g2": g2, "task_r": task_r, "done": es2.done}
      return (es2, jnp.where(bad[:, None], 0.0, g2), n_bad + bad.sum()), out

    (es_end, _, n_bad), steps = jax.lax.scan(step, (es0, goal, jnp.zeros((), jnp.int32)),
                                             jax.random.split(k_steps, cfg.c))
    # steps' leaves: (c, num_envs, ...). Episodes last a whole number of segments (validated).
    with jax.named_scope("reset"):
      fresh = jax.vmap(self._reset)(jax.random.split(k_reset, cfg.num_envs))
      new_env = _select(es_end.done, fresh, es_end)
    with jax.named_scope("store"):
      st = algo.store(self, st, steps, goal, es0, tested)
    return st.replace(env=new_env), {"student": from_student.sum(), "resets": n_bad}

  # Learning ---------------------------------------------------------------------------------
  def td3_updates(self, nets, ts: TD3State, hp: TD3Hyper, key, n_updates, sample):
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
    """The updates one iteration owes: the low level's (or flat agent's), then the algorithm's
    high-level ones. `t`: env steps so far (unbatched)."""
    k_lo, k_hi = jax.random.split(key)
    with jax.named_scope("lo"):
      lo, lo_cl, lo_al = self.td3_updates(self.lo_nets, st.lo, st.hyper.lo, k_lo,
                                          self.n_lo_updates,
                                          lambda k: self.algo.low_batch(self, st, k))
    st = st.replace(lo=lo)
    with jax.named_scope("hi"):
      st, hi_losses = self.algo.update_high(self, st, k_hi, t)
    return st, {"lo_critic": lo_cl, "lo_actor": lo_al, **hi_losses}

  @property
  def n_phases(self) -> int:
    """TrainConfig.n_phases: the algorithm's phases that fit the run."""
    return self.cfg.n_phases

  @property
  def merge_steps(self) -> tuple[int, ...]:
    """The env steps at which the algorithm's phases end (HiRL's merges; none without phases)."""
    return self.algo.merge_steps(self.cfg.total_steps)

  def iteration(self, st: TrainState, it: jax.Array) -> tuple[TrainState, dict]:
    """Collect `segments_per_iter` segments, then update (after the warm-up). `it` is the global
    iteration index: unbatched, so that the warm-up and phase branches stay real branches
    under vmap."""
    cfg = self.cfg
    t = it * cfg.steps_per_iter
    warm = t < cfg.warmup_steps
    st, student_on = self.algo.iteration_start(self, st, t)
    key, k_seg, k_upd = jax.random.split(st.key, 3)
    st = st.replace(key=key)

    def seg(i, carry):
      s, n = carry
      s, n_i = self._segment(s, jax.random.fold_in(k_seg, i), warm, student_on)
      return s, jax.tree.map(jnp.add, n, n_i)

    zero = jnp.zeros((), jnp.int32)
    st, counts = jax.lax.fori_loop(0, cfg.segments_per_iter, seg,
                                   (st, {"student": zero, "resets": zero}))
    no_losses = {n: jnp.zeros(()) for n in self.algo.loss_names}
    st, losses = jax.lax.cond(warm, lambda s, k: (s, no_losses),
                              lambda s, k: self._update(s, k, t), st, k_upd)
    st = self.algo.iteration_end(self, st, t)
    st = st.replace(steps=st.steps + cfg.steps_per_iter)
    bad_loss = jnp.logical_not(jnp.all(jnp.isfinite(jnp.stack(list(losses.values())))))
    logs = {**losses, "updated": jnp.logical_not(warm), "physics_resets": counts["resets"],
            "nonfinite_losses": bad_loss.astype(jnp.int32)}
    return st, {**logs, **self.algo.iteration_logs(self, counts)}

  # Evaluation -------------------------------------------------------------------------------
  def policy_init(self) -> PolicyCarry:
    """The acting policy's carry at an episode's start (one env, unbatched)."""
    return PolicyCarry(t=jnp.zeros((), jnp.int32), subgoal=jnp.zeros(len(self.dims)),
                       prev_obs=jnp.zeros(self.env.observation_size))

  def policy_step(self, st: TrainState, carry: PolicyCarry, obs: jax.Array, goal: jax.Array
                  ) -> tuple[jax.Array, PolicyCarry]:
    """The noise-free policy for one env: (action, next carry) from its obs and task goal. A
    hierarchy picks a subgoal with the high level every c steps and moves it by the goal
    transition in between; the low level acts on it: what `evaluate` does with `subgoal` and
    `low_action` per segment (tests/test_run.py checks the two agree), one step at a time
    for `hirl_jax.load_policy` and experiments/render.py."""
    return self.algo.policy_step(self, st, carry, obs, goal)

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
    return and whether it succeeded at any step, and `record(env_state, subgoal)` after every
    env step (the subgoal the low level acted on in it; a flat policy's is empty) stacked on a
    leading time axis (None without `record`; experiments/endings.py)."""
    env, cfg, algo = self.env, self.cfg, self.algo
    goals = env.eval_goals
    n_goals = goals.shape[0]
    es = jax.vmap(self._reset)(jax.random.split(key, n_goals * n_ep), jnp.repeat(goals, n_ep, 0))
    length = env.config.episode_length

    def seg(carry, _):
      es, ret, anyok = carry
      g = self.subgoal(st, es, None, False, False)[0]

      def step(c2, _):
        es, g, ret, anyok = c2
        es2 = jax.vmap(env.step)(es, self.low_action(st, algo.acting_obs(self, es), g, None,
                                                     False, False))
        g2 = algo.next_subgoal(self, es.obs, g, es2.obs)
        return (es2, g2, ret + es2.reward, anyok | es2.info["success"]), (
            None if record is None else record(es2, g))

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
    # the losses are means over the iterations that updated; the fault counters are sums:
    # iterations with a non-finite loss, envs reset after a physics blow-up, and (below) the
    # non-finite network parameters at the block's end; the algorithm's own logs are means
    out = {k: jnp.where(logs["updated"], logs[k], 0.0).sum() / n for k in self.algo.loss_names}
    out.update({k: logs[k].sum() for k in ("physics_resets", "nonfinite_losses")})
    out["nonfinite_params"] = sum(jnp.sum(~jnp.isfinite(x))
                                  for x in jax.tree.leaves(self.algo.params(st)))
    out.update({k: v.mean() for k, v in logs.items()
                if k not in out and k not in ("updated",)})
    key, k_eval = jax.random.split(st.key)
    st = st.replace(key=key)
    with jax.named_scope("evaluate"):
      metrics = self.evaluate(st, k_eval)
    return st, {**metrics, **out, "steps": st.steps}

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


def make_train(env, config: TrainConfig = TrainConfig()) -> Trainer:
  """A `Trainer` for `env` (an `envs.make` environment or anything with its interface)."""
  return Trainer(env, config)


def _validate(env, cfg: TrainConfig) -> None:
  def bad(key, value, allowed):
    raise ValueError(f"{key}={value!r}: {allowed}")

  for k in ("num_envs", "total_steps", "eval_every", "eval_episodes", "c", "batch_size",
            "buffer_size", "policy_delay", "segments_per_iter"):
    if getattr(cfg, k) <= 0:
      bad(k, getattr(cfg, k), "must be > 0")
  if cfg.warmup_steps < 0:
    bad("warmup_steps", cfg.warmup_steps, "must be >= 0")
  if not cfg.update_ratio > 0:
    bad("update_ratio", cfg.update_ratio, "must be > 0")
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
  check_update_count(cfg, "low", cfg.update_ratio * s)
  cfg.algo.validate(env, cfg)

