"""brax's own trainers on this project's tasks: `ppo.train` on `envs.to_brax` of the point maze,
and `sac.train` through the runner (`algo=brax_sac`) learning the point maze's first goal.

brax's trainers jit their own functions, so `compiler_options` cannot reach them; each test
runs in a subprocess with `quick.XLA_FLAGS` (XLA's CPU backend optimisation off, as the other
tests' short programs), which apply to every program it compiles. On this 2-core CPU that
halved the tiny SAC run on the point maze (100 s to 50 s, docs/ci-profile.md).
tests/test_brax.py checks the runner's side and the adapter without running brax's trainers.
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np

import quick
from hirl_jax import run_folder

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _python(code: str, *args: str, timeout: int = 900) -> str:
  env = {**os.environ, "XLA_FLAGS": (os.environ.get("XLA_FLAGS", "") + " " + quick.XLA_FLAGS),
         "PYTHONPATH": os.pathsep.join([ROOT, os.path.join(ROOT, "experiments")])}
  r = subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], capture_output=True,
                     text=True, env=env, cwd=ROOT, timeout=timeout)
  assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
  return r.stdout


TRAIN = """
  import json, sys
  import jax, numpy as np
  from experiments import run
  run.use_compilation_cache()  # as the runner and the other tests (no help on a clean CI)
  import envs
  from envs import brax_bridge  # noqa: F401  (jax compatibility for brax's trainers)
  from brax.training.agents.ppo import train as ppo

  task = sys.argv[1]
  env = envs.to_brax(envs.make(task, episode_length=20))
  eval_env = envs.to_brax(envs.make(task, episode_length=20, mode="eval"))
  n_goals = len(eval_env.env.eval_goal_names)
  evals = []
  make_policy, params, _ = ppo.train(
      environment=env, num_timesteps=256, episode_length=20, num_evals=2, seed=0,
      eval_env=eval_env, num_eval_envs=n_goals, wrap_env_fn=envs.brax_wrap,
      deterministic_eval=True, normalize_observations=True, num_envs=4, batch_size=4,
      num_minibatches=2, unroll_length=5, num_updates_per_batch=1,
      progress_fn=lambda step, m: evals.append(
          (int(step), {k: float(np.asarray(v)) for k, v in m.items()})))
  state = jax.jit(eval_env.reset)(jax.random.PRNGKey(1))
  action = make_policy(params, deterministic=True)(state.obs, jax.random.PRNGKey(2))[0]
  print("RESULT" + json.dumps({"n_goals": n_goals, "evals": evals, "action_size": env.action_size,
                               "action": np.asarray(action).tolist()}))
"""


# PPO on the point maze here; SAC runs in the learning test below, through the runner. The adapter
# and brax's wrappers (envs/brax_bridge.py) are one code path for every task, and the MJX ants'
# steps are tested in test_envs.py and test_faithful.py, so a trainer on the ant exercises
# nothing these miss and compiles the ant step again in each of brax's programs: PPO on Ant Maze
# cost ~115 s alone, SAC on Ant Maze 212 s of a two-worker CI run (docs/ci-profile.md), and both
# were taken out.
def test_brax_ppo_runs_on_the_adapted_point_maze():
  """A tiny budget of brax's `ppo.train` (256 env steps, 20-step episodes): its training loop,
  its evaluator on the eval env (one episode per eval goal) and its policy all run on
  `envs.to_brax(envs.make("pointmaze"))`, and every metric they report is finite."""
  r = json.loads(_python(TRAIN, "pointmaze").split("RESULT", 1)[1])
  steps = [s for s, _ in r["evals"]]
  assert steps[0] == 0 and len(steps) == 2 and steps[1] >= 256, steps
  m = r["evals"][1][1]
  assert all(np.isfinite(v) for v in m.values()), m
  losses = [k for k in m if k.startswith("training/") and k.endswith("loss")]
  assert len(losses) >= 3, sorted(m)  # total, policy, value, entropy
  for i in range(r["n_goals"]):  # the adapter's per-goal eval metrics reach brax's evaluator
    for c in ("success", "final_distance"):
      assert f"eval/episode_{c}_{i}" in m, (c, i, sorted(m))
  # the task's reward (minus the distance to the goal) is what brax's evaluator summed
  assert -1e4 < m["eval/episode_reward"] < 0, m["eval/episode_reward"]
  assert 0 < m["eval/episode_final_distance_0"] * r["n_goals"] < 40, m
  a = np.asarray(r["action"])
  assert a.shape == (r["action_size"],) and np.isfinite(a).all() and (np.abs(a) <= 1).all()


LEARN = """
  import functools, json, sys
  import numpy as np
  from experiments import brax_baselines
  from experiments import run

  real = brax_baselines.train_fn

  def train_fn(algo):  # records brax's evaluation before training, which the runner skips
    train = real(algo)

    @functools.wraps(train)  # the runner checks brax.* against train's signature
    def recorded(**kw):
      def progress(step, metrics):
        if step == 0:
          with open(sys.argv[1], "w") as f:
            json.dump({k: float(np.asarray(v)) for k, v in metrics.items()}, f)
        kw["progress_fn"](step, metrics)
      return train(**{**kw, "progress_fn": progress})
    return recorded

  brax_baselines.train_fn = train_fn
  sys.exit(run.main(sys.argv[2:]))
"""


def test_brax_sac_learns_the_point_mazes_first_goal(tmp_path):
  """`algo=brax_sac` through the runner, with the config's settings but for a smaller replay
  warm-up and batch: success at (16, 0), 16 units along the maze's first corridor, from 0
  before training (brax's own evaluation at step 0) to >= 0.8 by 4.5k env steps (flat TD3
  here needs about 20k: docs/results/point/README.md)."""
  out, before = tmp_path / "run", tmp_path / "before.json"
  _python(LEARN, str(before), "env=pointmaze", "algo=brax_sac", "steps=4500", "eval_every=1500",
          "eval_episodes=5", "brax.min_replay_size=1000", "brax.batch_size=128", f"out={out}")
  untrained = json.loads(before.read_text())
  n_goals = 3  # eval goals dealt round robin: brax's mean over envs is 1/3 of a goal's mean
  rows = [r for r in run_folder.read_rows(str(out / "metrics.csv")) if r["goal"] == "16,0"]
  assert len(rows) == 3, rows
  print("before training:", {k: v for k, v in untrained.items() if k.endswith("_0")},
        "\nafter:", [(r["step"], r["success"], r["final_distance"]) for r in rows])
  assert all(np.isfinite(v) for v in untrained.values()), untrained
  losses = ("actor_loss", "critic_loss", "alpha_loss")
  assert all(np.isfinite(r[k]) for r in rows for k in losses + ("final_distance",)), rows
  assert untrained["eval/episode_success_0"] == 0.0
  assert rows[-1]["success"] >= 0.8, rows
  assert rows[-1]["final_distance"] < 0.5 * n_goals * untrained["eval/episode_final_distance_0"]
  summary = json.loads((out / "summary.json").read_text())
  assert summary["first_success"]["16,0"]["steps"][0] <= rows[-1]["step"], summary
