"""HiRL and HIRO as pure JAX functions (TD3 at both levels, relabeling, relearning).

`hirl_jax.train.make_train` builds the trainer; `hirl_jax.load_policy(OUT)` loads a trained
policy from a run folder (hirl_jax/policy.py, through hirl_jax/run_folder.py). The environments live in `envs`.
"""

from hirl_jax.policy import Policy, load_policy

__all__ = ["Policy", "load_policy"]
