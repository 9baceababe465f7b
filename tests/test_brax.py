"""The brax bridge (envs/brax_bridge.py) and brax's SAC and PPO as baselines in the runner."""

import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from doubles import FreePointMaze, free_point_maze
from envs import brax_bridge  # noqa: F401  (registers hirl_<task> with brax)
from hirl_jax import runtime

from experiments import compare  # noqa: E402
from experiments import results  # noqa: E402
from hirl_jax import run_folder
from experiments import run  # noqa: E402


def test_adapter_gives_the_envs_obs_reward_and_done():
  """The adapter (and brax's registry entry) against the env it wraps, stepped side by side.
  The env is the point maze's test double (tests/doubles.py): the adapter passes the task's
  state, reward and info through whatever the physics, and the double's step compiles in a
  fraction of MJX's (the MJX envs' own steps are tested in test_envs.py and test_faithful.py)."""
  import brax.envs
  with free_point_maze():  # the registry builds its env by name, as users' code does
    env = envs.make("pointmaze", episode_length=5)
    b = brax.envs.get_environment("hirl_pointmaze", episode_length=5)
  assert isinstance(env, FreePointMaze) and isinstance(b.env, FreePointMaze)
  assert isinstance(b, brax.envs.Env) and b.observation_size == 5 + 2 and b.action_size == 2
  assert sorted(brax_bridge.REGISTERED) == sorted("hirl_" + t for t in envs.TASKS)
  assert brax.envs.get_environment("hirl_antfall").env.task is envs.TASKS["antfall"]
  lo, hi = env.action_low, env.action_high
  actions = jnp.asarray([[0.5, -1.0], [1.0, 0.2], [-0.3, 0.9], [0.0, 0.0], [1.0, 1.0]])

  @jax.jit
  def both(key):  # the env and the adapter side by side, one compiled program
    def body(c, a):
      s, bs = env.step(c[0], lo + (a + 1) / 2 * (hi - lo)), b.step(c[1], a)
      return (s, bs), (jnp.concatenate([s.obs, s.info["goal"]]), s.reward, s.done, bs.obs,
                       bs.reward, bs.done)
    s, bs = env.reset(key), b.reset(key)
    first = (jnp.concatenate([s.obs, s.info["goal"]]), bs.obs)
    return first, jax.lax.scan(body, (s, bs), actions)[1]

  (obs0, bobs0), (obs, rew, done, bobs, brew, bdone) = both(jax.random.PRNGKey(3))
  np.testing.assert_array_equal(bobs0, obs0)
  np.testing.assert_allclose(bobs, obs, atol=1e-6)
  np.testing.assert_allclose(brew, rew, atol=1e-6)
  # the env's `done` is its time limit only; the adapter has no terminal states, and brax's
  # EpisodeWrapper marks the time limit as truncation (below)
  assert done.tolist() == [False] * 4 + [True]
  assert bdone.dtype == jnp.float32 and (bdone == 0).all()

  w = envs.brax_wrap(b, episode_length=5)

  @jax.jit
  def wrapped(key):
    ws = w.reset(jax.random.split(key, 3))
    def body(ws, _):
      ws = w.step(ws, jnp.zeros((3, 2)))
      return ws, (ws.done, ws.info["truncation"], ws.obs[:, 4], ws.info["goal"])
    return ws.info["goal"], jax.lax.scan(body, ws, None, 6)[1]

  goals0, (wdone, trunc, t_obs, goals) = wrapped(jax.random.PRNGKey(3))
  assert (wdone[:5] == (jnp.arange(5) == 4)[:, None]).all() and (trunc[:5] == wdone[:5]).all()
  # the step that hits the time limit returns a fresh reset (as brax's auto-reset does): new
  # goals, the step counter (in obs) from 0
  np.testing.assert_array_equal(goals[3], goals0)
  assert (jnp.abs(goals[4] - goals0).sum(-1) > 1e-3).all()
  np.testing.assert_allclose(t_obs[3:], [[0.004] * 3, [0.0] * 3, [0.001] * 3], atol=1e-7)
  assert (wdone[5] == 0).all()


def test_eval_goals_are_dealt_round_robin_and_scored_at_the_last_step():
  b = envs.to_brax(FreePointMaze(mode="eval", episode_length=3))  # the double: see above
  w = envs.brax_wrap(b, episode_length=3)

  @jax.jit
  def rollout(key):
    ws = w.reset(jax.random.split(key, 6))
    def body(ws, _):
      ws = w.step(ws, jnp.ones((6, 2)))
      return ws, ws.metrics
    return ws.info["goal"], jax.lax.scan(body, ws, None, 3)[1]

  goals, m = rollout(jax.random.PRNGKey(0))
  np.testing.assert_array_equal(goals, b.env.eval_goals[jnp.arange(6) % 3])
  for t in range(3):
    for i in range(3):
      on = (jnp.arange(6) % 3 == i) & (t == 2)
      np.testing.assert_allclose(m[f"final_distance_{i}"][t],
                                 jnp.where(on, m["distance"][t], 0.0), atol=1e-6)
      np.testing.assert_allclose(m[f"success_{i}"][t], jnp.where(on, m["success"][t], 0.0))


@pytest.mark.parametrize("algo", ["brax_sac", "brax_ppo"])
def test_runner_turns_brax_evaluations_into_the_projects_rows(algo, tmp_path, monkeypatch):
  """The runner's side of algo=brax_*: what it passes to brax's train, and how brax's eval
  metrics become metrics.csv rows (x G for the round-robin goals), summary.json, TensorBoard
  and a compare.py overlay. brax's train is replaced by one that checks its arguments and
  reports known metrics. brax's trainers themselves run in tests/test_brax_train.py (a
  minute or more of compiling per trainer and task)."""
  import inspect

  from experiments import brax_baselines
  real = brax_baselines.train_fn(algo)
  calls = []
  # a clock that moves only inside brax's train: 50 s to start, 10 s per evaluation
  clock = [0.0]
  monkeypatch.setattr(brax_baselines.time, "perf_counter", lambda: clock[0])

  def fake_train(**kw):
    calls.append(kw)
    clock[0] += 50.0
    assert kw["wrap_env_fn"] is envs.brax_wrap and kw["deterministic_eval"] is True
    assert kw["num_eval_envs"] == 3 * 4 and kw["num_evals"] == 3 and kw["episode_length"] == 100
    assert kw["eval_env"].env.config.mode == "eval" and kw["environment"].env.config.mode == "train"
    assert kw["num_envs"] == 8 and kw["seed"] == 7 + len(calls) - 1
    kw["progress_fn"](0, {"eval/episode_success_0": 9.0})  # brax's eval before training: skipped
    for b, step in enumerate((2010, 4020)):
      m = {f"eval/episode_{c}_{i}": np.float32((i + 1) * (b + 1) * 0.05 + len(calls))
           for c in ("success", "any_success", "final_distance", "return") for i in range(3)}
      clock[0] += 10.0
      kw["progress_fn"](step, {**m, "training/critic_loss": 0.5 * b, "training/sps": 1e3})
    return None, None, {}

  fake_train.__signature__ = inspect.signature(real)
  monkeypatch.setattr(brax_baselines, "train_fn", lambda a: fake_train)
  # /proc/stat's (steal, total) as read at each seed's start and after each of its evaluations
  readings = iter([(0, 0), (5, 100), (25, 200), (25, 300), (55, 400), (65, 500)])
  monkeypatch.setattr(runtime, "cpu_times", lambda: next(readings))
  out = tmp_path / algo
  assert run.main(["env=pointmaze", f"algo={algo}", "seeds=2", "seed=7", "steps=4000",
                   "eval_every=2000", "eval_episodes=4", "brax.num_envs=8",
                   "brax.min_replay_size=100", "logger=csv,tensorboard", f"out={out}"]
                  if algo == "brax_sac" else
                  ["env=pointmaze", f"algo={algo}", "seeds=2", "seed=7", "steps=4000",
                   "eval_every=2000", "eval_episodes=4", "brax.num_envs=8",
                   "logger=csv,tensorboard", f"out={out}"]) == 0
  assert len(calls) == 2
  ckpt = "checkpoint_logdir" if algo == "brax_sac" else "save_checkpoint_path"
  assert calls[1][ckpt] == os.path.abspath(out / "checkpoints" / "seed_1")
  rows = run_folder.read_rows(str(out / "metrics.csv"))
  assert len(rows) == 2 * 2 * 3  # seeds x evaluations x goals
  for r in rows:
    i, b = ["16,0", "16,16", "0,16"].index(r["goal"]), [2010, 4020].index(r["step"])
    want = 3 * ((i + 1) * (b + 1) * 0.05 + r["seed"] + 1)
    for c in ("success", "any_success", "final_distance", "return"):
      assert r[c] == pytest.approx(want, rel=1e-6), (r, c)
    assert r["critic_loss"] == 0.5 * b and "sps" not in r
    # each seed's clock starts at its own start, not at the run's (seed 1 would read 120, 130)
    assert r["seconds"] == [60.0, 70.0][b]
    # and its `steal` is the share stolen since its last row (or its start)
    assert r["steal"] == pytest.approx([[0.05, 0.2], [0.3, 0.1]][r["seed"]][b])
  summary = json.loads((out / "summary.json").read_text())
  assert summary["final_success"]["16,16"] == pytest.approx([3 * (0.2 + 1), 3 * (0.2 + 2)])
  tb = results.read_tensorboard(str(out / "tensorboard" / "seed_1"))
  assert tb["eval/16_0/success"] == [(2010, pytest.approx(3 * 2.05)), (4020, pytest.approx(3 * 2.1))]
  assert tb["train/critic_loss"] == [(2010, 0.0), (4020, 0.5)]
  for f in ("config.yaml", "learning_curves.png", "best_final.png"):
    assert (out / f).stat().st_size > 0, f
  assert json.loads((out / "machine.json").read_text()) == [{"from_step": 0,
                                                             **run_folder.this_machine()}]
  assert compare.main([str(out), str(out), "--out", str(tmp_path / "cmp")]) == 0


@pytest.mark.parametrize("args,words", [
    (["algo=brax_sac", "+brax.num_env=4"], ["brax.num_env", "allowed", "num_envs"]),
    (["algo=brax_sac", "+brax.seed=4"], ["brax.seed", "set by the runner"]),
    (["algo=brax_ppo", "brax.num_envs=7"], ["brax.num_envs=7", "multiple"]),
    (["algo=brax_sac", "train.num_envs=4"], ["train.num_envs", "brax"]),
    (["algo=brax_sac", "resume=true"], ["resume", "cannot resume"]),
    (["algo=brax_ppo", "compile=quick"], ["compile=quick", "compile=optimized"]),
    (["logger=wandb"], ["logger='wandb'", "tensorboard"]),
])
def test_bad_brax_input_is_one_line_exit_2(args, words, capsys, tmp_path):
  assert run.main(["env=pointmaze", "steps=4000", f"out={tmp_path / 'x'}"] + args) == 2
  err = capsys.readouterr().err.strip()
  assert err.count("\n") == 0 and all(w in err for w in words), err


def test_tensorboard_log_reads_back_the_rows(tmp_path):
  rows = [{"step": s, "seconds": 1.0, "seed": seed, "goal": g, "success": 0.1 * s + seed,
           "any_success": 0.5, "return": -3.0 * s, "final_distance": 2.0, "lo_critic": s / 7}
          for s in (1, 2) for seed in (0, 1) for g in ("a", "b,1")]
  log = results.TensorBoardLog(str(tmp_path), 2)
  log.write(rows[:4])
  log.write(rows[4:])
  log.close()
  for seed in (0, 1):
    tb = results.read_tensorboard(str(tmp_path / "tensorboard" / f"seed_{seed}"))
    assert tb["eval/a/success"] == [(1, pytest.approx(0.1 + seed)), (2, pytest.approx(0.2 + seed))]
    assert tb["train/lo_critic"] == [(1, pytest.approx(1 / 7)), (2, pytest.approx(2 / 7))]
    assert tb["eval/b_1/return"] == [(1, -3.0), (2, -6.0)]
  assert "train/seconds" in tb and len(tb["train/seconds"]) == 2


@pytest.mark.parametrize("algo", ["brax_sac", "brax_ppo"])
def test_load_policy_acts_as_brax_policy_on_the_adapter(algo, tmp_path):
  """`hirl_jax.load_policy` on a brax run folder: the last complete checkpoint of the seed's
  folder, saved as brax's train saves it (the agent's checkpoint.save with its
  network_config), acts as brax's own deterministic policy does through `envs.to_brax`. The
  parameters are a fresh init with a normalizer fitted to non-trivial obs, so a wrong obs
  layout or scaling shows. (The adapter's `control`, which both use, is checked against the
  task's own step above.)"""
  from brax.training.acme import running_statistics, specs
  from brax.training.agents.ppo import checkpoint as ppo_checkpoint
  from brax.training.agents.ppo import networks as ppo_networks
  from brax.training.agents.sac import checkpoint as sac_checkpoint
  from brax.training.agents.sac import networks as sac_networks

  from hirl_jax import load_policy

  env = envs.make("pointmaze", episode_length=100)
  b = envs.to_brax(env)
  nets_mod, checkpoint = ((sac_networks, sac_checkpoint) if algo == "brax_sac"
                          else (ppo_networks, ppo_checkpoint))
  factory = (sac_networks.make_sac_networks if algo == "brax_sac"
             else ppo_networks.make_ppo_networks)
  nets = factory(b.observation_size, b.action_size,
                 preprocess_observations_fn=running_statistics.normalize)
  k = jax.random.split(jax.random.PRNGKey(5), 4)
  norm = running_statistics.init_state(specs.Array((b.observation_size,), jnp.float32))
  obs = 3.0 + 5.0 * jax.random.normal(k[0], (64, b.observation_size))
  norm = running_statistics.update(norm, obs)
  policy_params = nets.policy_network.init(k[1])
  params = ((norm, policy_params) if algo == "brax_sac"
            else (norm, policy_params, nets.value_network.init(k[2])))
  config = checkpoint.network_config(observation_size=b.observation_size,
                                     action_size=b.action_size, normalize_observations=True,
                                     network_factory=factory)
  out = tmp_path / "run"
  (out / "checkpoints").mkdir(parents=True)
  (out / "config.yaml").write_text(
      f"algo: {algo}\nenv: pointmaze\nenv_overrides: {{episode_length: 100}}\nseeds: 2\n")
  for seed, step in ((0, 2000), (0, 4000), (1, 2000)):
    checkpoint.save(str(out / "checkpoints" / f"seed_{seed}"), step,
                    params if step == 4000 else jax.tree.map(jnp.zeros_like, params), config)
  os.makedirs(out / "checkpoints" / "seed_0" / f"{6000:012d}")  # a save cut short: skipped

  policy = load_policy(str(out), seed=0)
  assert policy.checkpoint == 4000 and not policy.hierarchical
  brax_act = nets_mod.make_inference_fn(nets)(params, deterministic=True)
  obs = obs[:8, : env.observation_size]
  goals = jax.random.uniform(k[3], (8, env.goal_size), minval=-4.0, maxval=20.0)
  carry = policy.init()
  for o, g in zip(obs, goals):
    action, carry = policy.act(carry, o, g)
    want = b.control(brax_act(jnp.concatenate([o, g]), k[0])[0])
    np.testing.assert_allclose(action, want, rtol=1e-6, atol=1e-6)
  assert int(carry.t) == 8 and float(jnp.abs(jnp.diff(jax.vmap(
      lambda o, g: policy.act(policy.init(), o, g)[0])(obs, goals), axis=0)).min()) > 1e-4
  with pytest.raises(ValueError, match="seed=2"):
    load_policy(str(out), seed=2)
  with pytest.raises(ValueError, match="no complete brax checkpoint at step 6000"):
    load_policy(str(out), seed=0, step=6000)
