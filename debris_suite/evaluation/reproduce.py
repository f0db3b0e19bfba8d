"""Rerunning stored episodes from their records, and whether they come back bit for bit.

A record reruns from its `params` alone (`spec_of`); `check_settings` says whether those
parameters still mean the settings the record ran with (a changed default or preset makes
them differ), and `rerun` runs records on the batch runner (bit-identical to the composer
environment) and compares status, steps and every metric exactly. `sample` picks, per
configuration, the first captures and failures in file order, an unbiased choice of which
episodes to check (not the ones picked because they failed).
"""

from __future__ import annotations

import collections
import dataclasses

from debris_suite.evaluation import provenance
from debris_suite.suite import metrics as metrics_lib
from debris_suite.evaluation.record_names import translated  # noqa: F401 (read here)


def spec_of(record):
  """The `EpisodeSpec` that reruns a record: its task, parameters, seed and protocol."""
  from debris_suite.runners.spec import EpisodeSpec
  from debris_suite.suite import parameters
  params = dict(translated(record)['params'])
  agent = params.pop('agent', '') or ''
  if agent:
    raise ValueError(f'episode {record["id"]} was run by the user agent {agent!r}; rerun it '
                     f'with that agent (`agent` {agent})')
  return EpisodeSpec.make(record['task'], seed=record['seed'],
                          protocol=record.get('protocol', ''),
                          **parameters.canonical_params(record['task'], params))


def check_settings(record) -> list:
  """The settings fields on which the record and its parameters (read by today's package)
  differ, as 'path: stored -> now' lines; empty when the record reruns what it ran.

  A field added to the settings after the record was made is absent from it; it agrees
  when today's value is the field's neutral default (`parameters.neutral_settings`), the
  behaviour from before the field existed."""
  from debris_suite.suite import parameters
  record = translated(record)
  params = {k: v for k, v in record['params'].items() if k != 'agent'}
  now = parameters.resolved_settings(record['task'], params)
  neutral = parameters.neutral_settings(record['task'])
  return [f'{path}: {stored!r} -> {current!r}'
          for path, stored, current in _leaf_differences(record.get('settings') or {}, now,
                                                         neutral)]


_ABSENT = object()


def _leaf_differences(stored, now, neutral, prefix=''):
  if isinstance(stored, dict) and isinstance(now, dict):
    for key in sorted(set(stored) | set(now)):
      yield from _leaf_differences(stored.get(key, _ABSENT), now.get(key, _ABSENT),
                                   neutral.get(key, _ABSENT) if isinstance(neutral, dict)
                                   else _ABSENT, f'{prefix}{key}.')
    return
  if stored is _ABSENT and now == neutral:
    return  # A field added since the record: it ran with the behaviour of its default.
  if stored != now:
    yield (prefix.rstrip('.'), None if stored is _ABSENT else stored,
           None if now is _ABSENT else now)


# The parameters that make a configuration: a sample covers each of their combinations (an
# uncertainty source run beside the others is its own configuration).
CONFIGURATION = ('controller', 'net', 'guidance', 'uncertainty', 'uncertainty_scale')


def sample(records, captures: int = 1, failures: int = 1) -> list:
  """Per configuration (the task and `CONFIGURATION`'s parameters): the first `captures`
  captures and `failures` failures, in the records' order (an unbiased pick). Episodes a
  user's agent ran are left out: the agent, not the record, decides what they do (rerun
  them with `evaluate --agent`)."""
  taken = collections.defaultdict(lambda: {True: 0, False: 0})
  chosen = []
  for record in records:
    params = record['params']
    if params.get('agent'):
      continue
    key = (record['task'], *(str(params.get(name)) for name in CONFIGURATION))
    captured = bool(record['metrics'].get('captured'))
    if taken[key][captured] < (captures if captured else failures):
      taken[key][captured] += 1
      chosen.append(record)
  return chosen


@dataclasses.dataclass(frozen=True)
class Rerun:
  """One record rerun: whether it came back identical, and what differed if not."""

  record: dict
  status: str
  steps: int
  metrics: dict

  @property
  def compared_metrics(self) -> dict:
    """The rerun's metrics less those the record predates (added to `EpisodeMetrics`
    after it was made: measured now, nothing to compare them with)."""
    stored = self.record['metrics']
    return {key: value for key, value in self.metrics.items()
            if key in stored or key in metrics_lib.REQUIRED}

  @property
  def identical(self) -> bool:
    return (self.status, self.steps, self.compared_metrics) == (
        self.record['status'], self.record['steps'], self.record['metrics'])

  def difference(self) -> str:
    """What differs, in one line ('' when identical)."""
    if self.identical:
      return ''
    stored, metrics = self.record['metrics'], self.compared_metrics
    keys = [k for k in sorted(set(stored) | set(metrics)) if stored.get(k) != metrics.get(k)]
    return (f'steps {self.record["steps"]} -> {self.steps}; status {self.record["status"]} '
            f'-> {self.status}; metrics differ in {", ".join(keys) or "none"}')


def rerun(records, nsim: int = 16, nthread: int = 0):
  """Reruns records on the batch runner; yields a `Rerun` for each, as each finishes."""
  from debris_suite.evaluation.results import jsonable
  from debris_suite.runners import batch
  specs = {}
  for record in records:  # One spec per distinct episode.
    spec = spec_of(record)
    specs.setdefault(spec.id, (spec, record))
  by_id = {spec_id: record for spec_id, (_, record) in specs.items()}
  for outcome in batch.run([spec for spec, _ in specs.values()], nsim=nsim, nthread=nthread):
    yield Rerun(by_id[outcome.spec.id], outcome.status, int(outcome.steps),
                jsonable(outcome.metrics))


def version_note(records) -> str:
  """Which versions made the records against the running ones, in one line."""
  made = collections.Counter(provenance.label(r.get('versions')) for r in records)
  return (f'made on {"; ".join(f"{label} ({n})" for label, n in made.items())}; '
          f'rerun on {provenance.label(provenance.versions())}')


def arithmetic_notes(records) -> list:
  """What differs between the arithmetic that made the records and this machine's, one line
  each, distinct (`provenance.arithmetic_differences`): said before any rerun's verdict."""
  now = provenance.versions()
  notes = []
  for record in records:
    for line in provenance.arithmetic_differences(record.get('versions'), now):
      if line not in notes:
        notes.append(line)
  return notes
