"""Bad input at the command line: one line naming the parameter or path, exit status 2, no
traceback, and no results folder or video file left behind. Nothing here simulates."""

import importlib.util
import pathlib
import subprocess
import sys

import pytest

from debris_suite import cli

ROOT = pathlib.Path(__file__).resolve().parents[1]
TUMBLING = 'name = "p"\ntask = "tumbling_capture"\n'
STATIC = 'name = "p"\ntask = "static_capture"\n'


def _run(argv, capsys):
  with pytest.raises(SystemExit) as exit:
    cli.main([str(a) for a in argv])
  err = capsys.readouterr().err
  assert exit.value.code == 2, err
  assert err.count('\n') == 1 and 'Traceback' not in err, err
  return err


def _protocol(tmp_path, text):
  path = tmp_path / 'p.toml'
  path.write_text(text)
  return path


@pytest.mark.parametrize('text, message', [
    (TUMBLING + '[fixed]\nalpha_deg = "30"\n', r"alpha_deg = '30': alpha_deg must be a finite"),
    (STATIC + 'seed = "a"\n', 'seed must be an integer'),
    (STATIC + '[grid]\ntime_limit_s = { linspace = ["a", "b", 3] }\n',
     r'\[grid\]\.time_limit_s: linspace must be'),
    (STATIC + '[fixed]\nnodes = 10000\n', r'nodes = 10000: net of 10000 x 10000 nodes'),
    (STATIC + '[fixed]\nphysics_timestep_s = 1e-300\n', 'physics.timestep_s must be'),
    (STATIC + '[fixed]\ntime_limit_s = 1e300\n', 'time_limit_s must be a number in'),
    (STATIC + '[grid]\nstart = { range = [0, 200] }\ntime_limit_s = { linspace = [1.0, 2.0, '
     '50000] }\nnodes = { range = [2, 502] }\n', 'expands to 5000000000 episodes'),
    ('name = "../escape"\ntask = "static_capture"\n', 'name must be a plain identifier'),
    ('name = "/tmp/abs"\ntask = "static_capture"\n', 'name must be a plain identifier'),
    (STATIC + '[grid]\nstart = [3, 3]\n', r'\[grid\]\.start: duplicate value 3'),
])
def test_bad_protocols(tmp_path, capsys, monkeypatch, text, message):
  monkeypatch.chdir(tmp_path)
  path = _protocol(tmp_path, text)
  err = _run(['evaluate', path], capsys)
  assert str(path) in err
  assert pytest.importorskip('re').search(message, err), err
  assert not (tmp_path / 'results').exists()  # No folder for a refused protocol.


def test_a_directory_and_a_non_utf8_file_as_protocols(tmp_path, capsys):
  assert 'is a directory, not a protocol file' in _run(['evaluate', tmp_path], capsys)
  path = tmp_path / 'latin1.toml'
  path.write_bytes('name = "caf\xe9"\n'.encode('latin-1'))
  assert 'not UTF-8 text' in _run(['evaluate', path], capsys)
  assert 'no such protocol file' in _run(['evaluate', tmp_path / 'missing.toml'], capsys)


@pytest.mark.parametrize('options, message', [
    (['--threads', '-1'], r'--threads must be an integer >= 0'),
    (['--nsim', '0'], r'--nsim must be an integer >= 1'),
    (['--nsim', '1000000000'], r'--nsim must be an integer in \[1, 4096\]'),
    (['--chunk', '0', '--backend', 'ray'], r'--chunk must be an integer >= 1'),
    (['--address', '127.0.0.1:6379'], '--address is for the ray backend; add --backend ray'),
    (['--backend', 'ray', '--address', '127.0.0.1:1'], 'Ray address 127.0.0.1:1 did not answer'),
    (['--backend', 'ray', '--address', 'nonsense'], '--address must be'),
])
def test_bad_evaluate_options_leave_no_folder(tmp_path, capsys, options, message):
  out = tmp_path / 'out'
  err = _run(['evaluate', ROOT / 'tasks' / 'smoke.toml', '--out', out, *options], capsys)
  assert pytest.importorskip('re').search(message, err), err
  assert 'streams' not in err and not out.exists()
  if 'ray' in options:
    ray = sys.modules.get('ray')
    assert ray is None or not ray.is_initialized()  # Refused before Ray started.


@pytest.mark.parametrize('options, message', [
    (['--width', '641', '--out', 'v.mp4'], 'width must be an even integer'),
    (['--height', '0', '--out', 'v.mp4'], 'height must be an even integer'),
    (['--fps', 'inf', '--out', 'v.mp4'], 'fps must be a number in [1, 240], got inf'),
    (['--fps', 'nan', '--out', 'v.mp4'], 'fps must be a number'),
    (['--out', 'video'], "--out must be a video file ending in .mp4, got 'video'"),
])
def test_bad_render_options_before_any_work(tmp_path, capsys, monkeypatch, options, message):
  monkeypatch.chdir(tmp_path)
  err = _run(['render', 'static_capture', '--time-limit', '1', *options], capsys)
  assert message in err
  assert list(tmp_path.iterdir()) == []  # No 0-byte video, no folder.


@pytest.mark.parametrize('argv, message', [
    (['run', 'static_capture', '--nodes', '10000'], 'net of 10000 x 10000 nodes'),
    (['run', 'static_capture', '--seed', 'a'], "argument --seed: invalid int value: 'a'"),
    (['run', 'juggle'], "argument task: invalid choice: 'juggle'"),
    (['scene', '--timestep', '1e-300'], '--timestep must be a finite number >= 0.0001 s'),
    (['scene', '--duration', 'inf'], '--duration must be a number'),
    (['report', 'no/such/folder'], 'no results in no/such/folder'),
    (['export', 'no/such/folder'], 'no results in no/such/folder'),
    (['import', 'no/such/folder'], 'no such file to import'),
])
def test_other_bad_inputs(tmp_path, capsys, monkeypatch, argv, message):
  monkeypatch.chdir(tmp_path)
  assert message in _run(argv, capsys)


def _faults():
  spec = importlib.util.spec_from_file_location('faults', ROOT / 'benchmarks' / 'faults.py')
  module = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(module)
  return module


def test_read_only_output_folders(tmp_path):
  try:
    prefix = _faults()._without_root_override()
  except RuntimeError as error:
    pytest.skip(str(error))
  folder = tmp_path / 'ro'
  folder.mkdir()
  folder.chmod(0o555)
  try:
    for argv, message in (
        (['render', 'static_capture', '--out', folder / 'v.mp4'], f'cannot write {folder}'),
        (['evaluate', ROOT / 'tasks' / 'smoke.toml', '--out', folder / 'r'],
         f'cannot write results to {folder / "r"}: Permission denied')):
      done = subprocess.run([*prefix, sys.executable, '-m', 'debris_suite', *map(str, argv)],
                            capture_output=True, text=True, cwd=ROOT, timeout=120)
      assert done.returncode == 2, done.stderr
      assert done.stderr.count('\n') == 1 and message in done.stderr, done.stderr
  finally:
    folder.chmod(0o755)
  assert list(folder.iterdir()) == []


def test_the_resume_command_leaves_out_exactly_the_parsers_defaults():
  """`evaluate`'s resume line names a flag only when it differs from the parser's default,
  read from one table (`cli.EVALUATE_DEFAULTS`), not restated."""
  import argparse
  from debris_suite import cli
  parser = argparse.ArgumentParser()
  cli._add_evaluate_parser(parser.add_subparsers(dest='command'))  # pylint: disable=protected-access
  defaults = parser.parse_args(['evaluate', 'p.toml'])
  for name, value in cli.EVALUATE_DEFAULTS.items():
    assert getattr(defaults, name) == value
  assert cli._resume_command(defaults, 'out') == [  # pylint: disable=protected-access
      'debris-suite', 'evaluate', 'p.toml', '--out', 'out']
  moved = parser.parse_args(['evaluate', 'p.toml', '--nsim', '8', '--chunk', '4'])
  assert cli._resume_command(moved, 'out')[-4:] == [  # pylint: disable=protected-access
      '--nsim', '8', '--chunk', '4']


def test_the_command_ignores_a_signal_once_its_work_is_done(capsys):
  """`entry_point` (the `debris-suite` command) returns `main`'s status and leaves Ctrl-C and
  SIGTERM ignored, so one landing while the process exits does not turn a finished command
  into a killed one (exit -15)."""
  import signal  # pylint: disable=import-outside-toplevel
  from debris_suite import cli  # pylint: disable=import-outside-toplevel
  before = {name: signal.getsignal(getattr(signal, name)) for name in ('SIGINT', 'SIGTERM')}
  try:
    assert cli.entry_point(['parameters']) == 0
    assert 'uncertainty' in capsys.readouterr().out
    assert all(signal.getsignal(getattr(signal, name)) == signal.SIG_IGN for name in before)
  finally:
    for name, handler in before.items():
      signal.signal(getattr(signal, name), handler)
