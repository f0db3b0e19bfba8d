"""Command line.

  debris-suite scene ...   build the capture scene and step it open loop (physics check)
  debris-suite run TASK .. one episode of a registered task with the paper's controller
  debris-suite render TASK ... --out FILE.mp4   the same episode as an offscreen video
  debris-suite view TASK ...                    the same in MuJoCo's interactive viewer
  debris-suite evaluate tasks/P.toml --out results/P [--backend ray|warp]   a protocol sweep
  debris-suite report results/P                 table and figures from a results folder
  debris-suite export results/P --format jsonl|csv   the store as a flat table
  debris-suite import results/P [--from FILE]   an exported or older episodes.jsonl -> store
  debris-suite compare results/B --base results/A [--replicate R]   two runs, cell by cell
  debris-suite reproduce results/P              rerun a sample of its episodes, bit for bit

Bad input (a parameter, a path, an option) exits with status 2 and one line naming it.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from debris_suite.agents.tracking import CONTROLLERS
from debris_suite.checks import open_loop
from debris_suite.entities.net import MATERIALS, NetSettings
from debris_suite.physics import health
from debris_suite.physics.orbit import MODELS, OrbitSettings
from debris_suite.suite.guidance import DEFAULT as DEFAULT_GUIDANCE
from debris_suite.suite.guidance import PRESETS as GUIDANCE_PRESETS
from debris_suite.suite.scene import PhysicsSettings, SceneSettings


def _scene_command(args) -> int:
  from debris_suite import limits
  limits.require_time_limit('--duration', args.duration)
  settings = SceneSettings(
      net=NetSettings(rows=args.nodes, columns=args.nodes, material=args.material,
                      self_collision=not args.no_self_collision),
      orbit=OrbitSettings(model=args.orbit),
      physics=PhysicsSettings(timestep_s=args.timestep))
  summary = open_loop.run(settings, duration_s=args.duration, pattern=args.pattern)
  contact = ('never' if summary.first_contact_s is None
             else f'at t = {summary.first_contact_s:.2f} s')
  np.set_printoptions(precision=4, suppress=True)
  print(f'scene: {args.nodes}x{args.nodes} net, material {args.material}, orbit {args.orbit}, '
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


def _load(args):
  """The environment and agent an episode command's arguments describe."""
  import debris_suite  # The registry; imported here so `scene` stays light.
  params = {key: value for key, value in dict(
      net=args.net, nodes=args.nodes, controller=args.controller, orbit=args.orbit,
      time_limit_s=args.time_limit, start=args.start, spin_deg_s=args.spin,
      alpha_deg=args.alpha, beta_deg=args.beta, preset=args.preset,
      guidance=args.guidance, guidance_mode=args.guidance_mode, reward=args.reward).items()
            if value is not None}
  env = debris_suite.load(args.task, seed=args.seed, **params)
  return env, debris_suite.make_agent(env), params


# Printed precision per unit suffix of a metric's key: what the number means, not float noise.
_DIGITS = (('_m2', 1), ('_kg', 3), ('_s', 2), ('_n', 2), ('_m', 3))
_UNITS = {'_m2': 'm^2', '_kg': 'kg', '_s': 's', '_n': 'N', '_m': 'm'}


def _rounded(key: str, value):
  """`value` rounded to the precision its unit (the key's suffix) means, as text."""
  for suffix, digits in _DIGITS:
    if key.endswith(suffix):
      if isinstance(value, (list, tuple)):
        return '[' + ', '.join(f'{v:.{digits}f}' for v in value) + f'] {_UNITS[suffix]}'
      if isinstance(value, float):
        return f'{value:.{digits}f} {_UNITS[suffix]}'
  return str(value)


def end_reason(metrics: dict, steps: int, control_timestep_s: float,
               time_limit_s: float) -> str:
  """Why an episode ended, in words, for display (not stored; records are unchanged).

  Args:
    metrics: The episode's metrics (`EpisodeMetrics.to_record()`).
    steps: Control steps taken.
    control_timestep_s: The control step, s.
    time_limit_s: The task's time limit, s.
  """
  if metrics['captured']:
    return 'captured'
  if steps * control_timestep_s >= time_limit_s - 0.5 * control_timestep_s:
    return (f'time limit {time_limit_s:g} s reached without capture (phase '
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
  reason = end_reason(result.metrics, result.steps, env.control_timestep(),
                      env.task.settings.time_limit_s)
  for line in [f'end_reason: {reason}'] + format_metrics(result.metrics):
    print(f'  {line}')


def _run_command(args) -> int:
  from debris_suite.runners.episode import run_episode
  env, agent, params = _load(args)
  _print_result(args, params, run_episode(env, agent), env)
  return 0


def _render_command(args) -> int:
  from debris_suite.render import video
  video.check_output(args.out, args.width, args.height, args.fps,  # Before any work.
                     frame_stride=args.frame_stride)
  video.check_backend()
  env, agent, params = _load(args)
  result = video.render_episode(env, agent, args.out, width=args.width, height=args.height,
                                fps=args.fps, camera=args.camera,
                                frame_stride=args.frame_stride)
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
  records = sweep.evaluate(loaded, out, backend=args.backend, address=args.address,
                           nsim=args.nsim, nthread=args.threads, chunk_size=args.chunk,
                           agent=agent)
  name = agent.name if agent is not None else None
  _record_a_trajectory([r for r in records if r['params'].get('agent') == name], out, agent)
  print(report.write_report(out))
  print(f'results and figures in {out}')
  return 0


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
  from debris_suite.evaluation import results
  path = pathlib.Path(args.out or pathlib.Path(args.folder) / f'episodes.{args.format}')
  count = results.export(args.folder, path, args.format)
  print(f'wrote {count} episodes to {path}')
  return 0


def _import_command(args) -> int:
  from debris_suite.evaluation import results
  counts = results.import_jsonl(args.folder, args.source)
  print(f'{results.db_path(args.folder)}: imported {counts["imported"]} of {counts["read"]} '
        f'records ({counts["already_there"]} already there, {counts["renamed_ids"]} ids made '
        f'canonical' + (', 1 cut-short last line skipped' if counts['torn_tail'] else '') + ')')
  return 0


def _reproduce_command(args) -> int:
  from debris_suite.evaluation import reproduce, results
  records = results.read(args.folder)
  if not records:
    raise ValueError(f'no results in {args.folder}')
  chosen = reproduce.sample(records, args.captures, args.failures)
  print(f'{args.folder}: rerunning {len(chosen)} of {len(records)} episodes (per configuration '
        f'the first {args.captures} captures and {args.failures} failures); '
        f'{reproduce.version_note(chosen)}')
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
  from debris_suite.evaluation import compare
  text = compare.compare(args.other, args.base, args.replicate, show_unchanged=args.unchanged)
  print(text)
  if args.out:
    pathlib.Path(args.out).write_text(text + '\n')
  return 0


def _report_command(args) -> int:
  from debris_suite.evaluation import report
  print(report.write_report(args.folder))
  folder = pathlib.Path(args.folder)
  if (folder / 'trajectory.npz').exists():
    print(f'rebuilt {folder / "trajectory.png"} from {folder / "trajectory.npz"}')
  elif (folder / 'trajectory.png').exists():
    print(f'{folder / "trajectory.png"} kept as it is: no trajectory.npz to rebuild it from '
          f'(evaluate records one)')
  return 0


def _add_episode_arguments(parser) -> None:
  from debris_suite.suite import registry  # The registered names and their defaults.
  common = registry.DEFAULTS['common']
  tumbling = registry.DEFAULTS.get('tumbling_capture', {})
  parser.add_argument('task', choices=registry.ALL, help='a registered task')
  parser.add_argument('--net', choices=MATERIALS, help=f'net material (default: '
                      f'{common["net"]})')
  parser.add_argument('--nodes', type=int,
                      help=f'nodes per side of the net (default: {common["nodes"]})')
  parser.add_argument('--controller', choices=tuple(CONTROLLERS),
                      help=f'tracking controller (default: {common["controller"]})')
  parser.add_argument('--orbit', choices=MODELS,
                      help=f'orbital force model (default: {common["orbit"]})')
  parser.add_argument('--time-limit', type=float, help=f'episode length, s (default: '
                      f'{common["time_limit_s"]:g})')
  parser.add_argument('--start', type=int, help='static_capture: start point index 0..199 '
                      '(default: drawn from the seed)')
  parser.add_argument('--spin', type=float, help='tumbling_capture: spin rate, deg/s ('
                      f'default: {tumbling.get("spin_deg_s")})')
  parser.add_argument('--alpha', type=float, help='tumbling_capture: spin axis from z, deg '
                      f'(default: {tumbling.get("alpha_deg")})')
  parser.add_argument('--beta', type=float, help='tumbling_capture: axis azimuth from y, deg '
                      f'(default: {tumbling.get("beta_deg")})')
  parser.add_argument('--preset', choices=('envisat_2013',), help='tumbling_capture preset')
  parser.add_argument('--guidance', choices=tuple(GUIDANCE_PRESETS),
                      help=f'the reading of the paper\'s controller (default: {DEFAULT_GUIDANCE}; '
                           'improved: ours, beyond the paper)')
  parser.add_argument('--guidance-mode', choices=('on', 'off'),
                      help="'off': no state machine; the agent does the whole job "
                           f"(default: {common['guidance_mode']})")
  parser.add_argument('--reward', choices=('sparse', 'shaped'),
                      help=f"the paper's sparse reward or a shaped one (default: "
                           f"{common['reward']})")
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


def main(argv=None) -> int:
  parser = _Parser(prog='debris-suite', description=__doc__, formatter_class=_Formatter)
  commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND',
                                   title='commands', parser_class=_Parser)
  add = commands.add_parser
  commands.add_parser = lambda name, **kw: add(name, formatter_class=_Formatter, **kw)
  scene = commands.add_parser('scene', help='build the capture scene and step it open loop')
  scene.add_argument('--material', choices=MATERIALS, default='shell')
  scene.add_argument('--nodes', type=int, default=10, help='nodes per side of the net')
  scene.add_argument('--orbit', choices=MODELS, default='ya')
  scene.add_argument('--pattern', choices=open_loop.PATTERNS, default='wrap')
  scene.add_argument('--duration', type=float, default=60.0, help='simulated seconds')
  scene.add_argument('--timestep', type=float, default=0.02, help='physics step, s')
  scene.add_argument('--no-self-collision', action='store_true')
  scene.set_defaults(handler=_scene_command)
  run = commands.add_parser('run', help='run one episode of a task and print its metrics')
  _add_episode_arguments(run)
  run.set_defaults(handler=_run_command)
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
  render.set_defaults(handler=_render_command)
  view = commands.add_parser('view', help="watch an episode in MuJoCo's interactive viewer")
  _add_episode_arguments(view)
  view.set_defaults(handler=_view_command)
  evaluate = commands.add_parser('evaluate', help='run a protocol (resumable) and report it')
  evaluate.add_argument('protocol', help='a protocol file, e.g. tasks/static_sphere.toml')
  evaluate.add_argument('--out', help='results folder (default results/NAME)')
  evaluate.add_argument('--guidance', choices=tuple(GUIDANCE_PRESETS),
                        help='run the protocol under this guidance preset instead of its own '
                             '(results and ids under NAME_GUIDANCE)')
  evaluate.add_argument('--backend', choices=('local', 'ray', 'warp'), default='local')
  evaluate.add_argument('--address', help='Ray cluster address (default: start Ray here)')
  evaluate.add_argument('--nsim', type=int, default=32, help='simulations per batch')
  evaluate.add_argument('--threads', type=int, default=0, help='threads in all (0: all CPUs), as up to 4 streams of batches')
  evaluate.add_argument('--chunk', type=int, default=16, help='episodes per Ray task')
  evaluate.add_argument('--agent', metavar='MODULE:FACTORY',
                        help="a user's agent instead of the built-in controllers: a dm_env "
                             'agent factory (env -> TimeStep -> action), run in the composer '
                             'environment, or a batched policy factory (attribute batched = '
                             'True; observation arrays (B, ...) -> (B, 12) N), run on the batch '
                             'runner; e.g. debris_suite.agents.examples:PdPolicy')
  evaluate.add_argument('--new-folder', action='store_true',
                        help='if --out holds results, write to the first free OUT-2, OUT-3, ...')
  evaluate.set_defaults(handler=_evaluate_command)
  report = commands.add_parser('report', help='rebuild table and figures from results')
  report.add_argument('folder')
  report.set_defaults(handler=_report_command)
  export = commands.add_parser('export', help='write a results store as a flat JSONL or CSV')
  export.add_argument('folder')
  export.add_argument('--format', choices=('jsonl', 'csv'), default='jsonl')
  export.add_argument('--out', help='file to write (default FOLDER/episodes.FORMAT)')
  export.set_defaults(handler=_export_command)
  importer = commands.add_parser('import', help='move an episodes.jsonl into the SQLite store')
  importer.add_argument('folder')
  importer.add_argument('--from', dest='source', help='JSONL file (default FOLDER/episodes.jsonl)')
  importer.set_defaults(handler=_import_command)
  reproducer = commands.add_parser(
      'reproduce', help='rerun a sample of stored episodes from their records, bit for bit')
  reproducer.add_argument('folder', help='a results folder (store or episodes.jsonl)')
  reproducer.add_argument('--captures', type=int, default=1,
                          help='captures per configuration, first in file order (default 1)')
  reproducer.add_argument('--failures', type=int, default=1,
                          help='failures per configuration, first in file order (default 1)')
  reproducer.add_argument('--threads', type=int, default=0, help='threads (0: all CPUs)')
  reproducer.set_defaults(handler=_reproduce_command)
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
  comparer.add_argument('--unchanged', action='store_true',
                        help='add how many paired episodes have identical metrics')
  comparer.set_defaults(handler=_compare_command)
  for sub in commands.choices.values():  # An option without help still shows its default.
    for action in sub._actions:  # pylint: disable=protected-access
      if action.help is None and not any(action.default is skip
                                         for skip in (None, False, argparse.SUPPRESS)):
        action.help = '(default: %(default)s)'
  args = parser.parse_args(argv)
  try:
    return args.handler(args)
  except ValueError as error:
    parser.exit(2, f'debris-suite: error: {_one_line(error)}\n')
  except OSError as error:  # A path that cannot be read or written.
    where = f'{error.filename}: ' if error.filename else ''
    parser.exit(2, f'debris-suite: error: {where}{error.strerror or error}\n')
  except _rendering_unavailable() as error:  # Unusable MUJOCO_GL: a setup problem, like bad input.
    parser.exit(2, f'debris-suite: error: {_one_line(error)}\n')
  except health.SimulationDivergedError as error:
    parser.exit(3, f'debris-suite: {_one_line(error)}\n')
  except RuntimeError as error:  # Rendering unavailable, or the render extra missing.
    parser.exit(4, f'debris-suite: error: {_one_line(error)}\n')


def _rendering_unavailable():
  """`video.RenderingUnavailableError` if rendering was imported, else no class."""
  video = sys.modules.get('debris_suite.render.video')
  return video.RenderingUnavailableError if video else ()


def _one_line(error) -> str:
  return ' '.join(str(error).split())


if __name__ == '__main__':
  sys.exit(main())
