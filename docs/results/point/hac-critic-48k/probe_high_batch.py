"""The probe of HAC's high-level batch (a record of how docs/results/point/README.md's
probe figures were made, not a maintained tool): trains a run's config block by block and, after
each 3,040-step block, prints the share of reward-0 and penalty rows, the critic's Q at the
batch's actions by row kind, the TD targets, and Q and log(-Q/H) at pi_h's subgoals.

    python docs/results/point/hac-critic-48k/probe_high_batch.py STEPS [key=value ...]
    # CFG=path/to/config.yaml (default: hac-huber-noinit-4seeds-48k's
    # critics; train.critic_loss=mse train.hac_q_init=-0.067 gives the reference's)
"""
import sys, os, json
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", ".."))
import jax, jax.numpy as jnp, numpy as np
from omegaconf import OmegaConf
from hirl_jax import runs
from hirl_jax.agent import td3_target

c = OmegaConf.to_container(OmegaConf.load(os.environ.get("CFG", os.path.join(HERE, "hac-huber-noinit-4seeds-48k", "config.yaml"))))
c["eval_every"] = 3040; c["steps"] = int(sys.argv[1]) if len(sys.argv) > 1 else 15200
c["seeds"] = 1
for kv in sys.argv[2:]:
  k, v = kv.split("="); d = c
  *path, last = k.split(".")
  for p in path: d = d[p]
  import yaml; d[last] = yaml.safe_load(v)
env, tr, hyper, blocks = runs.build_from_config(c)
init = jax.jit(tr.init); block = jax.jit(tr.block)
st = init(jax.random.PRNGKey(0), hyper)
H = tr.hi_nets.q_bound
@jax.jit
def stats(st, key):
  b = tr._hac_high_batch(st, key)
  q1, q2 = tr.hi_nets.q(st.hi.critic, b.obs, b.action)
  y = td3_target(tr.hi_nets, st.hi, b, key, st.hyper.hi)
  api = tr.hi_nets.act(st.hi.actor, b.obs)
  qpi = tr.hi_nets.q1(st.hi.critic, b.obs, api)
  return dict(r0=(b.reward == 0).mean(), pen=(b.reward < -1.5).mean(), term=(b.discount == 0).mean(),
              q_batch=q1.mean(), y=y.mean(), y_nonterm=jnp.where(b.discount > 0, y, 0).sum() / jnp.maximum((b.discount > 0).sum(), 1),
              q_pi=qpi.mean(), q_pi_max=qpi.max(), act_abs=jnp.abs(b.action).mean(), pi_abs=jnp.abs(api).mean(),
              f_pi=jnp.log(jnp.maximum(-qpi / H, 1e-30)).mean(),
              q_r0=jnp.where(b.reward == 0, q1, 0).sum() / jnp.maximum((b.reward == 0).sum(), 1),
              q_pen=jnp.where(b.reward < -1.5, q1, 0).sum() / jnp.maximum((b.reward < -1.5).sum(), 1),
              q_m1=jnp.where(b.reward == -1, q1, 0).sum() / jnp.maximum((b.reward == -1).sum(), 1),
              y_m1=jnp.where(b.reward == -1, y, 0).sum() / jnp.maximum((b.reward == -1).sum(), 1))
for i in range(blocks):
  st, m = block(st, jnp.asarray(i))
  s = jax.tree.map(lambda *x: float(np.mean(x)), *[stats(st, jax.random.PRNGKey(100 + j)) for j in range(5)])
  succ = np.asarray(m["success"]) if "success" in m else None
  print((i + 1) * c["eval_every"], {k: round(v, 3) for k, v in s.items()},
        "hi_actor", float(np.mean(m.get("hi_actor", np.nan))), "succ", None if succ is None else succ.tolist(), flush=True)
