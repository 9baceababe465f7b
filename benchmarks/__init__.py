"""Speed and memory benchmarks: each script prints its figures and a ratio against a peer
measured in the same run (`python benchmarks/NAME.py` or `python -m benchmarks.NAME`)."""
