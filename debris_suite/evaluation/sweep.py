"""Runs a protocol into a results folder, resumably, on the local batch runner or on Ray.

Every option is checked before any work starts (and before the results folder is created);
the folder's store refuses a second writer and a protocol whose expanded episodes differ from
the ones it holds (`results.ResultStore`).
"""

from __future__ import annotations

import pathlib
import sys
import time

from tqdm import tqdm

from debris_suite import limits, validation
from debris_suite.evaluation.results import ResultStore
from debris_suite.runners import batch

BACKENDS = ('local', 'ray', 'warp')


def check_options(backend: str = 'local', address: str | None = None, nsim: int = 32,
                  nthread: int = 0, chunk_size: int = 16) -> None:
  """Raises ValueError naming the first bad option (the CLI's flag names in brackets)."""
  if backend not in BACKENDS:
    raise ValueError(f'backend must be one of {BACKENDS}, got {backend!r}')
  validation.require_int_at_least('nsim (--nsim)', nsim, 1)
  if nsim > limits.MAX_NSIM:
    raise ValueError(f'nsim (--nsim) must be an integer in [1, {limits.MAX_NSIM}], got {nsim!r}')
  validation.require_int_at_least('nthread (--threads)', nthread, 0)
  validation.require_int_at_least('chunk_size (--chunk)', chunk_size, 1)
  if address is not None and backend != 'ray':
    raise ValueError('address (--address) is for the ray backend; add --backend ray')
  if address is not None and (not isinstance(address, str) or not address.strip()):
    raise ValueError(f'address (--address) must be a Ray address, got {address!r}')


def next_free_folder(out) -> pathlib.Path:
  """`out` if it holds no results, else the first of `out-2`, `out-3`, ... that holds none."""
  out = pathlib.Path(out)
  candidate, n = out, 1
  while candidate.exists() and any(candidate.iterdir()):
    n += 1
    candidate = out.with_name(f'{out.name}-{n}')
  return candidate


def evaluate(protocol, out, backend: str = 'local', address: str | None = None,
             nsim: int = 32, nthread: int = 0, chunk_size: int = 16,
             progress: bool = True, agent=None) -> list:
  """Runs every episode of `protocol` not yet in `out`; returns all records.

  Args:
    protocol: A loaded `evaluation.protocol.Protocol`.
    out: The results folder.
    backend: 'local' (`runners.batch`), 'ray' (`runners.ray_backend`) or 'warp'
      (`runners.warp`, extra `gpu`).
    address: Ray cluster address (ray backend; None starts a local instance). It must
      accept a connection within `limits.RAY_CONNECT_TIMEOUT_S`.
    nsim: Simulations per batch.
    nthread: Batch threads for the local backend (0: all CPUs).
    chunk_size: Episodes per Ray task.
    progress: Print a progress bar on stderr.
    agent: A user's agent instead of the built-in controllers: 'module:factory', a factory,
      or a `runners.user_agent.UserAgent` (see there for the two kinds). Its episodes get
      their own ids (naming the agent), so they can share a folder with the built-in
      controllers' and `report` puts them side by side. Local backend only.

  Raises:
    ValueError: A bad option (named), before anything is created.
    results.StoreLockedError: Another process writes `out`.
    results.ProtocolChangedError: `out` holds results of a different protocol.
  """
  check_options(backend, address, nsim, nthread, chunk_size)
  if agent is not None:
    from debris_suite.runners import user_agent
    agent = user_agent.resolve(agent)
    if backend != 'local':
      raise ValueError(f'--agent runs on the local backend only, got --backend {backend}')
  if backend == 'ray':
    from debris_suite.runners import ray_backend
    ray_backend.check_available(address)
  if backend == 'warp':
    from debris_suite.runners import warp
    warp.check_available()
  with ResultStore(out, protocol=protocol) as store:
    specs = protocol.episodes()
    if agent is not None:
      specs = user_agent.with_agent(specs, agent)
    todo = [spec for spec in specs if spec.id not in store.done_ids]
    bar = tqdm(total=len(todo), desc=protocol.name, unit='episode', file=sys.stderr,
               disable=not progress)
    if agent is not None and not agent.batched:
      outcomes = user_agent.run_composer(todo, agent)
    elif backend == 'local':
      outcomes = batch.run(todo, nsim=nsim, nthread=nthread,
                           policy=agent.factory if agent is not None else None)
    elif backend == 'warp':  # nsim: worlds per MuJoCo Warp model.
      outcomes = warp.run(todo, nworld=nsim)
    else:
      outcomes = ray_backend.run(todo, address=address, chunk_size=chunk_size, nsim=nsim)
    done = captures = 0
    start = time.perf_counter()
    for outcome in outcomes:
      store.append(outcome)
      done += 1
      captures += bool(outcome.metrics['captured'])
      bar.set_postfix_str(f'captured {captures}', refresh=False)
      bar.update(1)
    bar.close()
    if todo and progress:
      print(f'{protocol.name}: {done} episodes in {time.perf_counter() - start:.1f} s',
            file=sys.stderr)
    return list(store.records)
