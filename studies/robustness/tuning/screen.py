"""The tuning screen behind `robust` (`tuning.md`): `improved` with single fields overridden,
on the tuning starts only. Prints one line per run; its outcomes are kept in `screen.json`.

Run: `python studies/robustness/tuning/screen.py CONTROLLER {static,tumbling} [KEY=JSON ...]`,
e.g. `... smc tumbling smc.boundary=0.6`. Static: the 40 tuning starts (every 5th of the
paper's 200, the `sources_*` runs' starts); tumbling: spin 0-3 deg/s in 0.5 steps x alpha
0/45/90 deg, beta 0 (the `tumbling_realistic_*` runs' grid). Shell net, `realistic` unless
an override says otherwise.
"""

import json
import sys

import numpy as np

from debris_suite.runners import batch, spec


def specs(controller: str, kind: str, overrides: dict) -> list:
  params = dict(controller=controller, guidance='improved', net='shell',
                uncertainty='realistic', **overrides)
  if kind == 'static':
    return [spec.EpisodeSpec.make('static_capture', start=s, **params) for s in range(0, 200, 5)]
  return [spec.EpisodeSpec.make('tumbling_capture', spin_deg_s=spin, alpha_deg=alpha,
                                beta_deg=0.0, **params)
          for spin in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0) for alpha in (0.0, 45.0, 90.0)]


def main() -> None:
  controller, kind = sys.argv[1], sys.argv[2]
  overrides = {key: json.loads(value) for key, value in (a.split('=', 1) for a in sys.argv[3:])}
  runs = specs(controller, kind, overrides)
  metrics = [outcome.metrics for outcome in batch.run(runs, nsim=len(runs), nthread=1)]
  spent = [m['total_propellant_kg'] for m in metrics if m['captured']]
  print(f'{controller} {kind} {overrides}: captured {len(spent)}/{len(runs)}, '
        f'{np.mean(spent):.3f} kg per capture (max {max(spent):.2f})')


if __name__ == '__main__':
  main()
