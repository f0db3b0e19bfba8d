"""Runs a protocol into a results folder, resumably, on the local batch runner or on Ray.

Every option is checked before any work starts (and before the results folder is created);
the folder's store refuses a second writer and a protocol whose expanded episodes differ from
the ones it holds (`results.ResultStore`).
"""

from __future__ import annotations

import dataclasses
import importlib
import pathlib
import sys
import time
from typing import Callable

from tqdm import tqdm

from debris_suite import limits, validation
from debris_suite.evaluation.results import ResultStore


@dataclasses.dataclass(frozen=True)
class Backend:
  """A runner `evaluate` can send a protocol's episodes to.

  Attributes:
    module: The runner's module under `debris_suite.runners` (imported when used: Ray and
      MuJoCo Warp are optional).
    run: (module, specs, options, policy factory or None) -> outcomes.
    check: (module, address) -> None, raising if the backend cannot run here; or None.
    batched_agents: Whether a batched `--agent` policy runs on it (a dm_env agent runs in
      the composer environment, whatever the backend).
  """

  module: str
  run: Callable
  check: Callable | None = None
  batched_agents: bool = True


def _run_local(runner, specs, options, policy):
  return runner.run(specs, nsim=options['nsim'], nthread=options['nthread'], policy=policy)


def _run_warp(runner, specs, options, policy):  # nsim: worlds per MuJoCo Warp model.
  return runner.run(specs, nworld=options['nsim'], policy=policy)


def _run_ray(runner, specs, options, policy):
  return runner.run(specs, address=options['address'], chunk_size=options['chunk_size'],
                    nsim=options['nsim'])


BACKEND_TABLE = {
    'local': Backend('batch', _run_local),
    'ray': Backend('ray_backend', _run_ray,
                   check=lambda runner, address: runner.check_available(address),
                   batched_agents=False),  # Its tasks rebuild the policy elsewhere: not yet.
    'warp': Backend('warp', _run_warp, check=lambda runner, address: runner.check_available()),
}
BACKENDS = tuple(BACKEND_TABLE)


def _runner(backend: str):
  return importlib.import_module(f'debris_suite.runners.{BACKEND_TABLE[backend].module}')


def check_options(backend: str = 'local', address: str | None = None, nsim: int = 32,
                  nthread: int = 0, chunk_size: int = 16) -> None:
  """Raises ValueError naming the first bad option (the CLI's flag names in brackets)."""
  if backend not in BACKENDS:
    raise ValueError(f'backend must be one of {BACKENDS}, got {backend!r}')
  validation.require_int_at_least('`nsim`', nsim, 1)
  if nsim > limits.MAX_NSIM:
    raise ValueError(f'`nsim` must be an integer in [1, {limits.MAX_NSIM}], got {nsim!r}')
  validation.require_int_at_least('`nthread`', nthread, 0)
  validation.require_int_at_least('`chunk_size`', chunk_size, 1)
  if address is not None and backend != 'ray':
    raise ValueError('`address` is for the ray backend; add `backend` ray')
  if address is not None and (not isinstance(address, str) or not address.strip()):
    raise ValueError(f'`address` must be a Ray address, got {address!r}')


def next_free_folder(out) -> pathlib.Path:
  """`out` if it holds no results, else the first of `out-2`, `out-3`, ... that holds none."""
  out = pathlib.Path(out)
  candidate, n = out, 1
  while candidate.exists() and any(candidate.iterdir()):
    n += 1
    candidate = out.with_name(f'{out.name}-{n}')
  return candidate


class Terminated(KeyboardInterrupt):
  """SIGTERM, raised in the main thread by the command line's handler (as Ctrl-C raises
  KeyboardInterrupt), so a terminated run ends as an interrupted one does."""


class Interrupted(KeyboardInterrupt):
  """An `evaluate` stopped by Ctrl-C (SIGINT) or SIGTERM; every finished episode is kept.

  Attributes:
    signal_name: 'SIGINT' or 'SIGTERM'.
    out: The results folder.
    kept: Episodes of this run's protocol (and agent) now in the folder.
    total: Episodes of the protocol (distinct ones, with an agent).
    new: Episodes this run committed.
    removed: Whether the folder was removed again (nothing had finished in it).
  """

  def __init__(self, signal_name, out, kept, total, new, removed):
    super().__init__(f'{signal_name}: {kept} of {total} episodes in {out}')
    self.signal_name, self.out, self.kept, self.total = signal_name, out, kept, total
    self.new, self.removed = new, removed


def _resolved_agent(agent, backend: str):
  """`agent` resolved (`user_agent.resolve`), if its kind runs on `backend`; None stays."""
  if agent is None:
    return None
  from debris_suite.runners import user_agent  # pylint: disable=import-outside-toplevel
  agent = user_agent.resolve(agent)
  if agent.batched and not BACKEND_TABLE[backend].batched_agents:
    runs_on = ', '.join(name for name, entry in BACKEND_TABLE.items() if entry.batched_agents)
    raise ValueError(f'`agent` {agent.name} is a batched policy, which runs on the {runs_on} '
                     f'backends, not `backend` {backend}')
  return agent


def _specs(protocol, agent, progress: bool) -> list:
  """The protocol's episodes; with an agent, each distinct one once, naming the agent."""
  planned = protocol.expanded()
  specs = [episode.spec for episode in planned]
  if agent is None:
    return specs
  from debris_suite.runners import user_agent  # pylint: disable=import-outside-toplevel
  specs, note = user_agent.distinct_episodes(
      [(episode.point, spec) for episode, spec in zip(
          planned, user_agent.with_agent(specs, agent))], str(protocol.path))
  if note and progress:
    print(f'{protocol.name}: {note}', file=sys.stderr)
  return specs


def _outcomes(entry: Backend, backend: str, todo: list, options: dict, agent):
  """The runner's outcomes of `todo`: a dm_env agent's in the composer environment, else the
  backend's (with a batched agent's policy where there is one)."""
  if agent is None:
    return entry.run(_runner(backend), todo, options, None)
  from debris_suite.runners import user_agent  # pylint: disable=import-outside-toplevel
  if not agent.batched:
    return user_agent.run_composer(todo, agent)
  return entry.run(_runner(backend), todo, options, user_agent.checked_factory(agent))


def _store_outcomes(outcomes, store, bar) -> int:
  """Appends each outcome to `store` as it comes (the bar counts captures); how many."""
  done = captures = 0
  try:
    for outcome in outcomes:
      store.append(outcome)
      done += 1
      captures += bool(outcome.metrics['captured'])
      bar.set_postfix_str(f'captured {captures}', refresh=False)
      bar.update(1)
  finally:
    close = getattr(outcomes, 'close', None)
    if close is not None:  # The runner's own cleanup (its threads, Ray) before ours.
      close()
    bar.close()
  return done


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
      accept a connection within `limits.RAY_CONNECT_TIMEOUT_S` and answer as a Ray head.
    nsim: Simulations per batch.
    nthread: Batch threads for the local backend (0: all CPUs).
    chunk_size: Episodes per Ray task.
    progress: Print a progress bar on stderr, and a line each for what was already done and
      for the episodes an agent makes identical.
    agent: A user's agent instead of the built-in controllers: 'module:factory', a factory,
      or a `runners.user_agent.UserAgent` (see there for the two kinds). Its episodes get
      their own ids (naming the agent), so they can share a folder with the built-in
      controllers' and `report` puts them side by side. Episodes that differ only in what the
      agent replaces (the controller and its gains; the state machine too with
      `run_state_machine=False`) are one episode for it: each is run and stored once, under the
      id of the first (`user_agent.distinct_episodes`). A dm_env agent runs in the composer
      environment; a batched policy on every backend whose `BACKEND_TABLE` entry says
      `batched_agents` (local, warp).

  A run that ends before its first episode (an error, an interrupt) leaves the folder as it
  found it: a store it created is removed again (`ResultStore.discard`).

  Raises:
    ValueError: A bad option (named), before anything is created.
    results.StoreLockedError: Another process writes `out`.
    results.ProtocolChangedError: `out` holds results of a different protocol.
    Interrupted: Ctrl-C or `Terminated` during the run (a KeyboardInterrupt).
  """
  check_options(backend, address, nsim, nthread, chunk_size)
  entry = BACKEND_TABLE[backend]
  agent = _resolved_agent(agent, backend)
  if entry.check is not None:
    entry.check(_runner(backend), address)
  specs = _specs(protocol, agent, progress)
  options = dict(nsim=nsim, nthread=nthread, address=address, chunk_size=chunk_size)
  ids, before = {spec.id for spec in specs}, 0
  store = ResultStore(out, protocol=protocol)
  try:  # From the store's opening on, an interrupt removes a store with nothing in it.
    before = len(ids & store.done_ids)
    todo = [spec for spec in specs if spec.id not in store.done_ids]
    if progress and len(todo) < len(specs):
      print(f'{protocol.name}: {len(specs) - len(todo)} of {len(specs)} episodes already in '
            f'{out}; running the other {len(todo)}', file=sys.stderr)
    bar = tqdm(total=len(todo), desc=protocol.name, unit='episode', file=sys.stderr,
               disable=not progress)
    start = time.perf_counter()
    done = _store_outcomes(_outcomes(entry, backend, todo, options, agent), store, bar)
    if todo and progress:
      print(f'{protocol.name}: {done} episodes in {time.perf_counter() - start:.1f} s',
            file=sys.stderr)
    return list(store.records)
  except KeyboardInterrupt as error:
    kept = len(ids & store.stored_ids())  # From the database: a commit may have just landed.
    removed = store.discard()
    raise Interrupted('SIGTERM' if isinstance(error, Terminated) else 'SIGINT', out, kept,
                      len(specs), kept - before, removed) from error
  except BaseException:
    store.discard()
    raise
  finally:
    store.close()
