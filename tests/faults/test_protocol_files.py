"""Faults: protocol files. A bad one is refused by `evaluate` in one line naming the file and
the key as written (`[fixed].KEY`, `[grid].KEY`), with the bound broken or what to do, before a
results folder is created."""

import pathlib
import re

import pytest

from debris_suite.evaluation import protocol

HEAD = 'name = "p"\ntask = "static_capture"\n'
TUMBLING = 'name = "p"\ntask = "tumbling_capture"\n'


def _write(tmp_path, text):
  path = tmp_path / 'p.toml'
  path.write_text(text)
  return path


@pytest.mark.parametrize('text, message', [
    # An unquoted dotted key is a TOML table: the hint says how to quote it.
    (HEAD + '[fixed]\nnet.side_length_m = 14.0\n',
     r'\[fixed\]\.net is a table .*Quote a dotted parameter: "net.side_length_m" = 14.0'),
    (HEAD + '[grid]\npid.kp = [1.0, 2.0]\n',
     r'\[grid\]\.pid is a table .*Quote a dotted parameter: "pid.kp" = \[1.0, 2.0\]'),
    (HEAD + '[fixed]\nphysics.iterations = 50\n', r'"physics.iterations" = 50'),
    (HEAD + '[fixed]\nfsm.retreat_m = 3.0\n', r'"fsm.retreat_m" = 3.0'),
    # A missing mesh is blamed on its own key, not on the first key of [fixed].
    (HEAD + '[fixed]\ntime_limit_s = 1.0\n"debris.mesh_path" = "/no/such.obj"\n',
     r"\[fixed\]\.debris\.mesh_path = '/no/such.obj': debris\.mesh_path must name an existing"),
    (HEAD + '[fixed]\ntime_limit_s = 1.0\nstart_direction = [1e308, 1e308, 1e308]\n',
     r'\[fixed\]\.start_direction = .*length lies in'),
    (HEAD + '[grid]\nstart_direction = [[0, 0, 1], [1e308, 0, 0]]\n',
     r'\[grid\]\.start_direction = .*length lies in'),
    # Keys that are right alone but not together are named together.
    (TUMBLING + '[fixed]\npreset = "envisat_2013"\nspin_deg_s = 1.0\n',
     r'\[fixed\] preset, spin_deg_s together: preset sets spin_deg_s'),
    (HEAD + '[fixed]\ntime_limit_s = 1.0\nnodes = 1\n', r'\[fixed\]\.nodes = 1: net\.rows must'),
    (HEAD + '[grid]\nstart = [0, 500]\n', r'\[grid\]\.start = 500: start must be an integer'),
    (HEAD + '[grid]\nstart = { range = [0, 5], step = 2 }\n', r'\[grid\]\.start is a table'),
    (HEAD + 'grid = 3\n', r'\[grid\] must be a table'),
    (HEAD + 'seeds = 3\n', r'unknown key\(s\) seeds'),
])
def test_a_bad_protocol_is_one_line_naming_file_and_key(tmp_path, monkeypatch, fails, text,
                                                        message):
  monkeypatch.chdir(tmp_path)
  path = _write(tmp_path, text)
  with pytest.raises(protocol.ProtocolError, match=message):
    protocol.load(path)
  line = fails(['evaluate', path, '--out', tmp_path / 'out'])
  assert str(path) in line and re.search(message, line), line
  assert not (tmp_path / 'out').exists() and not (tmp_path / 'results').exists()


def test_a_quoted_dotted_key_is_a_parameter(tmp_path):
  path = _write(tmp_path, HEAD + '[fixed]\n"net.side_length_m" = 14.0\n'
                '[grid]\n"pid.kp" = [1.0, 2.0]\n')
  loaded = protocol.load(path)
  assert loaded.fixed['net.side_length_m'] == 14.0 and loaded.count() == 2


def test_ranges_and_linspaces_are_not_taken_for_dotted_keys(tmp_path):
  path = _write(tmp_path, HEAD + '[grid]\nstart = { range = [0, 4] }\n'
                'time_limit_s = { linspace = [1.0, 2.0, 2] }\n')
  assert protocol.load(path).count() == 8


def test_every_committed_task_protocol_still_loads():
  for path in sorted((pathlib.Path(__file__).resolve().parents[2] / 'tasks').glob('*.toml')):
    assert protocol.load(path).count() > 0, path
