"""Faults a long run meets, on the runner's tiny run (tests/tiny.py): a second process writing
the same folder, a checkpoint damaged after it was written, and a write that fails for lack of
space. Each ends with the uninterrupted run's metrics.csv (wall-clock columns aside) or a
refusal that loses nothing."""

import csv
import errno
import json
import os
import shutil
import subprocess
import sys
import time

import jax
import pytest

from doubles import free_point_maze
from experiments import run
from hirl_jax import load_policy, run_folder
from tiny import TINY, without_clock

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HIRO = TINY + ["algo=hiro"]


@pytest.fixture(scope="module", autouse=True)
def _on_the_double():
  with free_point_maze():
    yield


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
  """The uninterrupted tiny run: checkpoints 1 and 2, metrics at steps 800 and 1600."""
  out = tmp_path_factory.mktemp("faults") / "reference"
  assert run.main(HIRO + [f"out={out}"]) == 0
  return out


def _copy(reference, to):
  shutil.copytree(reference, to, ignore=shutil.ignore_patterns(".lock"))
  return to


def _blocks_once(path) -> bool:
  with open(path) as f:
    keys = [(r["step"], r["seed"], r["goal"]) for r in csv.DictReader(f)]
  return len(keys) == len(set(keys))


def test_a_second_run_into_a_live_runs_folder_is_refused(reference, tmp_path, capsys):
  """While a run.py process writes DIR, a fresh run and a resume into DIR both exit 2 naming
  that process, and touch nothing: the live run ends with every block exactly once, as the
  uninterrupted run has it."""
  out = tmp_path / "live"
  log = open(tmp_path / "live.log", "w")
  p = subprocess.Popen([sys.executable, os.path.join(ROOT, "tests", "doubles.py"), *HIRO,
                        f"out={out}"], env={**os.environ, "PYTHONPATH": ROOT},
                       stdout=log, stderr=subprocess.STDOUT)
  deadline = time.time() + 300
  while not (out / "config.yaml").exists() and p.poll() is None:  # written under the lock
    assert time.time() < deadline
    time.sleep(0.02)
  capsys.readouterr()
  assert run.main(HIRO + [f"out={out}"]) == 2
  fresh = capsys.readouterr().err
  assert run.main(HIRO + [f"out={out}", "resume=true"]) == 2
  resumed = capsys.readouterr().err
  assert p.poll() is None, "the run ended before the second one tried: nothing was live"
  for err in (fresh, resumed):
    assert f"is in use by process {p.pid}" in err and len(err.strip().splitlines()) == 1, err
  assert p.wait(timeout=300) == 0, (tmp_path / "live.log").read_text()[-2000:]
  assert _blocks_once(out / "metrics.csv")
  assert without_clock(out / "metrics.csv") == without_clock(reference / "metrics.csv")


def _damage_data(checkpoint_dir):
  """Overwrites 64 bytes in the middle of the checkpoint's largest file."""
  files = [os.path.join(d, f) for d, _, fs in os.walk(checkpoint_dir) for f in fs]
  path = max(files, key=os.path.getsize)
  data = bytearray(open(path, "rb").read())
  data[len(data) // 2:len(data) // 2 + 64] = bytes(b ^ 0xFF for b in data[len(data) // 2:][:64])
  with open(path, "wb") as f:
    f.write(data)


def test_a_damaged_checkpoint_is_detected_and_resume_falls_back(reference, tmp_path, capsys):
  """Checkpoint 2's bytes overwritten after it was written: resume warns in one line, goes on
  from checkpoint 1, keeps the file it had as metrics.csv.bak, and ends with the uninterrupted
  metrics.csv, each block once."""
  out = _copy(reference, tmp_path / "damaged")
  _damage_data(out / "checkpoints" / "2")
  capsys.readouterr()
  assert run.main(HIRO + [f"out={out}", "resume=true"]) == 0
  printed = capsys.readouterr()
  warnings = [ln for ln in printed.err.splitlines() if ln.startswith("warning: checkpoint 2")]
  assert len(warnings) == 1, printed.err
  assert "from its checkpoint at 800 env steps" in printed.out
  assert without_clock(out / "metrics.csv") == without_clock(reference / "metrics.csv")
  assert _blocks_once(out / "metrics.csv")
  assert (out / "metrics.csv.bak").read_text() == (reference / "metrics.csv").read_text()


def test_a_checkpoint_that_does_not_match_its_digests_is_not_used(reference, tmp_path, capsys):
  """Checkpoint 2 readable but not what was saved (its digest file says otherwise): resume
  falls back to checkpoint 1; load_policy warns and loads checkpoint 1, and refuses
  checkpoint 2 when asked for it."""
  out = _copy(reference, tmp_path / "digest")
  path = out / "checkpoints" / "digest-2.json"
  digests = json.loads(path.read_text())
  digests["leaves"]["0"] = "0" * 64
  path.write_text(json.dumps(digests))
  capsys.readouterr()
  policy = load_policy(str(out), seed=1)
  assert policy.checkpoint == 1
  assert "does not match its digests (1 of" in capsys.readouterr().err
  with pytest.raises(run_folder.DamagedCheckpoint, match="checkpoint 2 .* does not match"):
    load_policy(str(out), seed=1, step=2)
  assert load_policy(str(reference), seed=1).checkpoint == 2
  assert run.main(HIRO + [f"out={out}", "resume=true"]) == 0
  assert without_clock(out / "metrics.csv") == without_clock(reference / "metrics.csv")


def test_no_checkpoint_that_verifies_is_exit_2_naming_the_folder(reference, tmp_path, capsys):
  out = _copy(reference, tmp_path / "none")
  for i in (1, 2):
    _damage_data(out / "checkpoints" / str(i))
  before = (out / "metrics.csv").read_text()
  capsys.readouterr()
  assert run.main(HIRO + [f"out={out}", "resume=true"]) == 2
  last = capsys.readouterr().err.strip().splitlines()[-1]
  assert last.startswith(f"run.py: no checkpoint in {out / 'checkpoints'} verifies: ")
  assert "checkpoint 2" in last and "checkpoint 1" in last
  assert (out / "metrics.csv").read_text() == before  # nothing written is lost


class _FullDisk:
  """`open` for run_folder: the `fail_at`-th opening of a file named `name` for writing raises
  ENOSPC, as a full disk does."""

  def __init__(self, name: str, fail_at: int):
    self.name, self.fail_at, self.seen = name, fail_at, 0

  def __call__(self, path, mode="r", *args, **kwargs):
    if os.path.basename(str(path)) == self.name and "w" in mode:
      self.seen += 1
      if self.seen == self.fail_at:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    return open(path, mode, *args, **kwargs)


@pytest.mark.parametrize("name", ["metrics.csv.tmp", "digest-2.json.tmp"])
def test_a_full_disk_stops_the_run_with_exit_4_and_loses_nothing(reference, tmp_path, capsys,
                                                                monkeypatch, name):
  """The second block's metrics.csv, or its checkpoint, cannot be written: exit 4 and one line
  naming the file and the last complete checkpoint; metrics.csv still holds what was written
  before, whole. Moved elsewhere, the folder resumes to the uninterrupted result."""
  out = tmp_path / "full"
  monkeypatch.setattr(run_folder, "open", _FullDisk(name, 2 if name.startswith("m") else 1),
                      raising=False)
  capsys.readouterr()
  assert run.main(HIRO + [f"out={out}"]) == 4
  err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("run.py:")]
  assert len(err) == 1 and "No space left on device" in err[0], err
  assert name.removesuffix(".tmp") in err[0] and "checkpoint is step 800" in err[0], err
  monkeypatch.undo()
  steps = {r["step"] for r in csv.DictReader(open(out / "metrics.csv"))}
  assert steps == ({"800"} if name.startswith("m") else {"800", "1600"})
  assert not [f for f in os.listdir(out) if f.endswith(".tmp")]
  moved = tmp_path / "moved"
  shutil.move(out, moved)
  assert run.main(HIRO + [f"out={moved}", "resume=true"]) == 0
  assert without_clock(moved / "metrics.csv") == without_clock(reference / "metrics.csv")
  assert _blocks_once(moved / "metrics.csv")


def test_checkpoints_saved_before_digests_still_load_and_resume(reference, tmp_path, capsys):
  """A run folder from before checkpoints had digests: its checkpoints have no digest-i.json
  and hold the replay buffers' rows under their old names (run_folder.LEGACY_ROW_NAMES), so
  their leaves sort in another order. Such a checkpoint is read unchecked, with no warning, its
  rows renamed, and the folder resumes to the uninterrupted result."""
  import orbax.checkpoint as ocp

  out = _copy(reference, tmp_path / "old")
  _, _, state, _ = run_folder.load_state(str(reference), step=1)
  old = run_folder.renamed_rows(state, run_folder.LEGACY_ROW_NAMES)
  assert jax.tree.structure(old) != jax.tree.structure(state)
  shutil.rmtree(out / "checkpoints")
  with ocp.CheckpointManager(str(out / "checkpoints")) as m:  # as the runner saved then
    m.save(1, args=ocp.args.StandardSave(run_folder.to_checkpoint(old)))
    m.wait_until_finished()
  capsys.readouterr()
  policy = load_policy(str(out), seed=0)
  assert policy.checkpoint == 1
  assert run.main(HIRO + [f"out={out}", "resume=true"]) == 0
  assert "warning" not in capsys.readouterr().err
  assert without_clock(out / "metrics.csv") == without_clock(reference / "metrics.csv")
  assert sorted(os.listdir(out / "checkpoints")) == ["1", "2", "digest-2.json"]
