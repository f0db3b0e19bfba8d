"""Fault injection on the results store (benchmarks/faults.py): every fault ends with 0 records
lost or duplicated and a clear message. Bounded: about 30 s in all."""

import importlib.util
import pathlib
import random

import pytest

_PATH = pathlib.Path(__file__).resolve().parents[2] / 'benchmarks' / 'faults.py'
_SPEC = importlib.util.spec_from_file_location('faults', _PATH)
faults = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(faults)


def _clean(row):
  assert row['lost'] == 0 and row['duplicated'] == 0, row


@pytest.mark.slow
def test_sigkill_at_20_random_moments(tmp_path):
  row = faults.sigkill(tmp_path, points=20, rng=random.Random(11))
  _clean(row)
  assert 'mid-run' in row['notes']


def test_two_writers_the_second_is_refused_naming_the_first(tmp_path):
  row = faults.two_writers(tmp_path, tries=1)
  _clean(row)
  assert 'refused at once in 1 of 1' in row['ended'] and 'being written by process' in row['ended']


def test_a_reader_while_a_run_appends(tmp_path):
  row = faults.reader_while_writing(tmp_path, episodes=120)
  _clean(row)
  assert row['tries'] > 0


def test_the_folder_deleted_mid_run(tmp_path):
  row = faults.folder_deleted(tmp_path)
  _clean(row)
  assert 'exit 2' in row['ended'] and 'deleted or replaced' in row['ended']


def test_the_disk_full(tmp_path):
  row = faults.disk_full(tmp_path)
  _clean(row)
  assert 'exit 2' in row['ended'] and 'cannot write' in row['ended']


def test_a_read_only_folder(tmp_path):
  try:
    row = faults.read_only(tmp_path)
  except RuntimeError as error:  # Root without setpriv: modes cannot be enforced.
    pytest.skip(str(error))
  _clean(row)
  assert 'exit 2' in row['ended'] and 'cannot write results' in row['ended']
  assert 'read 40 of 40' in row['ended']


def test_garbage_and_truncation_in_the_database(tmp_path):
  row = faults.damaged_database(tmp_path, tries=30, rng=random.Random(5))
  _clean(row)
  assert '0 read back wrong, 0 crashed' in row['ended'] and 'damaged' in row['ended']


def test_garbage_and_truncation_in_an_exported_jsonl(tmp_path):
  row = faults.damaged_jsonl(tmp_path, tries=30, rng=random.Random(6))
  _clean(row)
  assert 'refused naming the line' in row['ended']
