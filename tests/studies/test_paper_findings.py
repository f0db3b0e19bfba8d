"""The findings tables that `studies/paper_fidelity/paper_findings.py` writes from a run's
records."""

import importlib.util
import pathlib

STUDY = pathlib.Path(__file__).resolve().parents[2] / 'studies' / 'paper_fidelity'
_SPEC = importlib.util.spec_from_file_location('paper_findings', STUDY / 'paper_findings.py')
paper_findings = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(paper_findings)


def _record(controller, spin, alpha, captured):
  return {'task': 'tumbling_capture',
          'params': {'controller': controller, 'net': 'shell', 'spin_deg_s': spin,
                     'alpha_deg': alpha, 'beta_deg': 0.0},
          'metrics': {'captured': captured}}


def test_tumbling_rates_by_spin_and_alpha():
  records = [_record('pid', 0.0, 0.0, True), _record('pid', 0.0, 90.0, True),
             _record('pid', 2.0, 0.0, True), _record('pid', 2.0, 90.0, False),
             _record('smc', 0.0, 0.0, True), _record('smc', 0.0, 90.0, False),
             _record('smc', 2.0, 0.0, False), _record('smc', 2.0, 90.0, False)]
  lines = paper_findings.tumbling_findings('run', records)
  rows = {line.split(' | ')[0]: line for line in lines if line.startswith('| ')}
  assert rows['| PID'].count('100.0 %') == 1 and '50.0 %' in rows['| PID']
  assert rows['| SMC'].startswith('| SMC | 50.0 %') and rows['| SMC'].endswith('0.0 % [0.0, 65.8] |')
  # Alpha 90 deg at spin >= 1 deg/s: PID 0 of 1, SMC 0 of 1; alpha 0: PID 1 of 1.
  assert rows['| PID, >= 1 deg/s'].startswith('| PID, >= 1 deg/s | 100.0 %')
  assert rows['| SMC, all'].startswith('| SMC, all | 50.0 %')


def test_a_cell_not_run_is_a_dash_not_a_nan():
  lines = paper_findings.findings('run', [
      {'task': 'static_capture', 'params': {'controller': 'smc', 'net': 'elasticity'},
       'metrics': {'captured': True, 'start_position_m': [0.0, 0.0, 5.0],
                   'time_to_capture_s': 100.0, 'effective_area_m2': 120.0}}])
  text = '\n'.join(lines)
  assert 'nan' not in text
  assert '| PID | - | - | - | - |' in text


def test_the_findings_count_alpha_zero_copies_once():
  records = [_record('pid', 2.0, 0.0, False) for _ in range(4)]
  for record, beta in zip(records, (0.0, 45.0, 90.0, 135.0)):
    record['params']['beta_deg'] = beta
  tilted = [dict(r, params={**r['params'], 'alpha_deg': 45.0}) for r in records]
  lines = paper_findings.tumbling_findings('run', records + tilted)
  assert lines[0].startswith('## run (8 episodes, 5 distinct')


def test_the_smc_minus_pid_time_per_band_carries_a_normal_interval():
  def record(controller, z, time_s):
    return {'task': 'static_capture', 'params': {'controller': controller, 'net': 'edges'},
            'metrics': {'captured': True, 'start_position_m': [0.0, 0.0, z],
                        'time_to_capture_s': time_s, 'effective_area_m2': 120.0}}
  records = [record('smc', 5.0, t) for t in (300.0, 310.0)] + \
      [record('pid', 5.0, t) for t in (100.0, 110.0)] + [record('smc', -5.0, 200.0)]
  row = [line for line in paper_findings.findings('run', records)
         if line.startswith('| SMC - PID')][0]
  # Above: 305 - 105 = +200, each mean's variance 50 / 2 = 25, half width 1.96 sqrt(50).
  assert row == '| SMC - PID |  | +200.0 [+186.1, +213.9] |  | - |  | - |'
