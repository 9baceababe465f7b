"""HiRL and HIRO as pure JAX functions (TD3 at both levels, relabeling, relearning).

Not built yet: see the open issues. The environments live in `envs`.
"""
