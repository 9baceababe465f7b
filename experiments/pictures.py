"""Writes docs/<task>.png: a top view of each task (start green, eval goals red), for the README."""

import os
import sys

import imageio.v3 as iio

import envs  # noqa: E402
from envs.render import top_view  # noqa: E402


def main(out_dir: str = os.path.join(os.path.dirname(__file__), "..", "docs")) -> None:
  for name in envs.TASKS:
    path = os.path.join(out_dir, f"{name}.png")
    iio.imwrite(path, top_view(envs.make(name), size=480))
    print("wrote", os.path.normpath(path))


if __name__ == "__main__":
  main(*sys.argv[1:])
