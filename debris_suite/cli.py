"""Command line.

  debris-suite scene ...   build the capture scene and step it open loop (physics check)
  debris-suite run TASK .. one episode of a registered task with the paper's controller
  debris-suite render TASK ... --out FILE.mp4   the same episode as an offscreen video
  debris-suite view TASK ...                    the same in MuJoCo's interactive viewer
  debris-suite evaluate tasks/P.toml --out results/P [--backend ray|warp]   a protocol sweep
  debris-suite report results/P                 table and figures from a results folder
  debris-suite export results/P --format jsonl|csv   the store as a flat table
  debris-suite import results/P [--from FILE]   an exported or older episodes.jsonl -> store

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
      alpha_deg=args.alpha, beta_deg=args.beta, preset=args.preset).items()
            if value is not None}
  env = debris_suite.load(args.task, seed=args.seed, **params)
  return env, debris_suite.make_agent(env), params


def _print_result(args, params, result):
  print(f'{args.task} {params} seed {args.seed}: {result.steps} steps in {result.wall_s:.1f} s '
        f'wall ({result.steps / result.wall_s:.0f} steps/s)')
  for key, value in result.metrics.items():
    print(f'  {key}: {value}')


def _run_command(args) -> int:
  from debris_suite.runners.episode import run_episode
  env, agent, params = _load(args)
  _print_result(args, params, run_episode(env, agent))
  return 0


def _render_command(args) -> int:
  from debris_suite.render import video
  video.check_output(args.out, args.width, args.height, args.fps)  # Before any work.
  env, agent, params = _load(args)
  result = video.render_episode(env, agent, args.out, width=args.width, height=args.height,
                                fps=args.fps, camera=args.camera)
  _print_result(args, params, result)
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
  out = pathlib.Path(args.out or pathlib.Path('results') / loaded.name)
  if args.new_folder:
    out = sweep.next_free_folder(out)
  records = sweep.evaluate(loaded, out, backend=args.backend, address=args.address,
                           nsim=args.nsim, nthread=args.threads, chunk_size=args.chunk)
  _record_a_trajectory(records, out)
  print(report.write_report(out))
  print(f'results and figures in {out}')
  return 0


def _record_a_trajectory(records, out, tries: int = 3) -> None:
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
                               out / 'trajectory.npz')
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


def _report_command(args) -> int:
  from debris_suite.evaluation import report
  print(report.write_report(args.folder))
  return 0


def _add_episode_arguments(parser) -> None:
  parser.add_argument('task', help='a registered task: static_capture or tumbling_capture')
  parser.add_argument('--net', choices=MATERIALS)
  parser.add_argument('--nodes', type=int)
  parser.add_argument('--controller', choices=tuple(CONTROLLERS))
  parser.add_argument('--orbit', choices=MODELS)
  parser.add_argument('--time-limit', type=float, help='episode length, s')
  parser.add_argument('--start', type=int, help='static_capture: start point index 0..199')
  parser.add_argument('--spin', type=float, help='tumbling_capture: spin rate, deg/s')
  parser.add_argument('--alpha', type=float, help='tumbling_capture: spin axis from z, deg')
  parser.add_argument('--beta', type=float, help='tumbling_capture: axis azimuth from y, deg')
  parser.add_argument('--preset', choices=('envisat_2013',), help='tumbling_capture preset')
  parser.add_argument('--seed', type=int, default=0)


class _Parser(argparse.ArgumentParser):
  """argparse with its errors on one line (no usage block), exit status 2."""

  def error(self, message):
    self.exit(2, f'{self.prog}: error: {" ".join(message.split())} (see {self.prog} -h)\n')


def main(argv=None) -> int:
  parser = _Parser(prog='debris-suite', description=__doc__)
  commands = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)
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
  render.add_argument('--width', type=int, default=640)
  render.add_argument('--height', type=int, default=480)
  render.add_argument('--fps', type=float, default=25.0)
  render.add_argument('--camera', default='overview',
                      help='overview, follow_net or approach')
  render.set_defaults(handler=_render_command)
  view = commands.add_parser('view', help="watch an episode in MuJoCo's interactive viewer")
  _add_episode_arguments(view)
  view.set_defaults(handler=_view_command)
  evaluate = commands.add_parser('evaluate', help='run a protocol (resumable) and report it')
  evaluate.add_argument('protocol', help='a protocol file, e.g. tasks/static_sphere.toml')
  evaluate.add_argument('--out', help='results folder (default results/NAME)')
  evaluate.add_argument('--backend', choices=('local', 'ray', 'warp'), default='local')
  evaluate.add_argument('--address', help='Ray cluster address (default: start Ray here)')
  evaluate.add_argument('--nsim', type=int, default=32, help='simulations per batch')
  evaluate.add_argument('--threads', type=int, default=0, help='threads in all (0: all CPUs), as up to 4 streams of batches')
  evaluate.add_argument('--chunk', type=int, default=16, help='episodes per Ray task')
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
  args = parser.parse_args(argv)
  try:
    return args.handler(args)
  except ValueError as error:
    parser.exit(2, f'debris-suite: error: {_one_line(error)}\n')
  except OSError as error:  # A path that cannot be read or written.
    where = f'{error.filename}: ' if error.filename else ''
    parser.exit(2, f'debris-suite: error: {where}{error.strerror or error}\n')
  except health.SimulationDivergedError as error:
    parser.exit(3, f'debris-suite: {_one_line(error)}\n')
  except RuntimeError as error:  # Rendering unavailable, or the render extra missing.
    parser.exit(4, f'debris-suite: error: {_one_line(error)}\n')


def _one_line(error) -> str:
  return ' '.join(str(error).split())


if __name__ == '__main__':
  sys.exit(main())
