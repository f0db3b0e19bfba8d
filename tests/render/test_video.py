"""Offscreen rendering (EGL on the CPU through Mesa in CI), video files, the viewer guard."""

import imageio.v2 as imageio
import numpy as np
import pytest

import debris_suite
from debris_suite.render import video, viewer
from debris_suite.runners.episode import run_episode
from debris_suite.suite.scene import CAMERAS


def _env(name, **params):
  extra = dict(start=0) if name == 'static_capture' else dict(spin_deg_s=2.0, alpha_deg=30.0)
  return debris_suite.load(name, seed=0, controller='pid', net='shell', **extra, **params)


@pytest.mark.parametrize('name', debris_suite.ALL)
def test_frames_are_drawn_and_change(name):
  env = _env(name)
  agent = debris_suite.make_agent(env)
  timestep = env.reset()
  frames = []
  for camera in CAMERAS:
    frames.append(video.render_frame(env, camera, width=160, height=128))
  for _ in range(4):
    for _ in range(100):
      timestep = env.step(agent(timestep))
    frames.append(video.render_frame(env, 'overview', width=160, height=128))
  for frame in frames:
    assert frame.shape == (128, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5.0  # Not a blank image.
  overview = frames[len(CAMERAS):]
  for before, after in zip(overview, overview[1:]):
    assert np.abs(before.astype(int) - after.astype(int)).mean() > 0.05  # The scene moves.
  assert np.abs(frames[0].astype(int) - frames[1].astype(int)).mean() > 1.0  # Other camera.


@pytest.mark.slow
def test_rendering_does_not_change_the_episode(tmp_path):
  plain = run_episode(_env('static_capture', time_limit_s=6.0),
                      debris_suite.make_agent(_env('static_capture', time_limit_s=6.0)))
  env = _env('static_capture', time_limit_s=6.0)
  rendered = video.render_episode(env, debris_suite.make_agent(env), tmp_path / 'a.mp4',
                                  width=160, height=128, fps=5.0, progress=False)
  assert rendered.metrics == plain.metrics
  assert rendered.steps == plain.steps == 300


@pytest.mark.slow
def test_video_file_has_the_expected_frames(tmp_path):
  env = _env('tumbling_capture', time_limit_s=6.0)
  out = tmp_path / 'clip.mp4'
  video.render_episode(env, debris_suite.make_agent(env), out, width=160, height=128, fps=5.0,
                       progress=False)
  reader = imageio.get_reader(out)
  # One frame at reset, then one every 10 control steps of 20 ms over 300 steps.
  assert reader.count_frames() == 31
  assert reader.get_meta_data()['size'] == (160, 128)
  assert (tmp_path / 'clip.png').exists()
  last = reader.get_data(30)
  assert last.std() > 5.0


def test_bad_render_arguments_are_named(tmp_path):
  env = _env('static_capture', time_limit_s=1.0)
  with pytest.raises(ValueError, match='camera'):
    video.render_frame(env, 'from_mars')
  with pytest.raises(ValueError, match='width'):
    video.render_episode(env, debris_suite.make_agent(env), tmp_path / 'x.mp4', width=4)
  with pytest.raises(ValueError, match='fps'):
    video.render_episode(env, debris_suite.make_agent(env), tmp_path / 'x.mp4', fps=0)


def test_viewer_explains_itself_without_a_display(monkeypatch, capsys):
  monkeypatch.delenv('DISPLAY', raising=False)
  monkeypatch.delenv('WAYLAND_DISPLAY', raising=False)
  monkeypatch.setattr(viewer.sys, 'platform', 'linux')
  assert viewer.view(env=None, agent=None) == 1
  assert 'needs a display' in capsys.readouterr().err
