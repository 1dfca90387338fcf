"""python -m velkin_core.warmup: every part warmed, in one process or by a pool of --jobs processes that takes every
piece once, with a last pass that finds the cache complete."""

import subprocess
import sys

import pytest

from velkin_core import warmup


def test_the_jobs_take_every_piece_of_every_part_once():
    pieces = [piece for part in warmup.PARTS.values() for piece in part]
    assert len(warmup._BY_COST) == len(set(pieces)) == len(pieces) and set(warmup._BY_COST) == set(pieces)


def test_jobs_below_one_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        warmup.main(["--jobs", "0"])
    assert e.value.code == 2 and "--jobs: expected a number >= 1, got 0" in capsys.readouterr().err


def test_two_jobs_leave_a_cache_the_last_pass_finds_complete():
    done = subprocess.run([sys.executable, "-m", "velkin_core.warmup", "--jobs", "2"], capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.strip().splitlines()
    assert sorted(line.split("(")[1].split(")")[0] for line in lines[:-1]) == sorted(
        warmup._piece_name(piece) for piece in warmup._BY_COST)
    assert lines[-1].startswith("velkin_core: kernels compiled and cached in ")
    assert lines[-1].endswith("2 processes, then 0 compiled by the last pass")
