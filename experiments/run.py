"""Runs an experiment: every seed vmapped in one jitted program, evaluated every `eval_every`.

    python experiments/run.py env=pointmaze algo=hiro seeds=2 steps=150000 out=DIR
    python experiments/run.py env=antmaze seeds=10 train.num_envs=4 hyper.lo.critic_lr=3e-4

Overrides are Hydra's key=value: `env=`, `algo=` and `schedule=` pick
experiments/configs/{env,algo,schedule}/*.yaml (schedule=paper, the default, is the reference's; fast is
the CPU schedule of docs/schedules.md),
any other key is a path in experiments/configs/config.yaml. The run goes block by block (one
block = `eval_every` env steps per seed, then an evaluation) through one compiled program, and
rewrites these after every block (the plots at most once a minute, and at the end), so a
stopped run keeps what it had:

  DIR/config.yaml           the resolved config
  DIR/metrics.csv           one row per (step, seed, eval goal): `seconds` (wall-clock since
                            the run started, compile included), `steal` (the share of the
                            machine's CPU time its hypervisor took during the block: minutes
                            read while it is high are slower than the machine; empty where
                            /proc/stat has none), success, any-step success, return, final
                            distance, and the block's mean training losses
  DIR/machine.json          what ran it, one entry per start (a resume adds one): the CPU's
                            model and vector extensions, the cores, jax's versions, JAX's
                            backend and device, and the env step it started from: minutes
                            compare between like machines
  DIR/summary.json          {"final_success": {goal: [per seed]}, "best_success": {...},
                             "stats": mean, IQM and bootstrap 95 % CI of both across seeds}
  DIR/learning_curves.png   success vs steps, mean and CI across seeds, a panel per eval goal
  DIR/best_final.png        best and final success per seed
  DIR/checkpoints/          orbax checkpoints every `checkpoint_every` evaluations (the newest
                            `keep_checkpoints`, and those whose index is a multiple of
                            `keep_every`)

`resume=true` continues a stopped run from its last checkpoint (the config must match, but for
`steps`: a larger `steps` extends a finished or stopped run, as if it had been asked for from
the start; for hirl and its ablations only as long as the number of student phases, which sets
each merge's beta, stays the same). A fresh run refuses an `out` that already holds one, so nothing written is ever overwritten.

`workers=N` (N > 1) runs the seeds in N processes instead, one seed per process, each pinned to
its own CPU core: seed i is an ordinary 1-seed run (`only_seed=i`, the same stream as in the
vmapped run) in DIR/seed-i/, with its own checkpoints, log (run.log) and `seconds` clock, and
DIR's metrics.csv, summary.json and plots hold the seeds 0..k-1 that have finished. On a CPU
this beats the vmap (`python benchmarks/seed_processes.py`); on an accelerator, keep the vmap.
"""

from __future__ import annotations

import os
import sys
import textwrap
import time


from hirl_jax import run_folder
from hirl_jax.run_folder import (
    BEST_FINAL, CHECKPOINTS, CONFIG, ENV_DEFAULTS_ALLOWED, LEARNING_CURVES, METRICS, SUMMARY,
    Checkpoints, DamagedCheckpoint, FolderInUse, WriteFailed, as_current, build_from_config,
    env_overrides_of, latest_checkpoint, record_machine, seed_dir)
from hirl_jax.runtime import cpu_times, steal_share
from hirl_jax.train import QUICK_COMPILE, vmap_seeds  # noqa: E402

CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")
GROUPS = ("env", "algo", "schedule")  # config groups: `key=name` picks configs/<key>/<name>.yaml
COMPILE = {"optimized": None, "quick": QUICK_COMPILE}  # compile=: the training programs' options


def use_compilation_cache() -> None:
  """JAX's persistent compilation cache, in $JAX_COMPILATION_CACHE_DIR or the repository's
  .jax_cache: a rerun, or a resumed run, loads its compiled programs instead of compiling."""
  import jax
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  jax.config.update("jax_compilation_cache_dir", os.environ.get(
      "JAX_COMPILATION_CACHE_DIR", os.path.join(root, ".jax_cache")))
  if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


def usage() -> str:
  """`--help`: the command line, the config groups with their choices (the default first),
  and config.yaml's top-level keys with their defaults and the first line of their comments."""
  import re
  with open(os.path.join(CONFIG_DIR, "config.yaml")) as f:
    text = f.read()
  defaults = dict(re.findall(r"^  - (\w+): (\w+)$", text, re.M))
  lines = ["usage: python experiments/run.py [key=value ...]   (or python -m experiments.run)",
           "", "Trains, evaluates every eval_every env steps and writes a run folder",
           "(docs/guide.md). Overrides are Hydra's key=value.", "", "config groups:"]
  for group in GROUPS:
    names = sorted(f[:-5] for f in os.listdir(os.path.join(CONFIG_DIR, group))
                   if f.endswith(".yaml"))
    default = defaults.get(group)
    lines += textwrap.wrap(f"{default} (default); " + ", ".join(n for n in names if n != default),
                           98, initial_indent=f"  {group + '=':10s} ", subsequent_indent=" " * 13)
  lines += ["", "common keys (default, what it does):"]
  for key, value, comment in _top_level_keys(text):
    lines += textwrap.wrap(comment, 98, initial_indent=f"  {key + '=' + value:22s} ",
                           subsequent_indent=" " * 25)
  lines += ["", "train.KEY=... and hyper.lo|hi.KEY=...: the algorithm's settings, listed with "
            "their defaults", "in experiments/configs/config.yaml (the whole config, with "
            "comments)."]
  return "\n".join(lines)


def _top_level_keys(text: str) -> list[tuple[str, str, str]]:
  """(key, default, its whole comment) for each commented top-level key of a config's text."""
  import re
  keys = []
  for line in text.splitlines():
    top = re.match(r"^(\w+): ([^#]*?)\s*#\s*(.*)$", line)
    more = re.match(r"^\s+#\s*(.*)$", line)
    if top:
      keys.append(list(top.groups()))
    elif more and keys and keys[-1] is not None:
      keys[-1][2] += " " + more.group(1)
    elif not line.startswith(" "):
      keys.append(None)  # an uncommented key or a section: its comment lines are not ours
  return [tuple(k) for k in keys if k is not None]


class UsageError(Exception):
  """Bad input: reported as one line, exit code 2, before anything is compiled."""


def compose(overrides: list[str]):
  """The resolved OmegaConf config for `overrides` (UsageError on anything Hydra rejects)."""
  from hydra import compose as hydra_compose, initialize_config_dir
  from hydra.errors import HydraException
  from omegaconf import OmegaConf
  from omegaconf.errors import OmegaConfBaseException

  overrides = [f"logger=[{o.split('=', 1)[1]}]" if o.startswith("logger=") and "," in o
               and not o.startswith("logger=[") else o for o in overrides]  # logger=csv,tensorboard
  for o in overrides:
    if "=" not in o:
      raise UsageError(f"argument {o!r} is not key=value")
    key, value = o.split("=", 1)
    if key in GROUPS:
      allowed = sorted(f[:-5] for f in os.listdir(os.path.join(CONFIG_DIR, key))
                       if f.endswith(".yaml"))
      if value not in allowed:
        raise UsageError(f"{key}={value!r}: allowed: {', '.join(allowed)}")
  try:
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base=None):
      cfg = hydra_compose("config", overrides=overrides)
    OmegaConf.resolve(cfg)
  except (HydraException, OmegaConfBaseException, ValueError, TypeError) as e:
    lines = str(e).strip().splitlines() or [type(e).__name__]
    _explain_train_key(lines[0], overrides)
    raise UsageError(lines[0]) from None
  return cfg


def _explain_train_key(error: str, overrides: list[str]) -> None:
  """A UsageError that says why Hydra could not override `train.KEY`: not a setting of the
  algorithm (with the allowed ones), or one its name fixes (hiro_norelabel's relabel)."""
  import yaml

  from hirl_jax import algos
  kv = dict(o.split("=", 1) for o in overrides)
  bad = [k for k in kv if k.startswith("train.") and error == f"Could not override '{k}'."]
  if not bad:
    return
  key, name = bad[0][len("train."):], kv.get("algo", "hiro")
  if name not in algos.names():
    return
  value = yaml.safe_load(kv[bad[0]])
  try:
    algos.train_config(name, **{key: value})
  except ValueError as e:
    raise UsageError(f"train.{e}") from None
  raise UsageError(f"train.{key}={value!r}: algo={name} has it from its name; leave it out")


def _typed(key, value, default):
  """`value` as the type of `default` (int, float, bool, str or a tuple of ints), or a
  UsageError naming the key, the value and the type wanted."""
  def fail(want):
    raise UsageError(f"{key}={value!r}: expected {want}")
  if isinstance(default, bool):
    if not isinstance(value, bool):
      fail("true or false")
    return value
  if isinstance(default, int):
    if isinstance(value, bool) or not isinstance(value, int):
      fail("an integer")
    return value
  if isinstance(default, float):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
      fail("a number")
    return float(value)
  if isinstance(default, str):
    if not isinstance(value, str):
      fail("a string")
    return value
  if isinstance(default, tuple):
    if not isinstance(value, (list, tuple)) or not value or not all(
        isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in value):
      fail("a list of positive integers, e.g. [300,300]")
    return tuple(value)
  return value


def estimate_memory(trainer, hyper, seeds) -> tuple[float, float]:
  """(estimated peak bytes, available bytes). The estimate is 1.5 x the vmapped train state
  (buffers dominate; measured: 10 seeds of Ant Maze HIRO peak at 1.45x their 4.2 GB state)
  plus 0.5 GB for the runtime; it comes from shapes alone, nothing is compiled."""
  import jax
  keys = jax.ShapeDtypeStruct((seeds, 2), jax.numpy.uint32)
  shapes = jax.eval_shape(jax.vmap(trainer.init, in_axes=(0, None)), keys, hyper)
  state = sum(x.size * x.dtype.itemsize for x in jax.tree.leaves(shapes))
  avail = None
  try:
    with open("/proc/meminfo") as f:
      for line in f:
        if line.startswith("MemAvailable:"):
          avail = int(line.split()[1]) * 1024
  except OSError:
    pass
  if avail is None:
    avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
  return 1.5 * state + 0.5e9, float(avail)


def loggers(cfg) -> tuple[str, ...]:
  """`logger` as a tuple of names from results.LOGGERS (UsageError otherwise)."""
  from omegaconf import ListConfig

  from experiments import results
  value = list(cfg.logger) if isinstance(cfg.logger, ListConfig) else [cfg.logger]
  for v in value:
    if v not in results.LOGGERS:
      raise UsageError(f"logger={v!r}: allowed: {', '.join(results.LOGGERS)} "
                       f"(or both: logger=csv,tensorboard)")
  return tuple(value)


def _check_common(cfg) -> int:
  """Checks the keys every algorithm uses; returns the number of eval blocks."""
  def positive_int(key):
    v = cfg[key]
    if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
      raise UsageError(f"{key}={v!r}: must be a positive integer")
    return v

  for key in ("seeds", "steps", "eval_every", "eval_episodes", "checkpoint_every",
              "keep_checkpoints"):
    positive_int(key)
  if cfg.keep_every is not None and (not isinstance(cfg.keep_every, int)
                                     or isinstance(cfg.keep_every, bool) or cfg.keep_every <= 0):
    raise UsageError(f"keep_every={cfg.keep_every!r}: must be a positive integer (a checkpoint "
                     f"index is an evaluation block) or null")
  if not isinstance(cfg.resume, bool):
    raise UsageError(f"resume={cfg.resume!r}: must be true or false")
  try:
    env_overrides_of({"env": cfg.env, "env_defaults": cfg.env_defaults})
  except ValueError as e:
    raise UsageError(str(e)) from None
  if cfg.compile not in COMPILE:
    raise UsageError(f"compile={cfg.compile!r}: allowed: {', '.join(COMPILE)}")
  loggers(cfg)
  positive_int("workers")
  if cfg.only_seed is not None:
    v = cfg.only_seed
    if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < cfg.seeds:
      raise UsageError(f"only_seed={v!r}: must be one of the seeds' indices, 0 to "
                       f"{cfg.seeds - 1} (seeds={cfg.seeds}), or null")
    if cfg.workers > 1:
      raise UsageError(f"only_seed={v}, workers={cfg.workers}: one seed runs in one process; "
                       f"use workers=1 with only_seed")
  cores = len(os.sched_getaffinity(0))
  if cfg.workers > cores:
    raise UsageError(f"workers={cfg.workers}: this process may use {cores} CPU core"
                     f"{'s' if cores > 1 else ''}; allowed: 1 to {cores} (one process per core)")
  return -(-cfg.steps // cfg.eval_every)  # the budget rounded up to whole evaluation blocks


def build_brax(cfg, argv: list[str]) -> int:
  """The number of eval blocks for algo=brax_sac / brax_ppo; UsageError on bad values."""
  from experiments import brax_baselines
  for key in ("workers", "only_seed"):
    if cfg[key] not in (1, None):
      raise UsageError(f"{key}={cfg[key]}: algo={cfg.algo} runs its seeds one after another "
                       f"inside brax's train functions; leave {key} at its default")
  blocks = _check_common(cfg)
  own = [o.split("=", 1)[0] for o in argv if o.startswith(("train.", "hyper."))]
  if own:
    raise UsageError(f"{own[0]}: algo={cfg.algo} is brax's and takes no train.* or hyper.* "
                     f"settings; its settings are brax.* (experiments/configs/algo/"
                     f"{cfg.algo}.yaml)")
  if cfg.compile != "optimized":
    raise UsageError(f"compile={cfg.compile}: algo={cfg.algo} is compiled inside brax's train "
                     f"functions, which take no compiler options; use compile=optimized")
  if cfg.resume:
    raise UsageError(f"resume=true: algo={cfg.algo} cannot resume (brax's train functions "
                     f"start from scratch)")
  try:
    brax_baselines.check(cfg, blocks)
  except ValueError as e:
    raise UsageError(str(e)) from None
  return blocks


def build(cfg):
  """(env, Trainer, Hyper, n_blocks) from a composed config; UsageError on bad values."""
  from omegaconf import OmegaConf

  from hirl_jax import algos

  _check_common(cfg)
  train_kw = OmegaConf.to_container(cfg.train)
  hyper_kw = OmegaConf.to_container(cfg.hyper)
  try:
    algos.get_algo(cfg.algo)
  except ValueError as e:
    raise UsageError(str(e)) from None
  for k, v in train_kw.items():
    try:
      default = algos.setting_default(cfg.algo, k)
    except KeyError:
      raise UsageError(f"train.{k}={v!r}: not a setting of algo={cfg.algo}; allowed: "
                       f"{algos.setting_names(cfg.algo)}") from None
    train_kw[k] = _typed(f"train.{k}", v, default)
  for level in ("lo", "hi"):
    for k, v in hyper_kw[level].items():
      hyper_kw[level][k] = _typed(f"hyper.{level}.{k}", v, 0.0)
  for k, v in hyper_kw.items():
    if k not in ("lo", "hi"):
      hyper_kw[k] = _typed(f"hyper.{k}", v, 0.0)
  top = {k: cfg[k] for k in ("env", "env_defaults", "algo", "steps", "eval_every",
                             "eval_episodes")}
  try:
    env, trainer, hyper, blocks = build_from_config(
        {**top, "env_overrides": OmegaConf.to_container(cfg.env_overrides), "train": train_kw,
         "hyper": hyper_kw})
  except (ValueError, TypeError) as e:
    raise UsageError(str(e)) from None
  tc = trainer.cfg
  if cfg.workers > 1:  # `workers` processes of one seed each at a time
    need, have = estimate_memory(trainer, hyper, 1)
    need *= min(cfg.workers, cfg.seeds)
  else:
    need, have = estimate_memory(trainer, hyper, seeds_here(cfg))
  if need > have:
    raise UsageError(f"seeds={cfg.seeds}, workers={cfg.workers}, "
                     f"train.buffer_size={tc.buffer_size}: estimated memory "
                     f"{need / 1e9:.1f} GB exceeds the {have / 1e9:.1f} GB available "
                     f"(fewer seeds or workers, or a smaller buffer)")
  return env, trainer, hyper, blocks


def seeds_here(cfg) -> int:
  """How many seeds this process trains: all of them, or one with `only_seed`."""
  return cfg.seeds if cfg.only_seed is None else 1


def seed_keys(cfg):
  """The PRNG keys of the seeds this process trains (run_folder.run_keys)."""
  return run_folder.run_keys({"seed": cfg.seed, "seeds": cfg.seeds, "only_seed": cfg.only_seed})


NOT_COMPARED = ("out", "compile", "tune_malloc", "keep_every")  # a run may resume elsewhere,
# compiled, allocated or checkpointed otherwise: none of these changes the maths
EXTENDABLE = ("steps",)  # resume=true may change the budget: it sets how many blocks run,
# not what any block computes (for a student algorithm, only while its phases stay as many:
# _check_extension)


def _config_dict(cfg, for_comparing: bool = False) -> dict:
  """The config as written to config.yaml (without `resume`; without NOT_COMPARED and
  EXTENDABLE for comparing)."""
  from omegaconf import OmegaConf
  c = OmegaConf.to_container(cfg)
  c.pop("resume", None)
  if for_comparing:
    for k in NOT_COMPARED + EXTENDABLE:
      c.pop(k, None)
  return c


def _config_text(cfg) -> str:
  from omegaconf import OmegaConf
  return OmegaConf.to_yaml(_config_dict(cfg))


def _same_config(path: str, cfg) -> bool:
  """Whether cfg may resume the run whose config.yaml is at path: the same config but for
  NOT_COMPARED and EXTENDABLE, the old config read as run_folder.as_current gives it."""
  from omegaconf import OmegaConf
  old = as_current(OmegaConf.to_container(OmegaConf.load(path)))
  for k in NOT_COMPARED + EXTENDABLE:
    old.pop(k, None)
  return old == _config_dict(cfg, for_comparing=True)


def _check_extension(cfg, tc, old_steps: int) -> None:
  """A run with a student (hirl, hirl_norelabel, hirl_noex) may change `steps` on resume only
  where the number of its phases stays the same: that number, and with it each merge's beta
  and where the last phase ends, follows from the budget (TrainConfig.n_phases), so more phases
  would change what the finished blocks ought to have computed."""
  import dataclasses
  was = dataclasses.replace(tc, total_steps=-(-old_steps // cfg.eval_every) * cfg.eval_every)
  if was.n_phases == tc.n_phases:
    return
  a, n, e = tc.algo, was.n_phases, cfg.eval_every
  low, top = a.t_init + n * a.t_student, (a.t_init + (n + 1) * a.t_student - 1) // e * e
  raise UsageError(
      f"resume=true: steps={cfg.steps}: algo={cfg.algo} would run {tc.n_phases} student "
      f"phases, not the {was.n_phases} that steps={old_steps} planned (train.t_init="
      f"{a.t_init}, train.t_student={a.t_student}), and each merge's beta follows that "
      f"count; allowed: steps from {low} to {top}, which keep {n} phases, or a fresh run "
      f"with the new steps")


def prepare_out(cfg, tc=None):
  """(the results folder, its lock), checked before anything is compiled (UsageError if
  unusable or in use by another run); tc, the run's TrainConfig, decides whether resume=true
  may change `steps` (_check_extension). The run holds the lock (run_folder.lock) until it
  ends: close it to release."""
  out = cfg.out or os.path.join("runs", f"{cfg.env}-{cfg.algo}")
  if cfg.resume and not os.path.exists(os.path.join(out, CONFIG)):
    raise UsageError(f"resume=true: out={out} holds no run (no config.yaml)")
  try:
    os.makedirs(out, exist_ok=True)
    probe = os.path.join(out, ".write_test")
    with open(probe, "w") as f:
      f.write("")
    os.remove(probe)
    held = run_folder.lock(out)
  except OSError as e:
    raise UsageError(f"out={out} cannot be written: {e.strerror}") from None
  except FolderInUse as e:
    raise UsageError(str(e)) from None
  try:
    _check_out(cfg, tc, out)
  except BaseException:
    held.close()
    raise
  return out, held


def _check_out(cfg, tc, out) -> None:
  """prepare_out's checks of the folder, under its lock."""
  cfg_path = os.path.join(out, CONFIG)
  ckpt = os.path.join(out, CHECKPOINTS)
  if cfg.resume:
    if not _same_config(cfg_path, cfg):
      from omegaconf import OmegaConf
      was = as_current(OmegaConf.to_container(OmegaConf.load(cfg_path)))
      if was.get("env_defaults") != cfg.env_defaults and _same_config(
          cfg_path, OmegaConf.merge(cfg, {"env_defaults": was.get("env_defaults")})):
        v = was.get("env_defaults")
        raise UsageError(f"resume=true: out={out} was made with env_defaults={v} (allowed: "
                         f"{', '.join(ENV_DEFAULTS_ALLOWED)}); pass env_defaults={v} to "
                         f"resume it on the physics it ran on")
      raise UsageError(f"resume=true: out={out} was made with a different config; "
                         f"resume with the same overrides, or pick another out")
    from omegaconf import OmegaConf
    old_steps = OmegaConf.load(cfg_path).steps
    if tc is not None and old_steps != cfg.steps:
      _check_extension(cfg, tc, old_steps)
    if cfg.workers == 1:  # workers: each seed's process checks its own
      done = latest_checkpoint(ckpt)
      if done is None:
        raise UsageError(f"resume=true: {ckpt} holds no complete checkpoint")
      if done * cfg.eval_every > cfg.steps:
        raise UsageError(f"resume=true: steps={cfg.steps} is below the {done * cfg.eval_every} "
                         f"env steps per seed that {ckpt} holds; pass steps >= that")
    if old_steps != cfg.steps:  # a new budget: config.yaml says what ran
      run_folder.write_text(cfg_path, _config_text(cfg))
    return
  if (os.path.exists(os.path.join(out, METRICS)) or os.path.exists(ckpt)
      or os.path.exists(seed_dir(out, 0))):
    raise UsageError(f"out={out} already holds a run; pass resume=true to continue it, "
                     f"or pick another out")


PLOT_EVERY_S = 60.0  # during a run, plots are redrawn at most this often (a redraw: ~2 s)


class _Plots:
  """When to redraw the plots: at the run's end or stop, and otherwise when they are
  PLOT_EVERY_S old (or the run is). metrics.csv and summary.json are written at every
  evaluation, and compare.py draws the same plots from metrics.csv at any time."""

  def __init__(self):
    self.last = time.perf_counter()

  def due(self, final: bool) -> bool:
    if final or time.perf_counter() - self.last >= PLOT_EVERY_S:
      self.last = time.perf_counter()
      return True
    return False


def _write_results(cfg, out, rows, names, seeds, plots=True) -> dict:
  """metrics.csv, summary.json (over the first `seeds` seeds) and, with `plots`, both plots."""
  from experiments import results
  run_folder.write_csv(os.path.join(out, METRICS), rows)
  done = [r for r in rows if r["seed"] < seeds]  # brax's seeds run one after another
  summary = results.summarize(done, names, seeds)
  run_folder.write_json(os.path.join(out, SUMMARY), summary)
  if plots:
    results.plot_learning_curves([(cfg.algo, done)], os.path.join(out, LEARNING_CURVES))
    results.plot_best_final([(cfg.algo, summary)], os.path.join(out, BEST_FINAL))
  return summary


def _print_summary(out, summary, names, kept="checkpoints/") -> None:
  for g in names:
    st = summary["stats"]["final_success"][g]
    print(f"{g}: final success {summary['final_success'][g]} (mean {st['mean']:.2f}, 95% CI "
          f"{st['ci95'][0]:.2f}-{st['ci95'][1]:.2f}), best {summary['best_success'][g]}")
  print(f"results in {os.path.abspath(out)}/ (config.yaml, metrics.csv, summary.json, "
        f"learning_curves.png, best_final.png, {kept})")


def main_brax(cfg, blocks, out, t_start) -> int:
  """algo=brax_sac / brax_ppo: experiments/brax_baselines.py."""
  use_compilation_cache()
  from experiments import brax_baselines
  import envs
  from experiments import results

  run_folder.write_text(os.path.join(out, CONFIG), _config_text(cfg))
  record_machine(out, 0)
  names = list(envs.TASKS[cfg.env].eval_goal_names)
  tb = results.TensorBoardLog(out, cfg.seeds) if "tensorboard" in loggers(cfg) else None
  written, plots = [0], _Plots()

  def on_rows(rows, seeds_done):
    run_folder.write_csv(os.path.join(out, METRICS), rows)
    if tb is not None:
      tb.write(rows[written[0]:])
    written[0] = len(rows)
    if seeds_done:
      _write_results(cfg, out, rows, names, seeds_done, plots.due(final=False))
    last = rows[-len(names):]
    print(f"{cfg.env}/{cfg.algo} seed {last[0]['seed']} step {last[0]['step']}: "
          + ", ".join(f"{r['goal']}={r['success']:.2f}" for r in last), flush=True)

  rows = brax_baselines.run(cfg, blocks, out, t_start, on_rows)
  if tb is not None:
    tb.close()
  _print_summary(out, _write_results(cfg, out, rows, names, cfg.seeds), names)
  return 0


# A seed's process under workers > 1: this runner (the tests run it on their double)
SEED_PROCESS = [sys.executable, os.path.abspath(__file__)]
SINGLE_THREAD = "--xla_cpu_multi_thread_eigen=false"  # XLA_FLAGS of each seed's process
POLL_S = 2.0  # how often the workers' parent looks for finished seeds


def _seed_argv(argv: list[str], out: str, s: int, resume: bool) -> list[str]:
  own = ("out", "workers", "only_seed", "resume")
  return ([a for a in argv if a.split("=", 1)[0] not in own]
          + ["workers=1", f"only_seed={s}", f"out={seed_dir(out, s)}"]
          + (["resume=true"] if resume else []))


def _merge_seeds(cfg, out, names, done) -> dict | None:
  """metrics.csv, summary.json and the plots of `out` from the finished seeds 0..k-1 (the
  longest run of finished seeds from 0, so that seed numbers stay those of the whole run);
  the summary, or None before seed 0 has finished."""
  from experiments import results
  k = 0
  while k in done:
    k += 1
  if k == 0:
    return None
  rows = []
  for s in range(k):
    for r in run_folder.read_rows(os.path.join(seed_dir(out, s), METRICS)):
      rows.append({**r, "seed": s})
  return _write_results(cfg, out, rows, names, k)


def main_workers(cfg, argv, out, blocks, names) -> int:
  """workers > 1: each seed as its own `only_seed` run in out/seed-<i>/, `workers` at a time,
  each process pinned to one CPU core with XLA's single-threaded Eigen (XLA:CPU's threads
  share two cores no better than one process uses one; two processes use both). The finished
  seeds are merged into out's metrics.csv, summary.json and plots as they finish. With
  resume=true, finished seeds are kept, stopped ones resume from their own checkpoints."""
  import signal
  import subprocess

  if not cfg.resume:
    run_folder.write_text(os.path.join(out, CONFIG), _config_text(cfg))

  def finished(s):
    return latest_checkpoint(os.path.join(seed_dir(out, s), CHECKPOINTS)) == blocks

  done = {s for s in range(cfg.seeds) if cfg.resume and finished(s)}
  todo = [s for s in range(cfg.seeds) if s not in done]
  _merge_seeds(cfg, out, names, done)
  env = dict(os.environ)
  env["XLA_FLAGS"] = " ".join(f for f in (env.get("XLA_FLAGS", ""), SINGLE_THREAD) if f)
  free = sorted(os.sched_getaffinity(0))[:cfg.workers]
  running, failed, t0 = {}, None, time.perf_counter()
  # `kill` of this process stops its seed processes too (through the `finally` below)
  on_term = signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
  if done:
    print(f"resuming {out}: seeds {sorted(done)} finished, {len(todo)} to run")
  try:
    while running or (todo and failed is None):
      while todo and free and failed is None:
        s, core = todo.pop(0), free.pop(0)
        d = seed_dir(out, s)
        os.makedirs(d, exist_ok=True)
        resume = cfg.resume and os.path.exists(os.path.join(d, CONFIG))
        log = open(os.path.join(d, "run.log"), "a")
        # a process starts with the affinity of the thread that starts it (no preexec_fn,
        # which is unsafe in a process with JAX's threads)
        mine = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {core})
        try:
          p = subprocess.Popen(SEED_PROCESS + _seed_argv(argv, out, s, resume), env=env,
                               stdout=log, stderr=subprocess.STDOUT)
        finally:
          os.sched_setaffinity(0, mine)
        running[p] = (s, core, log)
        print(f"{cfg.env}/{cfg.algo} seed {s}: {'resumed' if resume else 'started'} on core "
              f"{core} (log: {log.name})", flush=True)
      time.sleep(POLL_S)
      for p in [p for p in running if p.poll() is not None]:
        s, core, log = running.pop(p)
        log.close()
        free.append(core)
        if p.returncode != 0:
          failed = failed or (s, p.returncode, log.name)
          continue
        done.add(s)
        _merge_seeds(cfg, out, names, done)
        print(f"{cfg.env}/{cfg.algo} seed {s}: done ({len(done)}/{cfg.seeds} seeds, "
              f"{(time.perf_counter() - t0) / 60:.1f} min)", flush=True)
  finally:
    for p in running:  # stopped (Ctrl-C, kill, an error here): no seed process outlives it
      p.terminate()
      p.wait()
    signal.signal(signal.SIGTERM, on_term)
  if failed:
    s, rc, log = failed
    with open(log) as f:
      tail = f.read()[-1500:]
    print(f"run.py: seed {s} stopped with exit code {rc} (its log: {log}); the seeds that "
          f"finished are in {out}; resume=true runs the rest. The log ends:\n{tail}",
          file=sys.stderr)
    return rc if rc > 0 else 1  # killed by a signal: rc < 0
  summary = _merge_seeds(cfg, out, names, done)
  _print_summary(out, summary, names, kept="seed-*/ with each seed's checkpoints and run.log")
  return 0


_PROGRAMS: dict = {}  # (env, env overrides, TrainConfig, compile) -> (trainer, init, block)


def _programs(cfg, trainer):
  """`trainer` with its jitted, seed-vmapped `init` and `block`, one set per trainer config in
  this process: a second run of a config in the same process (tests, a notebook's sweep) reuses
  the traced programs instead of tracing them again (~10 s for a tiny point-maze block)."""
  import jax
  from omegaconf import OmegaConf
  key = (cfg.env, cfg.env_defaults, repr(OmegaConf.to_container(cfg.env_overrides)), trainer.cfg,
         cfg.compile)
  if key not in _PROGRAMS:
    options = COMPILE[cfg.compile]
    _PROGRAMS[key] = (trainer,
                      jax.jit(vmap_seeds(trainer.init), compiler_options=options),
                      jax.jit(vmap_seeds(trainer.block), donate_argnums=0,
                              compiler_options=options))
  return _PROGRAMS[key]


def apply_tune_malloc(cfg) -> None:
  """`tune_malloc=true` (the default): `hirl_jax.runtime.tune_malloc()` for this process, set
  before JAX allocates (the same floats; benchmarks/malloc_tuning.py measures the speed)."""
  if not isinstance(cfg.tune_malloc, bool):
    raise UsageError(f"tune_malloc={cfg.tune_malloc!r}: must be true or false")
  if cfg.tune_malloc:
    from hirl_jax.runtime import tune_malloc
    tune_malloc()


def main(argv: list[str]) -> int:
  """The command line: exit 0 done, 2 bad input (or a folder in use, or no checkpoint that
  verifies), 3 non-finite numbers, 4 a write that failed (a full disk)."""
  t_start = time.perf_counter()  # the `seconds` column counts from here: compile included
  cpu_before = cpu_times()  # and the first block's `steal` share
  if {"-h", "--help"} & set(argv):
    print(usage())
    return 0
  try:
    cfg = compose(argv)
    apply_tune_malloc(cfg)
    if cfg.algo.startswith("brax_"):
      blocks = build_brax(cfg, argv)
      out, held = prepare_out(cfg)
    else:
      env, trainer, hyper, blocks = build(cfg)
      out, held = prepare_out(cfg, trainer.cfg)
  except UsageError as e:
    print(f"run.py: {e}", file=sys.stderr)
    return 2
  try:
    if cfg.algo.startswith("brax_"):
      return main_brax(cfg, blocks, out, t_start)
    if cfg.workers > 1:
      return main_workers(cfg, argv, out, blocks, list(env.eval_goal_names))
    return main_one(cfg, env, trainer, hyper, blocks, out, t_start, cpu_before,
                    cost_hints(cfg, argv))
  except DamagedCheckpoint as e:
    print(f"run.py: {e}", file=sys.stderr)
    return 2
  except (WriteFailed, OSError) as e:
    last = latest_checkpoint(os.path.join(out, CHECKPOINTS))
    at = f"step {last * cfg.eval_every}" if last else "none"
    print(f"run.py: {e}; stopped. Everything written before is intact; the last complete "
          f"checkpoint is {at} in {os.path.join(out, CHECKPOINTS)}: make room (or move the "
          f"folder to a disk with room) and resume=true", file=sys.stderr)
    return 4
  finally:
    held.close()


# What cuts a CPU run's wall-clock, measured (estimate_line names those the run does not use)
FAST_HINT = ("schedule=fast: 2.7x the paper schedule's env steps/s (HIRO, Ant Maze, 1 seed, "
             "benchmarks/train_throughput.py) and fewer steps to success (docs/schedules.md)")
WORKERS_HINT = ("workers={n}: a process per core, 1.4x the env steps/s of 2 seeds vmapped on 2 "
                "cores (Ant Maze, schedule=fast, benchmarks/seed_processes.py)")


def cost_hints(cfg, argv: list[str]) -> list[str]:
  """The options of FAST_HINT and WORKERS_HINT that this run does not use."""
  hints = [] if "schedule=fast" in argv else [FAST_HINT]
  cores = len(os.sched_getaffinity(0))
  if seeds_here(cfg) > 1 and cfg.workers == 1 and cores > 1:
    hints.append(WORKERS_HINT.format(n=min(cores, seeds_here(cfg))))
  return hints


def estimate_line(elapsed_s: float, block_s: float, blocks_left: int, blocks: int,
                  hints: list[str]) -> str:
  """The whole run's estimated wall-clock: the time so far (compiling included) plus the blocks
  left at the time the last one took, with the options that would cut it."""
  total = elapsed_s + blocks_left * block_s
  hours = f"{total / 3600:.1f} h" if total >= 3600 else f"{total / 60:.1f} min"
  line = (f"run.py: estimated wall-clock for the whole run: {hours} ({elapsed_s / 60:.1f} min so "
          f"far, {blocks_left} of {blocks} blocks left at {block_s:.0f} s each)")
  return line + "".join(f"; to cut it, {h}" if i == 0 else f"; {h}"
                        for i, h in enumerate(hints))


def main_one(cfg, env, trainer, hyper, blocks, out, t_start, cpu_before, hints=()) -> int:
  """workers=1: this process trains its seeds, vmapped, block by block."""
  use_compilation_cache()
  import jax
  import numpy as np
  from tqdm import tqdm

  from experiments import results

  seeds = seeds_here(cfg)
  keys = seed_keys(cfg)
  trainer, init, block = _programs(cfg, trainer)
  checkpoints = Checkpoints(out, keep=cfg.keep_checkpoints, keep_every=cfg.keep_every)
  names = list(env.eval_goal_names)
  rows, start, seconds_before = [], 0, 0.0
  if cfg.resume:
    state, start = checkpoints.restore_newest(jax.eval_shape(init, keys, hyper))
    done_steps = start * cfg.eval_every
    rows = run_folder.rows_to_resume(out, done_steps)
    # a resumed run's clock goes on from where the kept rows left it (rows written before the
    # column existed get an empty one)
    for r in rows:
      r.setdefault("seconds", None)
    seconds_before = max((r["seconds"] or 0.0 for r in rows), default=0.0)
    print(f"resuming {out} from its checkpoint at {done_steps} env steps per seed")
  else:
    run_folder.write_text(os.path.join(out, CONFIG), _config_text(cfg))
    state = init(keys, hyper)
  record_machine(out, start * cfg.eval_every)
  # Committed to one device like a restored state, so that a run and its resumption lower to
  # the same program: a resumed run loads it from the compilation cache instead of recompiling.
  state = jax.device_put(state, jax.devices()[0])
  tb = results.TensorBoardLog(out, seeds) if "tensorboard" in loggers(cfg) else None
  cores = len(os.sched_getaffinity(0))
  if seeds > 1 and cores > 1 and jax.default_backend() == "cpu":
    print(f"run.py: {seeds} seeds vmapped on a CPU; workers={min(cores, seeds)} runs them "
          f"faster, a process per core (docs/guide.md)", flush=True)
  bar = tqdm(total=blocks * cfg.eval_every, initial=start * cfg.eval_every, unit="step",
             desc=f"{cfg.env}/{cfg.algo}", dynamic_ncols=True)
  t_loop, steps_start = time.perf_counter(), start * cfg.eval_every
  plots = _Plots()
  on_cpu = jax.default_backend() == "cpu"
  try:
    for b in range(start, blocks):
      t_block = time.perf_counter()
      state, m = block(state, np.int32(b))
      m = jax.device_get(m)
      step = int(m["steps"][0])
      seconds = seconds_before + time.perf_counter() - t_start
      cpu_now = cpu_times()
      steal, cpu_before = steal_share(cpu_before, cpu_now), cpu_now
      rows += _block_rows(m, step, seconds, steal, seeds, names)
      faulty = [s for s in range(seeds)
                if m["nonfinite_losses"][s] > 0 or m["nonfinite_params"][s] > 0]
      _write_results(cfg, out, rows, names, seeds,
                     plots.due(final=b + 1 == blocks or bool(faulty)))
      if tb is not None:
        tb.write(rows[-seeds * len(names):])
      if faulty:  # stop at this chunk boundary; this block's state is not checkpointed
        _report_nonfinite(cfg, m, faulty, step, checkpoints.path)
        return 3
      if (b + 1) % cfg.checkpoint_every == 0 or b + 1 == blocks:
        checkpoints.save(b + 1, state)
      if b == start + 1 and b + 1 < blocks:  # the first block timed without compiling
        now = time.perf_counter()
        tqdm.write(estimate_line(now - t_start + seconds_before, now - t_block, blocks - b - 1,
                                 blocks, list(hints) if on_cpu else []))
      bar.update(cfg.eval_every)
      rate = (step - steps_start) * seeds / (time.perf_counter() - t_loop)
      bar.set_postfix({"env steps/s": f"{rate:.0f}", **{
          g: f"{np.mean(m['success'][:, gi]):.2f}" for gi, g in enumerate(names)}})
  finally:
    bar.close()
    checkpoints.close()
    if tb is not None:
      tb.close()
  _print_summary(out, results.summarize(rows, names, seeds), names)
  return 0


def _block_rows(m, step, seconds, steal, seeds, names) -> list[dict]:
  """metrics.csv's rows of one block's metrics `m`: one per (seed, eval goal)."""
  losses = {k: m[k] for k in m if k.endswith(("_critic", "_actor", "_subgoals"))
            or k in ("physics_resets", "nonfinite_losses", "nonfinite_params")}
  return [{"step": step, "seconds": round(seconds, 2),
           "steal": None if steal is None else round(steal, 4), "seed": s, "goal": g,
           "success": float(m["success"][s, gi]),
           "any_success": float(m["any_success"][s, gi]),
           "return": float(m["return"][s, gi]),
           "final_distance": float(m["final_distance"][s, gi]),
           **{k: float(v[s]) for k, v in losses.items()}}
          for s in range(seeds) for gi, g in enumerate(names)]


def _report_nonfinite(cfg, m, faulty, step, ckpt_dir) -> None:
  s = faulty[0]
  last = latest_checkpoint(ckpt_dir)
  print(f"run.py: seed {s}: non-finite {'loss' if m['nonfinite_losses'][s] else 'params'} "
        f"in the block ending at step {step} (seeds affected: {faulty}); stopped. The last "
        f"good checkpoint is {'step ' + str(last * cfg.eval_every) if last else 'none'} "
        f"in {ckpt_dir}", file=sys.stderr)


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
