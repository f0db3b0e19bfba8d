"""Command line.

  debris-suite scene ...   build the capture scene and step it open loop (physics check)
  debris-suite parameters  every task parameter: flag, unit, default, bound, meaning
  debris-suite run TASK .. one episode of a registered task with the paper's controller
  debris-suite render TASK ... --out FILE.mp4   the same episode as an offscreen video
  debris-suite view TASK ...                    the same in MuJoCo's interactive viewer
  debris-suite evaluate tasks/P.toml --out results/P [--backend ray|warp]   a protocol sweep
  debris-suite report results/P                 table and figures from a results folder
  debris-suite export results/P --format jsonl|csv   the store as a flat table
  debris-suite import results/P [--from FILE]   an exported or older episodes.jsonl -> store
  debris-suite compare results/B --base results/A [--replicate R]   two runs, cell by cell
  debris-suite reproduce results/P              rerun a sample of its episodes, bit for bit

Bad input (a parameter, a path, an option) exits with status 2 and one line naming it;
a failure of the user's own agent is named in one line too (status 2), any other error in
one line with status 1, and an interrupted command says so in one line (status 130 for
Ctrl-C, 143 for SIGTERM; `evaluate` says how many episodes are kept and how to resume).
`--debug` shows the full traceback instead. Nothing is written over an existing file unless
`--force` is given, and never over a results store's own files.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import shlex
import signal
import sys

import numpy as np

from debris_suite import limits
from debris_suite.checks import open_loop
from debris_suite.entities.net import MATERIALS, NetSettings
from debris_suite.physics import health
from debris_suite.physics.orbit import MODELS, OrbitSettings
from debris_suite.suite.guidance import PRESETS as GUIDANCE_PRESETS
from debris_suite.suite.scene import PhysicsSettings, SceneSettings


def _scene_command(args) -> int:
  from debris_suite import limits
  limits.require_time_limit('--duration', args.duration)
  parts = {}
  for flag, value, names, build in (
      ('--nodes', args.nodes, ('net.rows', 'net.columns'), lambda: NetSettings(
          rows=args.nodes, columns=args.nodes, material=args.net,
          self_collision=not args.no_self_collision)),
      ('--orbit', args.orbit, ('orbit.model',), lambda: OrbitSettings(model=args.orbit)),
      ('--timestep', args.timestep, ('physics.timestep_s',),
       lambda: PhysicsSettings(timestep_s=args.timestep))):
    try:
      parts[flag] = build()
    except ValueError as error:  # Named by the flag typed, not the settings field.
      text = _in_flags(str(error), {flag: names})
      raise ValueError(text if flag in text else f'{flag} {_typed(value)}: {text}') from None
  settings = SceneSettings(net=parts['--nodes'], orbit=parts['--orbit'],
                           physics=parts['--timestep'])
  summary = open_loop.run(settings, duration_s=args.duration, pattern=args.pattern)
  contact = ('never' if summary.first_contact_s is None
             else f'at t = {summary.first_contact_s:.2f} s')
  np.set_printoptions(precision=4, suppress=True)
  print(f'scene: {args.nodes}x{args.nodes} net, material {args.net}, orbit {args.orbit}, '
        f'pattern {args.pattern}, dt {args.timestep * 1e3:g} ms')
  print(f'simulated {summary.simulated_s:.1f} s in {summary.wall_s:.2f} s wall '
        f'({summary.steps_per_second:.0f} steps/s)')
  print(f'net-Envisat contact: {contact}; most contacts in a step: {summary.max_contacts}')
  print(f'propellant used per satellite: {summary.propellant_used_kg} kg; '
        f'masses now {summary.satellite_masses_kg} kg')
  print(f'largest edge strain: {summary.max_edge_strain:.4f}')
  print(f'Envisat moved to {summary.envisat_displacement_m} m; '
        f'net centre at {np.asarray(summary.net_centre_m)} m')
  return 0


# The episode commands' flags: every short-named parameter of the table
# (`suite.parameter_table`) with a scalar value is `--` + its name, dashed
# (`--start-distance-m`), unless it has one of these shorter ones. A boolean whose flag
# starts with `--no-` turns its default over; any other boolean is `--NAME/--no-NAME`.
SHORT_FLAGS = {'time_limit_s': '--time-limit', 'spin_deg_s': '--spin', 'alpha_deg': '--alpha',
               'beta_deg': '--beta', 'run_state_machine': '--no-state-machine'}


def flag_of(row) -> str | None:
  """A parameter's flag on the episode commands; None for a dotted or tuple-valued one
  (`--set KEY=VALUE` sets those)."""
  if '.' in row.name or not any(t in (int, float, str, bool) for t in row.types):
    return None
  return SHORT_FLAGS.get(row.name, '--' + row.name.replace('_', '-'))


def _episode_rows() -> tuple:
  """The parameter table's rows that have an episode-command flag (`flag_of`)."""
  from debris_suite.suite import parameters
  return tuple(row for row in parameters.table() if flag_of(row))


def _message_names(row) -> tuple:
  """The names a parameter's errors may use for it: its dotted field(s), or its name."""
  return row.sets or (row.dotted or row.name,)


def _in_flags(text: str, names: dict) -> str:
  """`text` with each parameter or field name replaced by the flag the user typed.

  Args:
    text: An error message.
    names: Flag -> the names its parameter goes by in messages.
  """
  pairs = sorted(((name, flag) for flag, aliases in names.items() for name in aliases),
                 key=lambda pair: -len(pair[0]))
  for name, flag in pairs:
    text = re.sub(rf'(?<![\w.\-]){re.escape(name)}(?![\w.])', flag, text)
  return ' '.join(text.split())


def _listed(names: list) -> str:
  return names[0] if len(names) == 1 else f'{", ".join(names[:-1])} and {names[-1]}'


def _set_value(text: str):
  """A `--set` value: JSON (numbers, true/false, lists), else the text as a string."""
  try:
    return json.loads(text)
  except ValueError:
    return text


def _flag_params(args) -> dict:
  """The parameters an episode command's flags give (those the user typed), `--set KEY=VALUE`
  pairs after them.

  Raises:
    ValueError: For a `--set` without `=`.
  """
  params = {row.name: getattr(args, row.name) for row in _episode_rows()
            if getattr(args, row.name) is not None}
  for pair in args.set or ():
    key, equals, value = pair.partition('=')
    if not equals or not key:
      raise ValueError(f'--set takes KEY=VALUE (e.g. net.side_length_m=14), got {pair!r}')
    params[key.strip()] = _set_value(value.strip())
  return params


def check_flags(task: str, params: dict) -> None:
  """Raises ValueError naming the flag (`--nodes`, `--spin`, ...) of the first bad value,
  its bound, and for a flag the task does not take, the tasks that do."""
  from debris_suite.suite import parameters
  rows = {row.name: row for row in _episode_rows()}
  for key, value in params.items():
    if key not in rows:  # A `--set` key: the message names it as typed.
      continue
    flag = flag_of(rows[key])
    if task not in rows[key].tasks:
      own = [flag_of(row) for row in rows.values() if row.tasks == (task,)]
      takes = f' ({task} takes {_listed(own)})' if own else ''
      raise ValueError(f'{flag} is for {" and ".join(rows[key].tasks)}, not {task}; drop it'
                       f'{takes}')
    try:
      parameters.settings_for(task, {key: value})
    except ValueError as error:
      text = _in_flags(str(error), {flag: _message_names(rows[key])})
      raise ValueError(text if flag in text else f'{flag} {_typed(value)}: {text}') from None
  try:
    parameters.settings_for(task, params)
  except ValueError as error:
    raise ValueError(_in_flags(str(error), {flag_of(rows[k]): _message_names(rows[k])
                                            for k in params if k in rows})) from None


def _typed(value) -> str:
  return f'{value:g}' if isinstance(value, float) else str(value)


def _load(args):
  """The environment and agent an episode command's arguments describe."""
  import debris_suite  # The registry; imported here so `scene` stays light.
  params = _flag_params(args)
  check_flags(args.task, params)  # Errors name the flags, before anything is built.
  env = debris_suite.load(args.task, seed=args.seed, **params)
  return env, debris_suite.make_agent(env), params


# Printed precision per unit suffix of a metric's key: what the number means, not float noise.
_DIGITS = (('_m2', 1), ('_kg', 3), ('_s', 2), ('_n', 2), ('_m', 3), ('_mm', 2), ('_pct', 3))
_UNITS = {'_m2': 'm^2', '_kg': 'kg', '_s': 's', '_n': 'N', '_m': 'm', '_mm': 'mm', '_pct': '%'}


def _rounded(key: str, value):
  """`value` rounded to the precision its unit (the key's suffix) means, as text."""
  for suffix, digits in _DIGITS:
    if key.endswith(suffix):
      if isinstance(value, (list, tuple)):
        return '[' + ', '.join(f'{v:.{digits}f}' for v in value) + f'] {_UNITS[suffix]}'
      if isinstance(value, float):
        return f'{value:.{digits}f} {_UNITS[suffix]}'
  return str(value)


def end_reason(metrics: dict, steps: int, task_settings) -> str:
  """Why an episode ended, in words, for display (not stored; records are unchanged).

  Args:
    metrics: The episode's metrics (`EpisodeMetrics.to_record()`).
    steps: Control steps taken.
    task_settings: The task's `TaskSettings` (its control step and time limit).
  """
  from debris_suite.suite import parameters
  if metrics['captured']:
    return 'captured'
  control_timestep_s = task_settings.control_timestep_s
  if steps * control_timestep_s >= parameters.episode_time_limit(task_settings):
    return (f'time limit {task_settings.time_limit_s:g} s reached without capture (phase '
            f'{metrics["phase"]}, {metrics["retries"]} retries, first contact '
            + ('never' if metrics['first_contact_s'] is None
               else f'at {metrics["first_contact_s"]:.2f} s') + ')')
  return f'stopped after {steps * control_timestep_s:.2f} s, before the time limit'


def format_metrics(metrics: dict) -> list:
  """One `key: value unit` line per metric, rounded to meaningful precision."""
  return [f'{key}: {_rounded(key, value)}' for key, value in metrics.items()]


def _print_result(args, params, result, env):
  print(f'{args.task} {params} seed {args.seed}: {result.steps} steps in {result.wall_s:.1f} s '
        f'wall ({result.steps / result.wall_s:.0f} steps/s)')
  reason = end_reason(result.metrics, result.steps, env.task.settings)
  for line in [f'end_reason: {reason}'] + format_metrics(result.metrics):
    print(f'  {line}')


def _run_command(args) -> int:
  from debris_suite.runners.episode import run_episode
  if args.record is not None:
    from debris_suite.evaluation import files
    files.check_new_file(args.record, args.force, key='record')  # Before any work.
  env, agent, params = _load(args)
  result = run_episode(env, agent)
  _print_result(args, params, result, env)
  if args.record is not None:
    _write_record(args, params, result, env)
  return 0


def _write_record(args, params, result, env) -> None:
  """The episode's record, as the results store keeps it, in one JSON file."""
  import json
  from debris_suite.evaluation import files, results
  from debris_suite.runners.rows import EpisodeOutcome
  from debris_suite.runners.spec import EpisodeSpec
  from debris_suite.suite import composer_task, parameters
  settings, scene = env.task.settings, env.task.scene.settings
  steps = result.steps * composer_task.physics_steps_per_control_step(  # Physics steps.
      settings.control_timestep_s, scene.physics.timestep_s)
  spec = EpisodeSpec.make(args.task, seed=args.seed,
                          **parameters.canonical_params(args.task, params))
  record = results.record_of(EpisodeOutcome(spec, 'done', result.metrics, steps))
  files.write_file(args.record, lambda handle: handle.write(json.dumps(record, indent=1)
                                                            + '\n'), args.force, key='record')
  print(f'wrote its record to {args.record}')


def _render_command(args) -> int:
  from debris_suite.render import video
  video.check_output(args.out, args.width, args.height, args.fps,  # Before any work.
                     frame_stride=args.frame_stride, force=args.force)
  video.check_backend()
  env, agent, params = _load(args)
  result = video.render_episode(env, agent, args.out, width=args.width, height=args.height,
                                fps=args.fps, camera=args.camera,
                                frame_stride=args.frame_stride, force=args.force)
  _print_result(args, params, result, env)
  print(f'wrote {args.out} and its poster frame {pathlib.Path(args.out).with_suffix(".png")}')
  return 0


def _view_command(args) -> int:
  from debris_suite.render import viewer
  if not viewer.has_display():  # Say so before building anything.
    print(viewer.NO_DISPLAY_MESSAGE, file=sys.stderr)
    return 1
  env, agent, _ = _load(args)
  return viewer.view(env, agent)


def _evaluate_command(args) -> int:
  from debris_suite.evaluation import protocol, report, sweep
  sweep.check_options(args.backend, args.address, args.nsim, args.threads, args.chunk)
  loaded = protocol.load(args.protocol)
  if args.guidance is not None:
    loaded = loaded.with_guidance(args.guidance)
  out = pathlib.Path(args.out or pathlib.Path('results') / loaded.name)
  if args.new_folder:
    out = sweep.next_free_folder(out)
  agent = None
  if args.agent is not None:
    from debris_suite.runners import user_agent
    agent = user_agent.resolve(args.agent)  # Before any work: a bad name is one line.
  resume = shlex.join(_resume_command(args, out))
  try:
    records = sweep.evaluate(loaded, out, backend=args.backend, address=args.address,
                             nsim=args.nsim, nthread=args.threads, chunk_size=args.chunk,
                             agent=agent)
  except sweep.Interrupted as stop:
    what = 'interrupted (Ctrl-C)' if stop.signal_name == 'SIGINT' else 'terminated (SIGTERM)'
    if stop.kept:
      line = (f'{what}: {stop.kept} of {stop.total} episodes are kept in {out} '
              f'({stop.new} from this run), each complete; resume with: {resume}')
    else:
      line = (f'{what} before any episode finished: nothing was kept' +
              (f' ({out} removed again)' if stop.removed else '') + f'; run again with: {resume}')
    print(f'debris-suite: {line}', file=sys.stderr)
    return 130 if stop.signal_name == 'SIGINT' else 143
  except KeyboardInterrupt as error:  # Before the run began: expanding it, opening the store.
    terminated = isinstance(error, sweep.Terminated)
    print(f'debris-suite: {"terminated (SIGTERM)" if terminated else "interrupted (Ctrl-C)"} '
          f'before the run began: it wrote nothing; run again with: {resume}',
          file=sys.stderr)
    return 143 if terminated else 130
  try:
    name = agent.name if agent is not None else None
    _record_a_trajectory([r for r in records if r['params'].get('agent') == name], out, agent)
    print(report.write_report(out))
  except BaseException as caught:  # pylint: disable=broad-except  (an interruption, wrapped or not)
    error = interruption(caught)
    if error is None:
      raise
    what = ('terminated (SIGTERM)' if isinstance(error, sweep.Terminated) else
            'interrupted (Ctrl-C)')
    print(f'debris-suite: {what} after the run: all {len(records)} episodes are in {out}; '
          f'report them with: {shlex.join(["debris-suite", "report", str(out)])}',
          file=sys.stderr)
    return 143 if isinstance(error, sweep.Terminated) else 130
  print(f'results and figures in {out}')
  return 0


# `evaluate`'s flags with a default: the parser's defaults, which a resume command leaves out.
EVALUATE_DEFAULTS = {'backend': 'local', 'nsim': 32, 'threads': 0, 'chunk': 16}


def _resume_command(args, out) -> list:
  """The evaluate command that goes on where this one stops (the folder made explicit)."""
  command = ['debris-suite', 'evaluate', str(args.protocol), '--out', str(out)]
  for name in ('guidance', 'agent', 'backend', 'address', 'nsim', 'threads', 'chunk'):
    value = getattr(args, name)
    if value != EVALUATE_DEFAULTS.get(name):
      command += [f'--{name}', str(value)]
  return command


def _record_a_trajectory(records, out, agent=None, tries: int = 3) -> None:
  """Records one episode's trajectory for the report: a capture if any, else a finished one.

  An episode that diverges through the composer environment is reported on one line and the
  next candidate is tried; the report is written either way.
  """
  from debris_suite.evaluation import report
  if (out / 'trajectory.npz').exists():
    return
  candidates = sorted((r for r in records if r['status'] == 'done'),
                      key=lambda r: not r['metrics']['captured'])
  for record in candidates[:tries]:
    try:
      report.record_trajectory(record['task'], record['params'], record['seed'],
                               out / 'trajectory.npz', agent=agent)
      what = ('a captured episode' if record['metrics']['captured'] else
              'a non-captured episode (none of this run was captured)')
      print(f'recorded the trajectory of {what}, {record["id"]}, in {out / "trajectory.npz"} '
            f'(figure: trajectory.png)')
      return
    except health.SimulationDivergedError as error:
      print(f'debris-suite: no trajectory from {record["id"]}: {error}', file=sys.stderr)


def _export_command(args) -> int:
  from debris_suite.evaluation import transfer
  path = pathlib.Path(args.out or pathlib.Path(args.folder) / f'episodes.{args.format}')
  count = transfer.export(args.folder, path, args.format, force=args.force)
  print(f'wrote {count} episodes to {path}')
  return 0


def _import_command(args) -> int:
  from debris_suite.evaluation import results, transfer
  counts = transfer.import_jsonl(args.folder, args.source)
  print(f'{results.db_path(args.folder)}: imported {counts["imported"]} of {counts["read"]} '
        f'records ({counts["already_there"]} already there, {counts["renamed_ids"]} ids made '
        f'canonical' + (', 1 cut-short last line skipped' if counts['torn_tail'] else '') + ')')
  return 0


def _reproduce_command(args) -> int:
  from debris_suite.evaluation import reproduce, results
  for flag, value in (('--captures', args.captures), ('--failures', args.failures),
                      ('--threads', args.threads)):
    if value < 0 or value > limits.MAX_EPISODES:  # Before any record is read.
      raise ValueError(f'{flag} must be an integer in [0, {limits.MAX_EPISODES}], got {value}')
  if args.captures == args.failures == 0:
    raise ValueError('--captures and --failures are both 0: nothing would be rerun')
  records = results.read(args.folder)
  if not records:
    raise ValueError(f'no results in {args.folder}')
  chosen = reproduce.sample(records, args.captures, args.failures)
  print(f'{args.folder}: rerunning {len(chosen)} of {len(records)} episodes (per configuration '
        f'the first {args.captures} captures and {args.failures} failures); '
        f'{reproduce.version_note(chosen)}')
  for line in reproduce.arithmetic_notes(chosen):
    print(f'  arithmetic: {line}')
  for record in chosen:
    changed = reproduce.check_settings(record)
    if changed:
      print(f'  {record["id"]}: its parameters now mean other settings: {"; ".join(changed)}')
  identical = 0
  for rerun in reproduce.rerun(chosen, nthread=args.threads):
    identical += rerun.identical
    print(f'  {"identical" if rerun.identical else "DIFFERS  "} {rerun.record["id"]}'
          f'{"" if rerun.identical else ": " + rerun.difference()}')
  print(f'{identical} of {len(chosen)} episodes rerun bit for bit')
  return 0 if identical == len(chosen) else 1


def _compare_command(args) -> int:
  from debris_suite.evaluation import compare, files, results
  if args.out:  # Before the work: a file it may not write is refused at once.
    files.check_new_file(args.out, args.force, refused_names=results.STORE_FILES)
  text = compare.compare(args.other, args.base, args.replicate, show_unchanged=args.unchanged)
  print(text)
  if args.out:
    files.write_file(args.out, lambda handle: handle.write(text + '\n'), args.force,
                     refused_names=results.STORE_FILES)
  return 0


def _report_command(args) -> int:
  from debris_suite.evaluation import report
  text, notes = report.write(args.folder, args.out)
  print(text)
  for note in notes:
    print(f'debris-suite: {in_flags(note)}', file=sys.stderr)
  if notes:
    return 0
  folder = pathlib.Path(args.folder)
  written = pathlib.Path(args.out) if args.out else folder
  if (folder / 'trajectory.npz').exists():
    print(f'rebuilt {written / "trajectory.png"} from {folder / "trajectory.npz"}')
  elif (folder / 'trajectory.png').exists() and not args.out:
    print(f'{folder / "trajectory.png"} kept as it is: no trajectory.npz to rebuild it from '
          f'(evaluate records one)')
  if args.out:
    print(f'summary.md and figures in {written}')
  return 0


def _flag_help(row, every: tuple) -> str:
  """A flag's help: its description's first sentence, the tasks that take it when not
  every one does, and its default (`-h` adds none of its own: the default is the task's)."""
  text = row.doc.split('. ')[0].rstrip('.')
  text = text[:1].lower() + text[1:]
  where = '' if row.tasks == every else f'{" and ".join(row.tasks)}: '
  bound = f'; {row.bound_text}' if row.bound_text and row.choices is None else ''
  shown = row.default
  if row.types == (bool,):
    return f'{where}{text} (default: {shown})'
  return (f'{where}{text}{bound}' + (
      f' (default: {shown:g})' if isinstance(shown, float) else
      f' (default: {shown})' if shown is not None else ''))


def _add_episode_arguments(parser) -> None:
  from debris_suite.suite import parameters, registry  # The registered names and defaults.
  parser.add_argument('task', choices=tuple(registry.SUITE), help='a registered task')
  every = tuple(parameters.START_KINDS)
  for row in _episode_rows():
    flag = flag_of(row)
    if row.types == (bool,):
      if flag.startswith('--no-'):  # A switch: its flag turns the default over.
        parser.add_argument(flag, dest=row.name, action='store_const',
                            const=not row.default, help=_flag_help(row, every))
      else:
        parser.add_argument(flag, dest=row.name, action=argparse.BooleanOptionalAction,
                            default=None, help=_flag_help(row, every))
      continue
    kind = next((t for t in row.types if t in (int, float, str)), str)
    parser.add_argument(flag, dest=row.name, type=kind, choices=row.choices,
                        help=_flag_help(row, every))
  parser.add_argument('--set', action='append', metavar='KEY=VALUE',
                      help='any parameter, dotted ones included (net.side_length_m=14, '
                           'pid.kd=0.2, start_direction=[0,0,1]; `debris-suite parameters` '
                           'lists them); VALUE is read as JSON, else as text')
  parser.add_argument('--seed', type=int, default=0, help='episode seed')


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
  """Keeps the description's lines and shows every option's default.

  Options left to the task (default None) name the task's default in their own help.
  """

  def _get_help_string(self, action):
    if any(action.default is skip for skip in (None, False, argparse.SUPPRESS)):
      return action.help
    return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
  """argparse with its errors on one line (no usage block), exit status 2."""

  def error(self, message):
    self.exit(2, f'{self.prog}: error: {" ".join(message.split())} (see {self.prog} -h)\n')


def _add_scene_parser(commands) -> None:
  """`scene`: its defaults are the settings dataclasses' own."""
  net, orbit, physics = NetSettings(), OrbitSettings(), PhysicsSettings()
  scene = commands.add_parser('scene', help='build the capture scene and step it open loop')
  scene.add_argument('--net', choices=MATERIALS, default=net.material,
                     help='net material (the flag `run` and `evaluate` take too)')
  scene.add_argument('--nodes', type=int, default=net.rows, help='nodes per side of the net')
  scene.add_argument('--orbit', choices=MODELS, default=orbit.model)
  scene.add_argument('--pattern', choices=open_loop.PATTERNS, default='wrap')
  scene.add_argument('--duration', type=float, default=60.0, help='simulated seconds')
  scene.add_argument('--timestep', type=float, default=physics.timestep_s,
                     help='physics step, s')
  scene.add_argument('--no-self-collision', action='store_true',
                     help='no contacts between the net\'s own nodes')
  scene.set_defaults(handler=_scene_command)


def _parameters_command(args) -> int:
  del args
  import debris_suite  # noqa: F401  (registers the tasks)
  from debris_suite.suite import parameters
  print(parameters.markdown(flag_of=flag_of))
  return 0


def _add_parameters_parser(commands) -> None:
  """`parameters`: the parameter table, as `docs/parameters.md` has it."""
  listing = commands.add_parser(
      'parameters', help='list every task parameter: flag, unit, default, bound, meaning')
  listing.set_defaults(handler=_parameters_command)


def _add_run_parser(commands) -> None:
  """`run`: one episode, its metrics printed."""
  run = commands.add_parser('run', help='run one episode of a task and print its metrics')
  _add_episode_arguments(run)
  run.add_argument('--record', default=None, metavar='FILE',
                   help="write the episode's record (parameters, resolved settings, versions, "
                        'metrics: what the results store keeps) to this JSON file')
  run.add_argument('--force', action='store_true', help='replace an existing --record file')
  run.set_defaults(handler=_run_command)


def _add_view_parser(commands) -> None:
  """`view`: one episode in MuJoCo's viewer."""
  view = commands.add_parser('view', help="watch an episode in MuJoCo's interactive viewer")
  _add_episode_arguments(view)
  view.set_defaults(handler=_view_command)


def _add_render_parser(commands) -> None:
  """`render`: one episode offscreen to an MP4."""
  render = commands.add_parser('render', help='render one episode offscreen to an MP4')
  _add_episode_arguments(render)
  render.add_argument('--out', required=True, help='video file to write (.mp4)')
  render.add_argument('--width', type=int, default=640, help='frame width, pixels (even)')
  render.add_argument('--height', type=int, default=480, help='frame height, pixels (even)')
  render.add_argument('--fps', type=float, default=25.0,
                      help='frames per second of video; one frame per 1 / fps simulated s')
  render.add_argument('--frame-stride', type=int,
                      help='render one frame every N control steps instead (a faster '
                           'preview: the video plays N / (fps * 0.02 s) times faster than '
                           'real time); rendering runs about 31 steps/s at 640x480 here')
  render.add_argument('--camera', default='overview',
                      help='overview, follow_net or approach')
  render.add_argument('--force', action='store_true',
                      help='replace an existing video (and its poster .png)')
  render.set_defaults(handler=_render_command)


def _add_evaluate_parser(commands) -> None:
  """`evaluate`: a protocol, resumable, on a backend."""
  evaluate = commands.add_parser('evaluate', help='run a protocol (resumable) and report it')
  evaluate.add_argument('protocol', help='a protocol file, e.g. tasks/static_sphere.toml')
  evaluate.add_argument('--out', help='results folder (default results/NAME)')
  evaluate.add_argument('--guidance', choices=tuple(GUIDANCE_PRESETS),
                        help='run the protocol under this guidance preset instead of its own '
                             '(results and ids under NAME_GUIDANCE)')
  evaluate.add_argument('--backend', choices=('local', 'ray', 'warp'),
                        default=EVALUATE_DEFAULTS['backend'])
  evaluate.add_argument('--address', help='Ray cluster address (default: start Ray here)')
  evaluate.add_argument('--nsim', type=int, default=EVALUATE_DEFAULTS['nsim'],
                        help='simulations per batch')
  evaluate.add_argument('--threads', type=int, default=EVALUATE_DEFAULTS['threads'],
                        help='threads in all (0: all CPUs), as up to 4 streams of batches')
  evaluate.add_argument('--chunk', type=int, default=EVALUATE_DEFAULTS['chunk'],
                        help='episodes per Ray task')
  evaluate.add_argument('--agent', metavar='MODULE:FACTORY',
                        help="a user's agent instead of the built-in controllers: a dm_env "
                             'agent factory (env -> TimeStep -> action), run in the composer '
                             'environment, or a batched policy factory (attribute batched = '
                             'True; observation arrays (B, ...) -> (B, 12) N), run on the batch '
                             'runner; e.g. debris_suite.agents.examples:PdPolicy')
  evaluate.add_argument('--new-folder', action='store_true',
                        help='if --out holds results, write to the first free OUT-2, OUT-3, ...')
  evaluate.set_defaults(handler=_evaluate_command)


def _add_store_parsers(commands) -> None:
  """`report`, `export` and `import`: a results store."""
  report = commands.add_parser('report', help='rebuild table and figures from results')
  report.add_argument('folder')
  report.add_argument('--out', help='write summary.md and the figures to this folder instead '
                                    '(default: the results folder; a read-only one is '
                                    'reported without them)')
  report.set_defaults(handler=_report_command)
  export = commands.add_parser('export', help='write a results store as a flat JSONL or CSV')
  export.add_argument('folder')
  export.add_argument('--format', choices=('jsonl', 'csv'), default='jsonl')
  export.add_argument('--out', help='file to write (default FOLDER/episodes.FORMAT); never '
                                    'a store\'s own file')
  export.add_argument('--force', action='store_true', help='replace an existing --out file')
  export.set_defaults(handler=_export_command)
  importer = commands.add_parser('import', help='move an episodes.jsonl into the SQLite store')
  importer.add_argument('folder')
  importer.add_argument('--from', dest='source', help='JSONL file (default FOLDER/episodes.jsonl)')
  importer.set_defaults(handler=_import_command)


def _add_reproduce_parser(commands) -> None:
  """`reproduce`: rerun stored episodes bit for bit."""
  reproducer = commands.add_parser(
      'reproduce', help='rerun a sample of stored episodes from their records, bit for bit')
  reproducer.add_argument('folder', help='a results folder (store or episodes.jsonl)')
  reproducer.add_argument('--captures', type=int, default=1,
                          help='captures per configuration, first in file order (default 1)')
  reproducer.add_argument('--failures', type=int, default=1,
                          help='failures per configuration, first in file order (default 1)')
  reproducer.add_argument('--threads', type=int, default=0, help='threads (0: all CPUs)')
  reproducer.set_defaults(handler=_reproduce_command)


def _add_compare_parser(commands) -> None:
  """`compare`: two runs of the same episodes."""
  comparer = commands.add_parser(
      'compare', help='compare two runs of the same episodes against the chaos band',
      description='Two runs of the same episodes, configuration by configuration: capture\n'
                  'rates with 95 % Wilson intervals, the outcomes that flip, and whether the\n'
                  'runs differ beyond the intervals (and beyond the flips of a replicate of\n'
                  'the base, if given). Episodes are paired by controller, net, start, start\n'
                  'set, spin, alpha, beta and distance.')
  comparer.add_argument('other', help='the run compared: a results folder or an episodes.jsonl')
  comparer.add_argument('--base', required=True, help='the base run (folder or episodes.jsonl)')
  comparer.add_argument('--replicate', help='the base run moved by a replicate shift')
  comparer.add_argument('--out', help='also write the table to this file')
  comparer.add_argument('--force', action='store_true', help='replace an existing --out file')
  comparer.add_argument('--unchanged', action='store_true',
                        help='add how many paired episodes have identical metrics')
  comparer.set_defaults(handler=_compare_command)


def _show_defaults(commands) -> None:
  """Every subcommand takes --debug; an option without help still shows its default."""
  for sub in commands.choices.values():
    sub.add_argument('--debug', action='store_true', default=argparse.SUPPRESS,
                     help='show the full traceback of an error instead of its one line')
    for action in sub._actions:  # pylint: disable=protected-access
      if action.help is None and not any(action.default is skip
                                         for skip in (None, False, argparse.SUPPRESS)):
        action.help = '(default: %(default)s)'

# The commands whose figures depend on the installed versions: they say in one line (on
# stderr) when those differ from the pinned ones that made the committed results.
_SAY_UNPINNED = ('run', 'evaluate', 'reproduce', 'compare')


def main(argv=None) -> int:
  parser = _Parser(prog='debris-suite', description=__doc__, formatter_class=_Formatter)
  parser.add_argument('--debug', action='store_true',
                      help='show the full traceback of an error instead of its one line')
  commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND',
                                   title='commands', parser_class=_Parser)
  add = commands.add_parser
  commands.add_parser = lambda name, **kw: add(name, formatter_class=_Formatter, **kw)
  for add_parsers in (_add_scene_parser, _add_parameters_parser, _add_run_parser,
                      _add_render_parser, _add_view_parser,
                      _add_evaluate_parser, _add_store_parsers, _add_reproduce_parser,
                      _add_compare_parser, _show_defaults):
    add_parsers(commands)
  args = parser.parse_args(argv)
  if args.command in _SAY_UNPINNED:
    from debris_suite.evaluation import provenance
    note = provenance.unpinned_note()
    if note:
      print(f'debris-suite: {in_flags(note)}', file=sys.stderr)
  from debris_suite.evaluation import sweep  # Its Terminated: what SIGTERM raises here.
  previous = _on_sigterm(sweep.Terminated)
  try:
    return args.handler(args)
  except BaseException as error:  # pylint: disable=broad-except  (each kind in one line)
    if args.debug or isinstance(error, SystemExit):
      raise
    code, line = _said(error, sweep.Terminated)
    parser.exit(code, line + '\n')
  finally:
    if previous is not None:
      signal.signal(signal.SIGTERM, previous)


def entry_point(argv=None) -> int:
  """The `debris-suite` command: `main`, then Ctrl-C and SIGTERM ignored while the process
  exits. The command's work is done by then (its store closed, its last line said), so a
  signal that lands while the interpreter shuts down changes nothing: exit status `main`'s,
  not a kill's (-15)."""
  code = main(argv)
  for name in ('SIGINT', 'SIGTERM'):
    try:
      signal.signal(getattr(signal, name), signal.SIG_IGN)
    except ValueError:  # Not the main thread.
      pass
  return code


def _on_sigterm(terminated):
  """Makes SIGTERM raise `terminated` (a KeyboardInterrupt) in the main thread, as Ctrl-C
  raises KeyboardInterrupt; returns the handler it replaced (None off the main thread)."""
  def handler(signum, frame):
    del signum, frame
    raise terminated()
  try:
    return signal.signal(signal.SIGTERM, handler)
  except ValueError:  # Not the main thread: signals are not ours to take.
    return None


def interruption(error: BaseException):
  """The KeyboardInterrupt (Ctrl-C, or SIGTERM's `sweep.Terminated`) that `error` is or
  wraps, else None. A signal that lands inside Python machinery which wraps what it raises
  (a class's `__set_name__`, as matplotlib's first import runs them) arrives as a
  RuntimeError with the interruption as its cause."""
  seen = set()
  while error is not None and id(error) not in seen:
    if isinstance(error, KeyboardInterrupt):
      return error
    seen.add(id(error))
    error = error.__cause__ or error.__context__
  return None


def _said(error: BaseException, terminated) -> tuple:
  """(exit status, one line) for an error that reached the command line."""
  if interruption(error) is not None:
    error = interruption(error)
    if isinstance(error, terminated):
      return 143, 'debris-suite: terminated (SIGTERM)'
    return 130, 'debris-suite: interrupted (Ctrl-C)'
  if isinstance(error, ValueError):  # Bad input, named; a user's agent's failure, named.
    hint = (' (run again with --debug for its traceback)'
            if type(error).__name__ == 'AgentError' and error.__cause__ is not None else '')
    return 2, f'debris-suite: error: {_one_line(error)}{hint}'
  if isinstance(error, OSError):  # A path that cannot be read or written.
    where = f'{error.filename}: ' if error.filename else ''
    return 2, f'debris-suite: error: {where}{error.strerror or error}'
  if isinstance(error, _rendering_unavailable()):  # Unusable MUJOCO_GL: a setup problem.
    return 2, f'debris-suite: error: {_one_line(error)}'
  if isinstance(error, health.SimulationDivergedError):
    return 3, f'debris-suite: {_one_line(error)}'
  if isinstance(error, RuntimeError):  # Rendering unavailable, or an extra missing.
    return 4, f'debris-suite: error: {_one_line(error)}'
  return 1, (f'debris-suite: error: {type(error).__name__}: {_one_line(error)} (run again '
             f'with --debug for the traceback)')


def _rendering_unavailable():
  """`video.RenderingUnavailableError` if rendering was imported, else no class."""
  video = sys.modules.get('debris_suite.render.video')
  return video.RenderingUnavailableError if video else ()


# Advice in others' messages that does not apply here (dm_control's PyMJCF names a flag of
# its own, which the command line does not have).
_FOREIGN_ADVICE = re.compile(r';? *run again with --pymjcf_debug for additional debug '
                             r'information\.?', re.I)


# The library's errors name the caller's arguments in backticks (`out`, `force=True`,
# `agent`); here they are the flags that set them.
_OPTIONS = {'out': '--out', 'force': '--force', 'agent': '--agent', 'guidance': '--guidance',
            'nsim': '--nsim', 'address': '--address', 'backend': '--backend',
            'nthread': '--threads', 'chunk_size': '--chunk', 'frame_stride': '--frame-stride',
            'new_folder': '--new-folder', 'record': '--record'}
_ARGUMENT = re.compile(r'`(' + '|'.join(_OPTIONS) + r')(=True)?`')


def in_flags(text: str) -> str:
  """A library message in the command line's words: `out` -> --out, `force=True` -> --force."""
  return _ARGUMENT.sub(lambda match: _OPTIONS[match.group(1)], text)


def _one_line(error) -> str:
  return ' '.join(in_flags(_FOREIGN_ADVICE.sub('.', str(error))).split())


if __name__ == '__main__':
  sys.exit(main())
