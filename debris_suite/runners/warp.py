"""The MuJoCo Warp backend: many capture episodes of one scene as worlds of one Warp model.

`mujoco_warp` (extra `gpu`: `pip install '.[gpu]'`) steps `nworld` copies of one compiled
model at once, on a CUDA GPU or on Warp's CPU device (slow: for tests). `WarpGroup` is a
`physics.dynamics.Stepper`, so its episodes run through the batched runners' one loop
(`runners.rows.run_episodes`) and the one control step (`suite.control_step.ControlStep`),
as `runners.batch`'s do. With `step_logic='device'` the spacecraft model, the health rules,
the capture test, the state machine and the trackers run as Warp kernels
(`runners.warp_kernels`, `runners.warp_tracking`: each the twin of a numpy function, held to
it by tests), so a control step reads nothing of the state on the host. Per-world masses,
episode starts, the contact count MuJoCo Warp's sensors get wrong, float32 and its clock,
and how a world fails: `docs/gpu.md`, "Inside the Warp runner".
"""

from __future__ import annotations

import collections
import time
from typing import Iterable, Iterator

import numpy as np

from debris_suite.physics import health
from debris_suite.physics.dynamics import SpacecraftDynamics
from debris_suite.runners import batch, warp_kernels, warp_logic, warp_tracking
from debris_suite.runners.rows import EpisodeOutcome, EpisodeRows, run_episodes
from debris_suite.runners.spec import EpisodeSpec
from debris_suite.suite.scene import build_scene

INSTALL_HINT = "the warp backend needs MuJoCo Warp: pip install '.[gpu]' (mujoco-warp, warp-lang)"

# Per-world buffer sizes. On CPU MuJoCo the shell net pressed on Envisat peaks at about 63
# contacts and 513 constraint rows (edges 57 / 489, elasticity 89 / 356), over the 512 rows
# MuJoCo Warp would allocate by default for a flex model.
DEFAULT_NCONMAX = 256
DEFAULT_NJMAX = 1024


def buffer_overflow_mask(mjw) -> int:
  """`Data.overflow` bits that mean lost contacts or constraints (an episode cannot be
  trusted); not the solver's iteration limits, which CPU MuJoCo also reaches silently."""
  kinds = mjw.OverflowType
  return int(kinds.ALL) & ~int(kinds.ITERATIONS) & ~int(kinds.LS_ITERATIONS)


_CONTACT_KERNEL = None
_CONSTRAINT_CONTACT = 1  # mujoco_warp._src.types.ContactType.CONSTRAINT


def _contact_kernel():
  """Counts, per world, contacts of a `target` body geom with anything but a satellite, and
  keeps the least distance of the target's contacts, satellites' included (what the scene's
  `target_nearest_contact` sensor gives on the CPU; `nearest` is zeroed before)."""
  global _CONTACT_KERNEL  # pylint: disable=global-statement
  if _CONTACT_KERNEL is None:
    wp, _ = _modules()

    @wp.kernel
    def count(target: int, is_satellite: wp.array(dtype=int), geom_bodyid: wp.array(dtype=int),
              nacon: wp.array(dtype=int), geom: wp.array(dtype=wp.vec2i),
              worldid: wp.array(dtype=int), kind: wp.array(dtype=int),
              constraint: int, dist: wp.array(dtype=float), counts: wp.array(dtype=int),
              nearest: wp.array(dtype=float)):
      c = wp.tid()
      if c >= wp.min(nacon[0], geom.shape[0]):
        return
      if (kind[c] & constraint) == 0:
        return
      g = geom[c]
      b0 = -1
      b1 = -1
      if g[0] >= 0:
        b0 = geom_bodyid[g[0]]
      if g[1] >= 0:
        b1 = geom_bodyid[g[1]]
      other = -2
      if b0 == target:
        other = b1
      elif b1 == target:
        other = b0
      if other == -2:
        return
      wp.atomic_min(nearest, worldid[c], dist[c])
      if other >= 0:
        if is_satellite[other] != 0:
          return
      wp.atomic_add(counts, worldid[c], 1)

    _CONTACT_KERNEL = count
  return _CONTACT_KERNEL


def check_available() -> None:
  """Raises RuntimeError with the install command when MuJoCo Warp is missing (the CLI
  prints it on one line, as for the ray backend)."""
  try:
    import mujoco_warp  # noqa: F401  pylint: disable=import-outside-toplevel,unused-import
    import warp  # noqa: F401  pylint: disable=import-outside-toplevel,unused-import
  except ImportError as error:
    raise RuntimeError(INSTALL_HINT) from error


def _modules():
  check_available()
  import mujoco_warp as mjw  # pylint: disable=import-outside-toplevel
  import warp as wp  # pylint: disable=import-outside-toplevel
  wp.config.quiet = True
  wp.init()
  return wp, mjw


def default_device() -> str:
  """'cuda:0' when Warp sees a GPU, else 'cpu'."""
  wp, _ = _modules()
  return str(wp.get_preferred_device())


class WarpGroup(EpisodeRows):
  """One MuJoCo Warp model with `nworld` worlds and the host-side state of their episodes.

  The per-row host state and row starts are `runners.batch.EpisodeRows`'s; `qpos`, `qvel`,
  `time`, `sensordata`, `body_mass`, `body_inertia` and `xfrc` are float64 host arrays with a
  leading world axis.
  """

  def __init__(self, scene_settings, task_settings, nworld: int, device: str | None = None,
               nconmax: int | None = None, njmax: int | None = None):
    self.wp, self.mjw = _modules()
    self.device = device or str(self.wp.get_preferred_device())
    self.scene = build_scene(scene_settings)
    self.physics = self.scene.compile()  # Scratch: episode starts are built here.
    self.model = self.physics.model.ptr
    self.dynamics = SpacecraftDynamics(self.scene, self.physics)
    self.spacecraft = self.dynamics.spacecraft
    self.task_settings = task_settings
    self.dt = scene_settings.physics.timestep_s
    self.nworld = nworld
    model = self.model
    with self.wp.ScopedDevice(self.device):
      self.mjw_model = self.mjw.put_model(
          model, batch_sizes={'body_mass': nworld, 'body_inertia': nworld})
      self.overflow_mask = buffer_overflow_mask(self.mjw)
      self.mjw_model.opt.warn_overflow = self.overflow_mask  # Print only those.
      # put_data refuses an njmax below the scratch state's rows (261 for the edges net):
      # MuJoCo Warp 4.0.0 on the CPU device crashed (segfault in regularize_constraint)
      # when stepped with njmax = 8 from a fresh MjData.
      self.mjw_data = self.mjw.put_data(model, self.physics.data.ptr, nworld=nworld,
                                        nconmax=nconmax or DEFAULT_NCONMAX,
                                        njmax=njmax or DEFAULT_NJMAX)
    self.qpos = np.tile(model.qpos0, (nworld, 1))
    self.qvel = np.zeros((nworld, model.nv))
    self.time = np.zeros(nworld)
    self.sensordata = np.zeros((nworld, model.nsensordata))
    self.overflow = np.zeros(nworld, int)
    self.xfrc = np.zeros((nworld, model.nbody, 6))
    self.m0_mass = model.body_mass.copy()
    self.m0_inertia = model.body_inertia.copy()
    self.body_mass = np.tile(self.m0_mass, (nworld, 1))
    self.body_inertia = np.tile(self.m0_inertia, (nworld, 1, 1))
    self.init_rows(scene_settings, task_settings, nworld)
    self._host_step = (self.control, self.control.logic, self.control.physics.propulsion)
    self.device_propulsion = None  # `use_device_propulsion` sets it.
    # Whether the host's qpos, qvel and sensordata are brought down after every step: not
    # where the whole control step runs on the device and no policy observes it (`episodes`).
    self.host_reads_state = True
    self._previous = self.qpos, self.qvel
    self.timing = collections.Counter()
    # On a GPU the step is captured once as a CUDA graph and replayed (kernel launches cost
    # more than the kernels at this size); `use_graph=False` launches kernel by kernel.
    self.use_graph = self.device.startswith('cuda')
    self._graph = None
    self.contact_addresses = self.scene.contact_sensor_addresses(self.physics)
    self.launches = warp_kernels.RecordedLaunches(self.wp)
    target = int(self.physics.bind(self.scene.envisat.body).element_id)
    is_satellite = np.zeros(model.nbody, np.int32)
    is_satellite[self.dynamics.satellite_ids] = 1
    with self.wp.ScopedDevice(self.device):
      self._contact_args = (target, self.wp.array(is_satellite, dtype=int),
                            self.wp.array(model.geom_bodyid.astype(np.int32), dtype=int))
      self._net_contacts = self.wp.zeros(nworld, dtype=int)
      self.nearest_contact = self.wp.zeros(nworld, dtype=float)  # m, float32 as MuJoCo Warp's.
    self.nearest_address = self.scene.nearest_contact_address(self.physics)

  # Host <-> device. -----------------------------------------------------------------------

  def upload_state(self, rows: np.ndarray) -> None:
    """Clears the worlds in `rows` (bool mask) and writes their host qpos, qvel and masses;
    the other worlds' are left as the device has them."""
    tick = time.perf_counter()
    wp, mjw, data, model = self.wp, self.mjw, self.mjw_data, self.mjw_model
    ids = np.flatnonzero(rows)
    with wp.ScopedDevice(self.device):
      mjw.reset_data(self.mjw_model, data, reset=wp.array(rows.astype(bool), dtype=bool))
      if self.device_propulsion is not None and not self.device_propulsion.host_masses:
        mass, inertia = self.body_mass[ids], self.body_inertia[ids]
        self.spacecraft.write_masses(self.propellant[ids], mass, inertia)
        self.body_mass[ids], self.body_inertia[ids] = mass, inertia
      rows_up = wp.array(ids.astype(np.int32), dtype=int)
      for host, device, dtype in ((self.qpos, data.qpos, float), (self.qvel, data.qvel, float),
                                  (self.body_mass, model.body_mass, float),
                                  (self.body_inertia, model.body_inertia, wp.vec3)):
        wp.launch(warp_kernels.scatter_kernel(), dim=(len(ids), device.shape[1]), inputs=[
            wp.array(host[ids].astype(np.float32), dtype=dtype), rows_up, device])
    self.timing['transfer_s'] += time.perf_counter() - tick

  def upload_masses(self) -> None:
    """Writes the host's `body_mass` and `body_inertia` to the device model."""
    self.mjw_model.body_mass.assign(self.body_mass.astype(np.float32))
    self.mjw_model.body_inertia.assign(self.body_inertia.astype(np.float32))

  def use_host_logic(self) -> None:
    """All the step logic in numpy on the host again, as built (between episodes: the
    benches run both step logics on one group): the device's capture and machine state and
    the worlds' state come down first."""
    control, logic, propulsion = self._host_step
    if self.control.logic is not logic:
      self.control.logic.download()
    if not self.host_reads_state:
      self.download_state()
    control.logic, control.physics.propulsion = logic, propulsion
    self.control, self.device_propulsion, self.host_reads_state = control, None, True

  def use_device_propulsion(self) -> 'DeviceSpacecraft':
    """Thrust, orbital force, propellant and masses as Warp kernels from now on."""
    self.device_propulsion = DeviceSpacecraft(self)
    self.control.physics.propulsion = self.device_propulsion
    self.device_propulsion.load(self.propellant)
    return self.device_propulsion

  def use_device_logic(self) -> bool:
    """The capture test and the state machine as Warp kernels from now on
    (`warp_logic.DeviceCaptureLogic`; needs `use_device_propulsion` first), where the
    kernels cover the task's settings; False (the host's numpy) where they do not."""
    host = self.control.logic
    if not warp_logic.DeviceCaptureLogic.supports(host):
      return False
    self.control.logic = warp_logic.DeviceCaptureLogic(host, self, self.device_propulsion)
    self.device_propulsion.host_masses = False  # Written where worlds start (`upload_state`).
    return True

  def use_device_control(self) -> bool:
    """The tracker as a Warp kernel from now on (`warp_tracking.use_device_control`; needs
    `use_device_logic` first), where the kernel has its law: the control step then reads
    nothing of the state on the host (`episodes` then stops bringing it down after each step
    unless a batched policy observes it, `host_reads_state`). False (the host's tracker)
    otherwise."""
    control = warp_tracking.use_device_control(self, self.control)
    if control is self.control:
      return False
    self.control = control
    return True

  @property
  def net_contacts(self):
    """The net's contacts with Envisat per world on the device, counted at each step."""
    return self._net_contacts

  # The `Stepper`: every world steps (MuJoCo Warp has no per-world mask).

  def warnings(self) -> None:
    """MuJoCo Warp keeps no warning counters (`Data.overflow` instead, in `step`)."""

  def step(self, rows: np.ndarray | None = None) -> dict:
    """Forces and masses up (the host's, unless `DeviceSpacecraft` wrote them on the
    device), one `mujoco_warp.step` of every world, the state down; the host clock of `rows`
    (None: all) advances by one step.

    Worlds outside `rows` get no force, nor does one whose force is not finite (it is not
    sent; `health.step_causes` names it).

    Returns:
      {row: reason} for the worlds in `rows` whose contact or constraint buffers overflowed.
    """
    rows = np.ones(self.nworld, bool) if rows is None else rows
    self._previous = self.qpos, self.qvel
    if self.device_propulsion is None:
      self.xfrc[~(rows & np.isfinite(self.xfrc).all(axis=(1, 2)))] = 0.0
    self.step_device(upload=self.device_propulsion is None)
    self.time = np.where(rows, self.time + self.dt, self.time)
    overflow = self.overflow & self.overflow_mask
    return {int(row): f'{OVERFLOW} (flags {int(overflow[row])}; raise nconmax/njmax)'
            for row in np.flatnonzero(rows & (overflow != 0))}

  def settle(self, rows: np.ndarray) -> None:
    """Every world stepped; the host keeps the last good state of those outside `rows` (no
    episode, or diverged), so the batched logic never sees their NaNs. Nothing to keep
    where the host does not read the state (`host_reads_state`)."""
    if not self.host_reads_state:
      return
    self.qpos = np.where(rows[:, None], self.qpos, self._previous[0])
    self.qvel = np.where(rows[:, None], self.qvel, self._previous[1])

  def step_device(self, upload: bool = True) -> None:
    """Forces and masses up (unless `upload` is False: `DeviceSpacecraft` wrote them), one
    `mujoco_warp.step` of every world, the state down."""
    wp, data = self.wp, self.mjw_data
    tick = time.perf_counter()
    with wp.ScopedDevice(self.device):
      if upload:
        data.xfrc_applied.assign(self.xfrc.astype(np.float32))
        self.upload_masses()
      wp.synchronize()
      tock = time.perf_counter()
      self.step_physics()
      wp.synchronize()
      tack = time.perf_counter()
      self._count_net_contacts()
      if self.host_reads_state:
        self.download_state()
      self.overflow = data.overflow.numpy().copy()
    self.timing['physics_s'] += tack - tock
    self.timing['transfer_s'] += (tock - tick) + (time.perf_counter() - tack)
    self.timing['world_steps'] += self.nworld

  def download_state(self) -> None:
    """The device's qpos, qvel and sensordata into the host's float64 copies."""
    data = self.mjw_data
    with self.wp.ScopedDevice(self.device):
      self.qpos = data.qpos.numpy().astype(np.float64)  # Copies (on the CPU device a view).
      self.qvel = data.qvel.numpy().astype(np.float64)
      self.sensordata = self._sensordata()

  def _count_net_contacts(self) -> None:
    """`net_contacts`, counted from `Data.contact` (see the module's docstring: MuJoCo Warp
    4.0.0 misattributes flex contacts in sensors)."""
    wp, data = self.wp, self.mjw_data
    self._net_contacts.zero_()
    self.nearest_contact.zero_()
    contact = data.contact
    self.launches.launch(_contact_kernel(), contact.geom.shape[0], [
        *self._contact_args, data.nacon, contact.geom, contact.worldid, contact.type,
        _CONSTRAINT_CONTACT, contact.dist, self._net_contacts, self.nearest_contact])

  def _sensordata(self) -> np.ndarray:
    """`sensordata` with the net's contacts with Envisat (`net_contacts`) in the first
    contact sensor."""
    sensordata = self.mjw_data.sensordata.numpy().astype(np.float64)
    sensordata[:, self.contact_addresses[0]] = self._net_contacts.numpy()
    sensordata[:, self.contact_addresses[1:]] = 0.0
    if self.nearest_address is not None:
      sensordata[:, self.nearest_address] = self.nearest_contact.numpy()
    return sensordata

  def step_physics(self) -> None:
    """One `mujoco_warp.step` of every world (a CUDA graph replayed where one was captured)."""
    wp, mjw = self.wp, self.mjw
    if self._graph is not None:
      wp.capture_launch(self._graph)
      return
    mjw.step(self.mjw_model, self.mjw_data)  # The first call compiles (or loads) the kernels.
    if self.use_graph:
      try:
        with wp.ScopedCapture() as capture:  # Records, does not run.
          mjw.step(self.mjw_model, self.mjw_data)
        self._graph = capture.graph
      except Exception:  # pylint: disable=broad-except  (kernel by kernel then)
        self.use_graph = False

  # Episodes. ------------------------------------------------------------------------------

  def load_row(self, row: int) -> None:
    """The scratch physics' start into world `row` on the host; `upload` sends it."""
    data = self.physics.data
    self.qpos[row], self.qvel[row], self.time[row] = data.qpos, data.qvel, data.time

  def upload(self, rows: np.ndarray) -> None:
    """Sends the worlds just started or parked (and, with device propulsion, the tanks)."""
    if rows.any():
      self.upload_state(rows)
      if self.device_propulsion is not None:
        self.device_propulsion.load(self.propellant)

  def park(self, row: int) -> None:
    """World `row` holds no episode: the model's reference state, no force."""
    self.qpos[row] = self.model.qpos0
    self.qvel[row] = 0.0
    self.xfrc[row] = 0.0
    self.specs[row] = None

  def outcome(self, row: int, reason: str | None = None,
              failed_at_s: float | None = None) -> EpisodeOutcome:
    self.timing['steps'] += int(self.steps[row])
    return super().outcome(row, reason, failed_at_s)


STEP_LOGIC = ('auto', 'host', 'device')
OVERFLOW = 'MuJoCo Warp buffer overflow'


def run(specs: Iterable[EpisodeSpec], nworld: int = 256, device: str | None = None,
        timing: dict | None = None, nconmax: int | None = None,
        njmax: int | None = None, step_logic: str = 'auto',
        policy=None) -> Iterator[EpisodeOutcome]:
  """Runs episodes as MuJoCo Warp worlds and yields each outcome as it finishes.

  Args:
    specs: The episodes; those that share a scene, controller and control step (the batch
      runner's groups) share one model, groups run one after the other.
    nworld: Worlds per model (at most the group's episode count); an episode that ends is
      replaced by the group's next one.
    device: A Warp device ('cuda:0', 'cpu'); default the preferred one (a GPU if any).
    timing: If given, accumulates 'physics_s' (`mujoco_warp.step`), 'transfer_s' (host <->
      device copies), 'host_s' (the numpy between steps), 'device_logic_s' (the kernels of
      step_logic='device', with their copies), 'world_steps' (worlds x steps,
      idle worlds included) and 'steps' (episode steps taken).
    nconmax, njmax: MuJoCo Warp's per-world contact and constraint-row buffers.
    step_logic: Where thrust clipping, orbital force, propellant and masses run: 'host'
      (`SpacecraftModel`, numpy, forces and masses uploaded every step) or 'device'
      (`DeviceSpacecraft`, Warp kernels; orbit models none, cw, ya), with the health rules,
      capture test, state machine and tracker as Warp kernels too where they cover the
      task's settings (`use_device_logic`, `use_device_control`); 'auto' (default):
      'device' where the orbit model has kernels, the faster on Warp's CPU device
      (benchmarks/gpu.py section 3), else 'host'. An uncertain world (`world/`) runs on
      the host: 'auto' picks it, 'device' is refused.
    policy: A batched policy's factory (`runners.user_agent`), as for `runners.batch.run`:
      its policy commands the thrust instead of the tracker. None: the tracker.
  """
  if step_logic not in STEP_LOGIC:
    raise ValueError(f'step_logic must be one of {STEP_LOGIC}, got {step_logic!r}')
  if int(nworld) < 1:
    raise ValueError(f'nworld must be an integer >= 1, got {nworld!r}')
  for scene_settings, task_settings, members in batch.grouped(specs):
    if not task_settings.uncertainty.perfect and step_logic == 'device':
      raise ValueError("step_logic='device' runs the perfect world only (uncertainty "
                       "'none'): its kernels have no twin of the uncertain world's stages; "
                       "step_logic='host' (or 'auto') runs them on the host")
    yield from _run_group(scene_settings, task_settings, collections.deque(members),
                          int(nworld), device, timing, nconmax, njmax, step_logic, policy)


def _run_group(scene_settings, task_settings, members, nworld, device, timing, nconmax,
               njmax, step_logic='host', policy=None):
  group = WarpGroup(scene_settings, task_settings, min(nworld, len(members)), device,
                    nconmax, njmax)
  yield from episodes(group, members, timing, step_logic, policy)


def episodes(group: WarpGroup, members: collections.deque, timing: dict | None = None,
             step_logic: str = 'host', policy=None):
  """Steps `group` until its episodes (worlds already started, if any) and `members` (more
  (spec, task_settings) to start as worlds free up) are done; yields the outcomes.

  The loop is the batched runners' one (`runners.rows.run_episodes`, the control step of
  `suite.control_step`); `timing` (if given) gets `group.timing`'s counts and 'host_s', the
  wall time outside the device's physics, copies and kernels."""
  if step_logic == 'auto':  # An uncertain world's stages run on the host.
    step_logic = ('device' if group.spacecraft.orbit.model in DeviceSpacecraft.MODELS
                  and group.control.world is None else 'host')
  if step_logic == 'device':
    if group.device_propulsion is None:  # Else set by an earlier call.
      group.use_device_propulsion()
      if group.use_device_logic():
        group.use_device_control()
    # The host's copy of the state after each step: for a policy, or a tracker on the host.
    reads = policy is not None or not isinstance(group.control, warp_tracking.DeviceControlStep)
    if reads and not group.host_reads_state:
      group.download_state()  # Worlds a caller started are on the device only.
    group.host_reads_state = reads
  else:
    group.use_host_logic()
  counted = sum(group.timing[name] for name in _DEVICE_TIMES)
  wall = time.perf_counter()
  try:
    yield from run_episodes(group, lambda: members.popleft() if members else None, policy)
  finally:
    if timing is not None:
      device_s = sum(group.timing[name] for name in _DEVICE_TIMES) - counted
      timing['host_s'] = timing.get('host_s', 0.0) + time.perf_counter() - wall - device_s
      for name, value in group.timing.items():
        timing[name] = timing.get(name, 0) + value


_DEVICE_TIMES = ('physics_s', 'transfer_s', 'device_logic_s')


# The same piece of the step logic as Warp kernels. --------------------------------------
#
# `DeviceSpacecraft` computes what the step path computes around a step
# (`SpacecraftModel.apply_forces`: thrust clipping, orbital force into `xfrc_applied`;
# `spend_propellant`: propellant, the satellites' masses) on the device, from the device's
# state: per step only the commands (none with the tracker on the device) and the clock go
# up (the orbit is solved per world on the device), and the thrust and propellant come down
# for the host's capture logic and metrics. tests/runners/test_warp.py holds
# the kernels equal to those host functions. Propellant is float64 on the device too (a
# float32 tank of 26 kg would lose about 1 % of each 0.16 g step to rounding).
# benchmarks/gpu.py times it against the host numpy path (section 5; the README has the
# measured comparison); `run`'s step_logic='auto' picks the kernels where they exist.

_KERNELS = None


def _kernels():
  """Builds the kernels once (Warp needs the module imported)."""
  global _KERNELS  # pylint: disable=global-statement
  if _KERNELS is None:
    wp, _ = _modules()
    _KERNELS = dict(clip=_clip_kernel(wp), forces=_forces_kernel(wp), spend=_spend_kernel(wp))
  return _KERNELS


def _clip_kernel(wp):
  """Thrust clipped to the limit and to the propellant left (`propulsion.clip_thrust`)."""
  f64 = wp.float64

  @wp.kernel
  def clip(limit: f64, isp_g0: f64, dt: f64, active: wp.array(dtype=int),
           command: wp.array2d(dtype=wp.vec3d), propellant: wp.array2d(dtype=f64),
           thrust: wp.array2d(dtype=wp.vec3d)):
    w, s = wp.tid()
    c = command[w, s]
    norm = wp.length(c)
    deliverable = wp.max(propellant[w, s], f64(0.0)) * isp_g0 / dt
    allowed = wp.min(limit, deliverable)
    scale = f64(1.0)
    if wp.isinf(norm):  # |F|^2 overflowed: the direction of the command scaled down first.
      biggest = wp.max(wp.max(wp.abs(c[0]), wp.abs(c[1])), wp.abs(c[2]))
      c = c / biggest
      norm = wp.length(c)
    if norm > allowed:
      scale = allowed / norm
    if active[w] == 0:
      scale = f64(0.0)
    thrust[w, s] = c * scale

  return clip


def _forces_kernel(wp):
  """Orbital force plus thrust into `xfrc_applied` (`SpacecraftModel.forces`), the reference
  orbit solved per world on the device (`warp_kernels`' `reference`, `acceleration`)."""
  f64 = wp.float64
  acceleration = warp_kernels.build()['acceleration']

  @wp.kernel
  def forces(orbit: wp.array(dtype=f64), active: wp.array(dtype=int),
             reference: wp.array(dtype=wp.vec3d),
             qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float),
             body_mass: wp.array2d(dtype=float),
             qpos_adr: wp.array(dtype=wp.vec3i), qvel_adr: wp.array(dtype=wp.vec3i),
             offsets: wp.array(dtype=wp.vec3d), member_ids: wp.array(dtype=int),
             member_start: wp.array(dtype=int), member_end: wp.array(dtype=int),
             body_ids: wp.array(dtype=int), corner_of: wp.array(dtype=int),
             thrust: wp.array2d(dtype=wp.vec3d),
             xfrc: wp.array2d(dtype=wp.spatial_vector)):
    w, p = wp.tid()
    if active[w] == 0:  # Held: no force (as the runner's host path).
      xfrc[w, body_ids[p]] = wp.spatial_vector(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
      return
    qa = qpos_adr[p]
    va = qvel_adr[p]
    o = offsets[p]
    x = wp.vec3d(f64(qpos[w, qa[0]]) + o[0], f64(qpos[w, qa[1]]) + o[1],
                 f64(qpos[w, qa[2]]) + o[2])
    v = wp.vec3d(f64(qvel[w, va[0]]), f64(qvel[w, va[1]]), f64(qvel[w, va[2]]))
    mass = f64(0.0)
    row = w % body_mass.shape[0]
    for k in range(member_start[p], member_end[p]):
      mass += f64(body_mass[row, member_ids[k]])
    f = mass * acceleration(orbit, reference[w], x, v)
    c = corner_of[p]
    if c >= 0:
      f = f + thrust[w, c]
    xfrc[w, body_ids[p]] = wp.spatial_vector(float(f[0]), float(f[1]), float(f[2]),
                                             0.0, 0.0, 0.0)

  return forces


def _spend_kernel(wp):
  """Propellant spent and the satellites' masses written (`spend_propellant`)."""
  f64 = wp.float64

  @wp.kernel
  def spend(dt: f64, isp_g0: f64, m0: f64, p0: f64, inertia_per_kg: wp.vec3d,
            satellite_ids: wp.array(dtype=int), active: wp.array(dtype=int),
            thrust: wp.array2d(dtype=wp.vec3d), propellant: wp.array2d(dtype=f64),
            body_mass: wp.array2d(dtype=float), body_inertia: wp.array2d(dtype=wp.vec3)):
    w, s = wp.tid()
    if active[w] != 0:
      propellant[w, s] = wp.max(propellant[w, s] - wp.length(thrust[w, s]) * dt / isp_g0,
                                f64(0.0))
    m = m0 - (p0 - propellant[w, s])
    body_mass[w, satellite_ids[s]] = float(m)
    body_inertia[w, satellite_ids[s]] = wp.vec3(float(m * inertia_per_kg[0]),
                                                float(m * inertia_per_kg[1]),
                                                float(m * inertia_per_kg[2]))

  return spend


class DeviceSpacecraft:
  """`SpacecraftModel.apply_forces` and `spend_propellant` for a `WarpGroup`'s worlds, on
  device (worlds not in `rows` get no force: they are held, as on the runner's host path):
  the propulsion of the group's `PhysicsStep` (`physics.dynamics.HostPropulsion`'s twin)
  once `WarpGroup.use_device_propulsion` is called.

  `before_step(command, rows)` runs before `mujoco_warp.step` (clips, writes the forces to
  `xfrc_applied`) and `after_step()` after it (spends propellant, writes the masses);
  `thrust_numpy()` / `propellant_numpy()` bring them to the host. The orbital force stays
  on the device (the host's `PhysicsStep.orbital` reads zero).
  """

  MODELS = warp_kernels.ORBIT_MODELS  # The models with a kernel.

  def __init__(self, group: WarpGroup):
    from debris_suite import constants  # pylint: disable=import-outside-toplevel
    self.group = group
    self.host_masses = True  # The host's masses from the propellant at every step.
    spacecraft = group.spacecraft
    if spacecraft.orbit.model not in self.MODELS:
      raise NotImplementedError(f'orbit model {spacecraft.orbit.model!r} has no Warp kernel')
    wp = self.wp = group.wp
    self.kernels = _kernels()
    self.launches = warp_kernels.RecordedLaunches(wp)
    index, satellite = spacecraft.index, spacecraft.satellite
    npoint = len(index.body_ids)
    self.npoint = npoint
    corner_of = np.full(npoint, -1)
    corner_of[spacecraft.corner_rows] = np.arange(4)
    ends = np.append(index.member_starts[1:], len(index.member_body_ids))
    with wp.ScopedDevice(group.device):
      ints = lambda a: wp.array(np.asarray(a, np.int32), dtype=int)  # noqa: E731
      self.qpos_adr = wp.array(index.qpos_addresses.astype(np.int32), dtype=wp.vec3i)
      self.qvel_adr = wp.array(index.qvel_addresses.astype(np.int32), dtype=wp.vec3i)
      self.offsets = wp.array(index.position_offsets_m, dtype=wp.vec3d)
      self.member_ids, self.member_start = ints(index.member_body_ids), ints(index.member_starts)
      self.member_end, self.body_ids = ints(ends), ints(index.body_ids)
      self.corner_of = ints(corner_of)
      self.satellite_ids = ints(group.dynamics.satellite_ids)
      self.command = wp.zeros((group.nworld, 4), dtype=wp.vec3d)
      self.thrust = wp.zeros((group.nworld, 4), dtype=wp.vec3d)
      self.propellant = wp.array(group.propellant, dtype=wp.float64)
      self.orbit = wp.array(warp_kernels.orbit_constants(spacecraft.orbit), dtype=wp.float64)
      self.time = wp.zeros(group.nworld, dtype=wp.float64)
      self.reference = wp.zeros(group.nworld, dtype=wp.vec3d)  # (fdot, fddot, mu / r^3)
      self.bad = wp.zeros(group.nworld, dtype=int)
      self.active = wp.zeros(group.nworld, dtype=int)
    self.model = self.MODELS[spacecraft.orbit.model]
    self.limit = float(satellite.thrust_limit_n)
    self.isp_g0 = float(satellite.specific_impulse_s) * constants.STANDARD_GRAVITY_M_S2
    self.dt = float(spacecraft.timestep_s)
    self.m0, self.p0 = float(satellite.mass_kg), float(satellite.propellant_kg)
    self.inertia_per_kg = wp.vec3d(*spacecraft.inertia_per_kg)
    self._zeros_thrust = np.zeros((group.nworld, 4, 3))
    self._zeros_force = np.zeros((group.nworld, npoint, 3))

  def load(self, propellant_kg: np.ndarray) -> None:
    """Sets the device's propellant (after episode starts)."""
    self.propellant.assign(propellant_kg)

  def before_step(self, command_n: np.ndarray, rows: np.ndarray) -> None:
    wp, group, k = self.wp, self.group, self.kernels
    nworld = group.nworld
    with wp.ScopedDevice(group.device):
      if command_n is not None:  # None: `DeviceTracker` wrote them on the device.
        self.command.assign(command_n)
      self.active.assign(rows.astype(np.int32))
      self.time.assign(group.time)
      launches = self.launches
      launches.launch(warp_kernels.build()['references'], nworld,
                      [self.orbit, self.time, self.reference])
      launches.launch(k['clip'], (nworld, 4), [
          self.limit, self.isp_g0, self.dt, self.active, self.command, self.propellant,
          self.thrust])
      data, model = group.mjw_data, group.mjw_model
      launches.launch(k['forces'], (nworld, self.npoint), [
          self.orbit, self.active, self.reference, data.qpos, data.qvel, model.body_mass,
          self.qpos_adr, self.qvel_adr, self.offsets, self.member_ids, self.member_start,
          self.member_end, self.body_ids, self.corner_of, self.thrust, data.xfrc_applied])

  def after_step(self) -> None:
    wp, group = self.wp, self.group
    with wp.ScopedDevice(group.device):
      self.launches.launch(self.kernels['spend'], (group.nworld, 4), [
          self.dt, self.isp_g0, self.m0, self.p0, self.inertia_per_kg, self.satellite_ids,
          self.active, self.thrust, self.propellant, group.mjw_model.body_mass,
          group.mjw_model.body_inertia])

  # The propulsion interface of `physics.dynamics.PhysicsStep`.

  def before(self, stepper, command_n, propellant_kg, time_s, rows=None):
    """`before_step` (the device holds the propellant; `time_s` is the group's clock;
    `command_n` None: the commands are on the device already)."""
    tick = time.perf_counter()
    self.before_step(command_n, np.ones(self.group.nworld, bool) if rows is None else rows)
    self.group.timing['device_logic_s'] += time.perf_counter() - tick
    return self._zeros_thrust, self._zeros_force, self._zeros_force

  def after(self, stepper, propellant_kg, thrust_n, total_n, rows=None):
    """`after_step`; the thrust and propellant down, the host's masses from them. The force
    checked for health is the thrust: the orbital force came from the state checked finite
    after the last step."""
    tick = time.perf_counter()
    self.after_step()
    thrust, propellant = self.thrust_numpy(), self.propellant_numpy()
    self.group.timing['device_logic_s'] += time.perf_counter() - tick
    if self.host_masses:  # Else written where worlds start, from the propellant.
      self.group.spacecraft.write_masses(propellant, stepper.body_mass, stepper.body_inertia)
    return propellant, thrust, thrust

  def step_causes(self, qpos, qvel, time_s, time_before_s, timestep_s, force_n=None,
                  warnings_before=None, warnings_after=None) -> np.ndarray:
    """`health.step_causes` with its rules on the device's state: a non-finite state or
    applied force (`warp_kernels`' `health` kernel, on `qpos`, `qvel` and `xfrc_applied`),
    and the host's clock; the host's arrays `qpos`, `qvel`, `force_n` are not read, and
    MuJoCo Warp keeps no warning counters. The same causes, in the same order."""
    del qpos, qvel, force_n, warnings_before, warnings_after
    wp, group = self.wp, self.group
    data = group.mjw_data
    with wp.ScopedDevice(group.device):
      self.launches.launch(warp_kernels.build()['health'], group.nworld,
                           [data.qpos, data.qvel, data.xfrc_applied, self.bad])
      bad = self.bad.numpy()
    clock_back = np.asarray(time_s) < np.asarray(time_before_s) + 0.5 * timestep_s
    causes = np.full(len(bad), '', dtype=object)
    if clock_back.any():
      causes[clock_back] = health.CLOCK_WENT_BACK
    if bad.any():
      causes[bad == 2] = health.NON_FINITE_FORCE
      causes[bad == 1] = health.NON_FINITE_STATE
    return causes

  def thrust_numpy(self) -> np.ndarray:
    return self.thrust.numpy().copy()

  def propellant_numpy(self) -> np.ndarray:
    return self.propellant.numpy().copy()
