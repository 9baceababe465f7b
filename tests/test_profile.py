"""benchmarks/iteration_profile.py: exclusive thunk times, op_names and the trainer's scopes."""

import importlib.util
import os
import re

import jax
import jax.numpy as jnp

from doubles import FreePointMaze
from hirl_jax import algos
from hirl_jax.train import make_train

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_spec = importlib.util.spec_from_file_location(
    "iteration_profile", os.path.join(ROOT, "benchmarks", "iteration_profile.py"))
prof = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(prof)


def _ev(op, ts, dur, tid=1, module="m"):
  return {"ph": "X", "ts": ts, "dur": dur, "pid": 7, "tid": tid,
          "args": {"hlo_op": op, "hlo_module": module}}


def test_exclusive_times_subtract_direct_children_per_thread():
  events = [
      _ev("while", 0, 100), _ev("body_a", 10, 30), _ev("inner", 20, 10), _ev("body_b", 50, 20),
      _ev("body_a", 200, 5),  # the same instruction again, after the loop: adds up
      _ev("other_thread", 15, 60, tid=2),  # overlaps the loop in time, but on another thread
      {"ph": "X", "ts": 0, "dur": 1000, "pid": 7, "tid": 1, "name": "PjitFunction"},  # no hlo_op
      _ev("elsewhere", 300, 9, module="n"),
  ]
  counts = {}
  t = prof.exclusive_times(events, counts)
  assert counts[("m", "body_a")] == 2 and counts[("m", "while")] == 1
  assert t == {("m", "while"): 100 - 30 - 20, ("m", "body_a"): 30 - 10 + 5, ("m", "inner"): 10,
               ("m", "body_b"): 20, ("m", "other_thread"): 60, ("n", "elsewhere"): 9}
  names = {"while": "jit(f)/while", "body_a": "jit(f)/while/body/lo/critic/dot_general",
           "inner": "jit(f)/while/body/lo/critic/tanh",
           "body_b": "jit(f)/while/body/hi/sample/correction/dot_general"}
  assert prof.parts(t, "m", names) == {"other": 50 + 60, "lo/critic": 25 + 10,
                                       "hi/sample/correction": 20}


def test_part_of_keeps_only_the_trainers_scopes():
  assert prof.part_of("jit(f)/while/body/closed_call/hi/while/body/sample/correction/dot") == \
      "hi/sample/correction"
  assert prof.part_of("jit(f)/while/body/physics/jit(step)/add") == "physics"
  assert prof.part_of("jit(f)/while/body/add") == "other"
  assert prof.part_of(None) == "other"


def test_op_names_of_a_compiled_module():
  def f(x):
    with jax.named_scope("critic"):
      return jnp.tanh(x @ x)

  module, names = prof.op_names(jax.jit(f).lower(jnp.ones((4, 4))).compile().as_text())
  assert module.startswith("jit_f")
  assert any(prof.part_of(v) == "critic" for v in names.values()), names


HLO = """HloModule jit_g, is_scheduled=true

%body.1 (p: (s32[])) -> (s32[]) {
  %p = (s32[]) parameter(0)
  %copy.3 = s32[] copy(%gte)
  ROOT %t = (s32[]) tuple(%copy.3)
}

%cond.1 (q: (s32[])) -> pred[] {
  %q = (s32[]) parameter(0)
  ROOT %lt = pred[] compare(%a, %b), direction=LT, metadata={op_name="jit(g)/while/cond/lt"}
}

ENTRY %main.2 (x: s32[]) -> s32[] {
  %copy.9 = s32[] copy(%x)
  ROOT %while.1 = (s32[]) while(%t0), condition=%cond.1, body=%body.1, metadata={op_name="jit(g)/physics/while"}
}
"""


def test_op_names_give_unnamed_instructions_their_callers_op_name():
  module, names = prof.op_names(HLO)
  assert module == "jit_g"
  assert names["copy.3"] == names["t"] == names["p"] == "jit(g)/physics/while"
  assert names["lt"] == "jit(g)/while/cond/lt"
  assert names["q"] == "jit(g)/physics/while"
  assert "copy.9" not in names  # the entry computation has no caller


def test_every_scope_the_profile_names_is_in_the_trainer():
  """HiRL's block (a HIRO high level with its correction, a student, phases, evaluation):
  lowered, not compiled; each of SCOPES must label some operation."""
  env = FreePointMaze(episode_length=100)
  cfg = algos.train_config("hirl", total_steps=800, eval_every=400, warmup_steps=80,
                        eval_episodes=2, batch_size=8, buffer_size=1_000, recent_window=500, hidden_lo=(8, 8),
                        hidden_hi=(8, 8), num_envs=2, t_init=200, t_student=200)
  tr = make_train(env, cfg)
  st = jax.eval_shape(tr.init, jax.random.PRNGKey(0))
  text = jax.jit(tr.block).lower(st, jnp.int32(0)).as_text(debug_info=True)
  names = re.findall(r'loc\("([^"]*)"', text)  # op names, relative to enclosing calls
  found = {c for n in names for c in n.split("/") if c in prof.SCOPES}
  assert found == set(prof.SCOPES), set(prof.SCOPES) - found
