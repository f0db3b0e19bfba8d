"""The studies' generated files are what their scripts make of the committed records today
(issue 36: a figure quoted from a generated file is checked only if the file is)."""

import pathlib

import scripts

STUDIES = pathlib.Path(__file__).parents[2] / 'studies'


def _stale(path) -> str:
  return f'{path.relative_to(STUDIES.parent)} is stale: rerun its script'


def test_the_distance_table_is_generated():
  module = scripts.load(STUDIES / 'ten_metres' / 'distance.py', 'ten_metres_distance')
  path = STUDIES / 'ten_metres' / 'distance.md'
  assert path.read_text() == module.text(), _stale(path)


def test_the_capture_strain_report_is_generated():
  module = scripts.load(STUDIES / 'net_stretch' / 'capture_strain.py', 'net_capture_strain')
  path = STUDIES / 'net_stretch' / 'results' / 'capture_strain.md'
  assert path.read_text() == module.report_text(), _stale(path)


def test_the_paper_findings_are_generated():
  module = scripts.load(STUDIES / 'paper_fidelity' / 'paper_findings.py', 'paper_findings')
  path = STUDIES / 'paper_fidelity' / 'paper_findings.md'
  assert path.read_text() == module.findings_text(), _stale(path)


def test_the_paper_screens_table_is_generated():
  module = scripts.load(STUDIES / 'paper_fidelity' / 'paper_screens.py', 'paper_screens')
  path = STUDIES / 'paper_fidelity' / 'results' / 'paper_screens' / 'screens.md'
  assert path.read_text() == module.text() + '\n', _stale(path)


def test_the_record_ledger_is_generated():
  module = scripts.load(STUDIES / 'headline.py', 'headline_ledger')
  path = STUDIES / 'headline' / 'provenance.md'
  text = path.read_text()
  assert text == module.provenance_text() + '\n', _stale(path)
  read = [line for line in text.splitlines() if line.endswith('| yes |')]
  older = {str(folder.relative_to(STUDIES)) for folder in module.OLDER.values()}
  for line in read:  # The headline reads a refused record only from a not-yet-live column.
    folder, _, live = (cell.strip(' `') for cell in line.split('|')[1:4])
    assert folder in older or live == line.split('|')[2].strip(), line
