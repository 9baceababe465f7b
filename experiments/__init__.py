"""The runner (`python experiments/run.py` or `python -m experiments.run`) and the tools that read
its run folders."""
