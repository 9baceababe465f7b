"""The run folder: the one module that writes it and reads it back.

experiments/run.py writes a run through this module, block by block: config.yaml, metrics.csv,
summary.json, machine.json (one entry per start) and the orbax checkpoints. Readers
(`hirl_jax.load_policy`, experiments/render.py, endings.py, pool.py, ...) read it back through
it. What is guaranteed under each fault (docs/run-folders.md):

- one writer: a run holds an OS lock on OUT/.lock for its whole life (`lock`); a second run
  into the folder is refused, and the lock of a dead process is gone with it;
- every file is replaced whole (`write_atomically`): a reader, or a run stopped mid-write,
  never sees half a file, and a failed write (a full disk) leaves the previous file as it was;
- every checkpoint carries a digest of its leaves (`Checkpoints.save`), checked when it is read:
  a damaged checkpoint is named and the newest one that verifies is used instead.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import json
import os
import re
import sys
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hirl_jax.runtime import machine_info

# The run folder's layout
CONFIG = "config.yaml"  # the run's whole config, as composed
METRICS = "metrics.csv"  # one row per (evaluation step, seed, goal)
SUMMARY = "summary.json"  # results.summarize over the seeds
MACHINE = "machine.json"  # one entry per start of the run (record_machine)
CHECKPOINTS = "checkpoints"  # orbax, a step per finished block (brax: seed_i/ per seed)
LOCK = ".lock"  # held by the run writing the folder (lock)
LEARNING_CURVES, BEST_FINAL = "learning_curves.png", "best_final.png"


def seed_dir(out: str, s: int) -> str:
  """Seed s's own run folder under workers > 1 (an ordinary 1-seed run with only_seed=s)."""
  return os.path.join(out, f"seed-{s}")


def brax_seed_checkpoints(out: str, s: int) -> str:
  """Where brax's own checkpointer keeps seed s's checkpoints (algo=brax_sac, brax_ppo)."""
  return os.path.join(out, CHECKPOINTS, f"seed_{s}")


class WriteFailed(Exception):
  """A write into the run folder failed (a full disk, a lost mount): what, where and why."""


def write_atomically(path: str, write: Callable, binary: bool = False) -> None:
  """`write(file)` into a temporary file beside `path`, then renamed over it: `path` holds
  either its old content or the whole new one. WriteFailed on any OSError, `path` untouched."""
  tmp = path + ".tmp"
  try:
    with open(tmp, "wb" if binary else "w", **({} if binary else {"newline": ""})) as f:
      write(f)
      f.flush()
      os.fsync(f.fileno())
    os.replace(tmp, path)
  except OSError as e:
    try:
      os.remove(tmp)
    except OSError:
      pass
    raise WriteFailed(f"writing {path} failed: {e.strerror or e}") from e


def write_text(path: str, text: str) -> None:
  write_atomically(path, lambda f: f.write(text))


def write_json(path: str, obj) -> None:
  write_atomically(path, lambda f: json.dump(obj, f, indent=2))


def write_csv(path: str, rows: list[dict]) -> None:
  """rows as a csv with every column of any row, in first-seen order (absent cells empty)."""
  def write(f):
    w = csv.DictWriter(f, fieldnames=list(dict.fromkeys(k for r in rows for k in r)),
                       restval="")
    w.writeheader()
    w.writerows(rows)
  write_atomically(path, write)


def read_rows(path: str) -> list[dict]:
  """metrics.csv as dicts with numbers parsed (goal names stay strings, empty cells None)."""
  with open(path) as f:
    rows = list(csv.DictReader(f))
  for r in rows:
    for k, v in r.items():
      if k != "goal":
        r[k] = None if v == "" else int(v) if k in ("step", "seed") else float(v)
  return rows


def rows_to_resume(out: str, step: int) -> list[dict]:
  """OUT/metrics.csv's rows up to env step `step`, the checkpoint a resumed run goes on from.
  Rows past it (written after the checkpoint, which the run computes again) are dropped from
  the run but kept: the whole file is first copied to the first free metrics.csv.bak[N]."""
  path = os.path.join(out, METRICS)
  rows = read_rows(path) if os.path.exists(path) else []
  kept = [r for r in rows if r["step"] <= step]
  if len(kept) < len(rows):
    backup, n = path + ".bak", 1
    while os.path.exists(backup):
      backup, n = f"{path}.bak{n}", n + 1
    with open(path, "rb") as f:
      data = f.read()
    write_atomically(backup, lambda f: f.write(data), binary=True)
    print(f"{path}: {len(rows) - len(kept)} rows after step {step} are computed again; the "
          f"file as it was is kept in {backup}", file=sys.stderr)
  return kept


def record_machine(out: str, from_step: int) -> None:
  """Appends this process's machine (`this_machine`) and the env step per seed it starts from
  to OUT/machine.json, so that a run resumed elsewhere names every machine its minutes came
  from. An unreadable machine.json is left as it is, with a warning: it is a note beside the
  results, not one of them."""
  path = os.path.join(out, MACHINE)
  entries = []
  if os.path.exists(path):
    try:
      with open(path) as f:
        entries = json.load(f)
      if not isinstance(entries, list):
        raise ValueError(f"a {type(entries).__name__}, not a list")
    except (OSError, ValueError) as e:
      print(f"run.py: {path} is unreadable ({e}); left as it is, this start not recorded",
            file=sys.stderr)
      return
  write_json(path, entries + [{"from_step": from_step, **this_machine()}])


def this_machine() -> dict:
  """`hirl_jax.runtime.machine_info()` with JAX's backend and its first device's kind."""
  return {**machine_info(), "backend": jax.default_backend(),
          "device": jax.devices()[0].device_kind}


def machines(folder: str) -> list[dict]:
  """The machines a run folder's minutes came from: its machine.json (experiments/run.py
  appends one entry per start, record_machine, and pool.py gathers its runs'),
  or for a workers > 1 run its seeds' (seed-<i>/machine.json, each entry with its `seed`).
  [] for a run made before machine.json, or where it cannot be read."""
  def read(path):
    try:
      with open(path) as f:
        entries = json.load(f)
    except (OSError, ValueError):
      return []
    return entries if isinstance(entries, list) else []

  own = os.path.join(folder, MACHINE)
  if os.path.exists(own):
    return read(own)
  out, s = [], 0
  while os.path.isdir(seed_dir(folder, s)):
    out += [{**e, "seed": s} for e in read(os.path.join(seed_dir(folder, s), MACHINE))]
    s += 1
  return out


class FolderInUse(Exception):
  """Another live process holds the run folder's lock."""


def lock(out: str):
  """Takes OUT/.lock's exclusive OS lock (flock) for as long as the returned file stays open
  (close it to release; the OS releases it when the process dies, however it dies). The file
  names the holder's pid. FolderInUse, naming that process, if another one holds it."""
  f = open(os.path.join(out, LOCK), "a+")
  try:
    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
  except BlockingIOError:
    f.seek(0)
    holder = f.read().strip() or "unknown"
    f.close()
    raise FolderInUse(f"out={out} is in use by process {holder}, which is writing it; wait for "
                      f"it to end, or stop it, before resuming") from None
  f.seek(0)
  f.truncate()
  f.write(f"{os.getpid()}\n")
  f.flush()
  return f


def latest_checkpoint(path: str):
  """The newest complete checkpoint's index in `path` (None if none). Orbax writes each into a
  temporary folder and renames it when complete, so a save cut short is not listed."""
  found = checkpoint_indices(path)
  return found[-1] if found else None


def checkpoint_indices(path: str) -> list[int]:
  """The complete checkpoints' indices in `path`, oldest first."""
  if not os.path.isdir(path):
    return []
  return sorted(int(d) for d in os.listdir(path)
                if d.isdigit() and os.path.isdir(os.path.join(path, d)))


def to_checkpoint(state) -> dict:
  """The state's leaves by index, without the zero-size ones (orbax cannot store those; some
  mjx.Data fields are empty)."""
  return {str(i): x for i, x in enumerate(jax.tree.leaves(state)) if x.size}


def leaf_digests(leaves: dict) -> dict:
  """{leaf: sha256 of its dtype, shape and bytes} of `to_checkpoint`'s dict."""
  def digest(x):
    x = np.ascontiguousarray(jax.device_get(x))
    h = hashlib.sha256(f"{x.dtype.str}{x.shape}".encode())
    h.update(x.reshape(-1).view(np.uint8).data)
    return h.hexdigest()
  return {k: digest(v) for k, v in leaves.items()}


# The replay buffers' row fields by their names before they were renamed (obs was "s", ...). A
# checkpoint saved before that has no digest file (digests came later), and its leaves are in
# the order of the old names, which sort differently: it is restored under them (legacy_rows).
LEGACY_ROW_NAMES = {"obs": "s", "next_obs": "s2", "subgoal": "g", "next_subgoal": "g2",
                    "action": "a", "reward": "r", "discount": "d", "step_in_segment": "i",
                    "task_goal": "tg", "segment": "seg", "obs_goal": "o", "next_obs_goal": "o2"}


def renamed_rows(tree, names: dict):
  """`tree` with the keys of each replay-buffer row dict (a dict with a discount field, under
  either name) renamed by `names`."""
  def is_row(x):
    return isinstance(x, dict) and ("discount" in x or "d" in x)
  return jax.tree.map(lambda x: {names.get(k, k): v for k, v in x.items()} if is_row(x) else x,
                      tree, is_leaf=is_row)


class DamagedCheckpoint(ValueError):
  """No checkpoint of a run folder verifies (or the one asked for does not)."""


class Checkpoints:
  """A run folder's orbax checkpoints. Each save first writes `digest-<i>.json`, the digests of
  the state's leaves, then the checkpoint; `restore` checks a checkpoint against its digests
  (a checkpoint saved before digests existed is checked for being readable only, and read with
  the buffers' old row names, LEGACY_ROW_NAMES)."""

  def __init__(self, out: str, keep: int | None = None, keep_every: int | None = None):
    import orbax.checkpoint as ocp
    self.path = os.path.abspath(os.path.join(out, CHECKPOINTS))
    self.manager = ocp.CheckpointManager(
        self.path, options=ocp.CheckpointManagerOptions(max_to_keep=keep, keep_period=keep_every))

  def _digest_path(self, index: int) -> str:
    return os.path.join(self.path, f"digest-{index}.json")

  def save(self, index: int, state) -> None:
    """Checkpoint `index` of `state`, complete on return (WriteFailed if any write fails)."""
    import orbax.checkpoint as ocp
    leaves = to_checkpoint(state)
    os.makedirs(self.path, exist_ok=True)
    write_json(self._digest_path(index), {"leaves": leaf_digests(leaves)})
    try:
      self.manager.save(index, args=ocp.args.StandardSave(leaves))
      self.manager.wait_until_finished()
    except Exception as e:  # orbax and tensorstore raise their own types for a full disk
      raise WriteFailed(f"writing checkpoint {index} in {self.path} failed: {e}") from e
    kept = set(checkpoint_indices(self.path))
    for name in os.listdir(self.path):  # the digests of the checkpoints orbax deleted
      index = re.fullmatch(r"digest-(\d+)\.json", name)
      if index and int(index.group(1)) not in kept:
        os.remove(os.path.join(self.path, name))

  def restore_verified(self, index: int, abstract_state):
    """Checkpoint `index` restored into `abstract_state`'s structure; DamagedCheckpoint naming
    what is wrong if it cannot be read or does not match its digests."""
    import orbax.checkpoint as ocp
    digests = self._digests(index)
    legacy = digests is None  # saved before digests, and before the rows' names changed
    if legacy:
      abstract_state = renamed_rows(abstract_state, LEGACY_ROW_NAMES)
    flat, treedef = jax.tree.flatten(abstract_state)
    target = {str(i): x for i, x in enumerate(flat) if x.size}
    where = f"checkpoint {index} in {self.path}"
    try:
      saved = self.manager.restore(index, args=ocp.args.StandardRestore(target))
    except Exception as e:  # orbax and tensorstore raise their own types for unreadable files
      lines = str(e).strip().splitlines()
      raise DamagedCheckpoint(f"{where} cannot be read ({type(e).__name__}: "
                              f"{lines[0][:200] if lines else ''})") from None
    if not legacy:
      bad = [k for k, d in leaf_digests(saved).items() if digests.get(k) != d]
      if bad or set(digests) != set(saved):
        raise DamagedCheckpoint(f"{where} does not match its digests ({len(bad)} of "
                                f"{len(saved)} leaves differ)")
    state = jax.tree.unflatten(treedef, [saved[str(i)] if x.size else jnp.zeros(x.shape, x.dtype)
                                         for i, x in enumerate(flat)])
    if legacy:
      state = renamed_rows(state, {old: new for new, old in LEGACY_ROW_NAMES.items()})
    return state

  def _digests(self, index: int) -> dict | None:
    path = self._digest_path(index)
    if not os.path.exists(path):
      return None  # saved before checkpoints had digests
    try:
      with open(path) as f:
        return dict(json.load(f)["leaves"])
    except (OSError, ValueError, KeyError, TypeError):
      return {}  # a damaged digest file verifies nothing

  def restore_newest(self, abstract_state, upto: int | None = None):
    """(state, index) of the newest checkpoint (at most `upto`) that verifies; one warning line
    per damaged newer one; DamagedCheckpoint naming each if none verifies."""
    found = [i for i in checkpoint_indices(self.path) if upto is None or i <= upto]
    if not found:
      raise DamagedCheckpoint(f"{self.path} holds no complete checkpoint")
    errors = []
    for index in reversed(found):
      try:
        return self.restore_verified(index, abstract_state), index
      except DamagedCheckpoint as e:
        errors.append(str(e))
        print(f"warning: {e}; trying an older one", file=sys.stderr)
    raise DamagedCheckpoint(f"no checkpoint in {self.path} verifies: {'; '.join(errors)}")

  def close(self) -> None:
    self.manager.close()

  def __enter__(self):
    return self

  def __exit__(self, *exc):
    self.close()


# The version of the envs' defaults a run was made with (config.yaml's `env_defaults`; a
# config.yaml without the key is version 1). Each older version lists the envs.make overrides
# that rebuild, on today's envs, the physics its runs had.
ENV_DEFAULTS = 3
_MJX_SOLVER = {"solver": "mjx", "collision": "mjx", "iterations": 3}  # MJX's own contacts
LEGACY_ENV_OVERRIDES = {
    # Maze at 0.02 s with MJX's solver and collision
    1: {"antmaze": {"timestep": 0.02, "solref_timeconst": 0.02, **_MJX_SOLVER}},
    2: {"antmaze": _MJX_SOLVER},  # Maze at 0.01 s with MJX's solver and collision
}
ENV_DEFAULTS_ALLOWED = ("1 (Maze at 0.02 s with MJX's solver and collision)",
                        "2 (Maze at 0.01 s with MJX's solver and collision)",
                        f"{ENV_DEFAULTS} (today's: Maze at 0.01 s, contacts solved to convergence)")


def env_overrides_of(config: dict) -> dict:
  """The envs.make overrides a run's config stands for: its env_overrides on top of those that
  rebuild the defaults of its `env_defaults` version (1 where the key is absent)."""
  version = config.get("env_defaults", 1)
  if type(version) is not int or version not in (*LEGACY_ENV_OVERRIDES, ENV_DEFAULTS):
    raise ValueError(f"env_defaults={version!r}: allowed: {', '.join(ENV_DEFAULTS_ALLOWED)}")
  return {**LEGACY_ENV_OVERRIDES.get(version, {}).get(config["env"], {}),
          **dict(config.get("env_overrides") or {})}


def build_from_config(config: dict):
  """(env, Trainer, Hyper, n_blocks) from a run's config as a plain dict (config.yaml's keys:
  env, env_overrides, env_defaults, algo, steps, eval_every, eval_episodes, train, hyper).
  Values are taken as given (experiments/run.py checks them first); lists become tuples."""
  import envs
  from hirl_jax.learner import TD3Hyper
  from hirl_jax import algos
  from hirl_jax.train import Hyper, make_train

  train_kw = {k: tuple(v) if isinstance(v, list) else v for k, v in config["train"].items()}
  # a config.yaml from before HAC's critics had an initialisation offset had none
  train_kw.setdefault("hac_q_init", None)
  hyper_kw = dict(config["hyper"])
  env = envs.make(config["env"], **env_overrides_of(config))
  blocks = -(-config["steps"] // config["eval_every"])  # the budget rounded up to whole eval blocks
  tc = algos.train_config(config["algo"], total_steps=blocks * config["eval_every"],
                          eval_every=config["eval_every"], eval_episodes=config["eval_episodes"], **train_kw)
  trainer = make_train(env, tc)
  hyper = Hyper(lo=TD3Hyper(**hyper_kw.pop("lo")), hi=TD3Hyper(**hyper_kw.pop("hi")), **hyper_kw)
  return env, trainer, hyper, blocks


# Config keys added after runs were written ((section, key), section None for a top-level
# key): a config.yaml without one was made with this value, the behaviour before the key
# existed. experiments/run.py's resume=true, pool.py and read_config read such a run as if it held the
# key at that value.
ADDED_KEYS = {("train", "student_init"): "fresh", (None, "env_defaults"): 1}
# Config keys that older config.yaml files list and today's do not: relabel and multi_policy,
# which the algorithm's name now fixes (hirl_jax.algos: hiro_norelabel is Hiro(relabel=False)),
# always at the name's value; fused_critics, an alternative critic layout that was not faster
# (1.03x) and is gone, false in every committed run.
REMOVED_KEYS = (("train", "relabel"), ("train", "multi_policy"), ("train", "fused_critics"))


def as_current(config: dict) -> dict:
  """`config` (a run's config.yaml as a dict) with any ADDED_KEYS it lacks at their old value
  and without REMOVED_KEYS."""
  out = {k: dict(v) if isinstance(v, dict) else v for k, v in config.items()}
  for section, k in REMOVED_KEYS:
    if isinstance(out.get(section), dict):
      out[section].pop(k, None)
  for (section, k), v in ADDED_KEYS.items():
    if section is None:
      out.setdefault(k, v)
    elif isinstance(out.get(section), dict) and k not in out[section]:
      out[section][k] = v
  return out


def read_config(out: str) -> dict:
  """OUT/config.yaml as a plain dict in today's form (as_current; ValueError if `out` holds no
  run)."""
  from omegaconf import OmegaConf
  path = os.path.join(out, CONFIG)
  if not os.path.exists(path):
    raise ValueError(f"{out!r} holds no run (no config.yaml)")
  return as_current(OmegaConf.to_container(OmegaConf.load(path)))


def load_state(out: str, step: int | None = None):
  """(env, Trainer, TrainState with a leading seed axis, checkpoint index) of a run folder's
  checkpoint `step`, verified against its digests (None: the newest that verifies, with a
  warning for each damaged newer one). DamagedCheckpoint if it does not verify."""
  config = read_config(out)
  if str(config["algo"]).startswith("brax_"):
    raise ValueError(f"{out!r}: algo={config['algo']} is brax's; its checkpoints hold brax's "
                     f"parameters, not a TrainState (hirl_jax.load_policy loads its policy)")
  if config.get("workers", 1) > 1:
    raise ValueError(f"{out!r} is a workers={config['workers']} run: each seed's checkpoints are in "
                     f"its own run folder, {os.path.join(out, 'seed-<i>')} (load_state that; "
                     f"load_policy({out!r}, seed=i) does)")
  env, trainer, hyper, _ = build_from_config(config)
  with Checkpoints(out) as checkpoints:
    if not checkpoint_indices(checkpoints.path):
      raise ValueError(f"{out!r} holds no complete checkpoint")
    abstract = jax.eval_shape(jax.vmap(trainer.init, in_axes=(0, None)), run_keys(config), hyper)
    if step is None:
      state, step = checkpoints.restore_newest(abstract)
    else:
      state = checkpoints.restore_verified(step, abstract)
  return env, trainer, state, step


def run_keys(config: dict):
  """The PRNG keys of the seeds a run's config trains: PRNGKey(seed) split into `seeds` keys,
  or with `only_seed=i` the i-th of them alone, so that seed i has one stream however it runs."""
  keys = jax.random.split(jax.random.PRNGKey(config["seed"]), config["seeds"])
  i = config.get("only_seed")
  return keys if i is None else keys[i:i + 1]


def brax_checkpoints(folder: str, algo: str) -> list[int]:
  """The env steps of the complete checkpoints of brax's `algo` (brax_sac, brax_ppo) in
  `folder`: brax names each folder by its step and writes its network config last."""
  if not os.path.isdir(folder):
    return []
  config = f"{algo.removeprefix('brax_')}_network_config.json"
  return sorted(int(d) for d in os.listdir(folder)
                if d.isdigit() and os.path.exists(os.path.join(folder, d, config)))
