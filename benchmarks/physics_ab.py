"""Env steps/s of a task's default MJX physics against variants of it, in alternating rounds.

    python benchmarks/physics_ab.py [--task antmaze] [--batches 4,60] [--steps 200] [--rounds 5]
        [--variant "solver='mjx';collision='mjx';iterations=3" ...]

Each case is `envs.make(task, **overrides)` stepped by random actions (`env_throughput.py`'s
rollout: `steps` control steps of `batch` envs in one lax.scan), compiled once; the rounds
alternate between the cases, so the machine's drift falls on all of them alike. Prints each
case's median env steps/s per batch and the median of the default's per-round rate over its. The
default variant is Maze's physics of `env_defaults=2` (MJX's own solver, 3 Newton steps, and MJX's
convex collision), the peer its `newton_exact` / `closed_form` default is measured against.
"""

from __future__ import annotations

import argparse
import ast
import time

import jax
import numpy as np


import envs  # noqa: E402
from benchmarks.common import compile_rollout


def parse_variant(text: str) -> dict:
  """`k=v;k2=v2` (Python literals) -> envs.make overrides."""
  out = {}
  for pair in (s.strip() for s in text.split(";") if s.strip()):
    if "=" not in pair:
      raise SystemExit(f"--variant {text!r}: {pair!r} is not key=value")
    k, v = pair.split("=", 1)
    try:
      out[k.strip()] = ast.literal_eval(v.strip())
    except (ValueError, SyntaxError):
      raise SystemExit(f"--variant {text!r}: {k.strip()}={v.strip()} is not a Python literal "
                       "(quote strings: solver='mjx')") from None
  return out


def main(argv=None) -> dict:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--task", default="antmaze")
  p.add_argument("--batches", default="4,60", help="envs stepped together: 4 is `fast`'s "
                 "training, 60 its evaluation (20 episodes x 3 goals)")
  p.add_argument("--steps", type=int, default=200)
  p.add_argument("--rounds", type=int, default=5)
  p.add_argument("--variant", action="append",
                 help="envs.make overrides, ';'-separated (default: Maze's env_defaults=2 solver)")
  a = p.parse_args(argv)
  variants = a.variant or ["solver='mjx';collision='mjx';iterations=3"]
  cases = {"(default)": {}, **{v: parse_variant(v) for v in variants}}
  batches = [int(b) for b in a.batches.split(",")]
  built = {}  # every case's env first, so that a bad variant is refused before anything compiles
  for name, overrides in cases.items():
    try:
      built[name] = envs.make(a.task, **overrides)
    except (TypeError, ValueError) as e:
      raise SystemExit(f"--variant {name!r}: {e}") from None
  results = {}
  for batch in batches:
    fns = {}
    for name, env in built.items():
      fns[name], compile_s = compile_rollout(env, batch, a.steps)
      print(f"batch {batch:>3} {name:<45} compiled in {compile_s:5.1f} s", flush=True)
    rates = {name: [] for name in cases}
    for r in range(a.rounds):
      for name, fn in fns.items():
        t0 = time.perf_counter()
        jax.block_until_ready(fn(jax.random.PRNGKey(r)))
        rates[name].append(batch * a.steps / (time.perf_counter() - t0))
    base = np.asarray(rates["(default)"])
    for name, v in rates.items():
      ratio = float(np.median(base / np.asarray(v)))
      results[(batch, name)] = (float(np.median(v)), ratio)
      print(f"batch {batch:>3} {name:<45} {np.median(v):8.0f} env steps/s   default / this "
            f"{ratio:5.2f}   rounds {np.round(v).astype(int).tolist()}", flush=True)
  return results


if __name__ == "__main__":
  main()
