"""The Ray backend: chunks of episodes run by the batch runner on Ray workers.

Ray is the optional extra `pip install .[cluster]`. With an address the sweep joins that
cluster; without one it starts a local Ray instance. Each task runs one chunk (episodes of
one configuration, so they share a compiled model) with `runners.batch.run` on one thread
and returns its outcomes; results reach the caller chunk by chunk as tasks finish.
"""

from __future__ import annotations

import itertools
import socket
from typing import Iterator, Sequence

from debris_suite import limits
from debris_suite.runners import batch


def check_available(address: str | None = None,
                    timeout_s: float = limits.RAY_CONNECT_TIMEOUT_S) -> None:
  """Raises before any work starts if Ray is missing or `address` does not answer.

  An address `host:port` or `ray://host:port` must accept a TCP connection within
  `timeout_s` (ray.init itself would wait without a bound); 'auto' and 'local' are left to
  Ray.

  Raises:
    RuntimeError: Ray is not installed.
    ValueError: The address is malformed or did not answer in time.
  """
  try:
    import ray  # noqa: F401
  except ImportError as error:
    raise RuntimeError("the ray backend needs the cluster extra: pip install "
                       "'.[cluster]' (from a checkout of debris_suite)") from error
  if address is None or address in ('auto', 'local'):
    return
  hostport = address.split('://', 1)[1] if '://' in address else address
  host, _, port = hostport.rpartition(':')
  if not host or not port.isdigit() or not 0 < int(port) < 65536:
    raise ValueError(f"--address must be 'auto', HOST:PORT or ray://HOST:PORT, got {address!r}")
  try:
    with socket.create_connection((host.strip('[]'), int(port)), timeout=timeout_s):
      pass
  except OSError as error:
    raise ValueError(f'Ray address {address} did not answer within {timeout_s:g} s '
                     f'({error.strerror or error}); is the cluster running?') from None


def _run_chunk(chunk, nsim):
  return list(batch.run(chunk, nsim=nsim, nthread=1))


def chunks(specs: Sequence, chunk_size: int) -> list:
  """Consecutive chunks of at most `chunk_size` specs that share a configuration."""
  out = []
  for _, group in itertools.groupby(specs, key=lambda s: batch.group_key(s)):
    group = list(group)
    out += [group[i:i + chunk_size] for i in range(0, len(group), chunk_size)]
  return out


def run(specs: Sequence, address: str | None = None, chunk_size: int = 16, nsim: int = 16,
        num_cpus: int | None = None) -> Iterator:
  """Yields `EpisodeOutcome`s of `specs` computed on Ray.

  Args:
    specs: Episode specs.
    address: A Ray cluster address ('auto', 'ray://host:10001', ...); None starts Ray here.
    chunk_size: Episodes per Ray task.
    nsim: Simulations per batch inside a task.
    num_cpus: CPUs of a local instance (None: all).
  """
  try:
    import ray
  except ImportError as error:
    raise RuntimeError("the ray backend needs the cluster extra: pip install "
                       "'.[cluster]' (from a checkout of debris_suite)") from error
  started_here = not ray.is_initialized()
  if started_here:
    ray.init(address=address, num_cpus=None if address else num_cpus,
             include_dashboard=False, log_to_driver=False)
  remote = ray.remote(_run_chunk)
  try:
    pending = [remote.remote(chunk, nsim) for chunk in chunks(specs, chunk_size)]
    while pending:
      done, pending = ray.wait(pending, num_returns=1)
      yield from ray.get(done[0])
  finally:
    if started_here:
      ray.shutdown()
