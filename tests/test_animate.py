"""animate(): one image per recorded frame, GIF and MP4, from the one drawing
function the environments render with; bad input refused by name."""

import numpy as np
import pytest
from _reach import reached, reaches
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

import pfpendulum as pf
from pfpendulum import cli
from pfpendulum._animate import frames
from pfpendulum._draw import draw_frame


def falling(**changes):
    # The uncontrolled pole falls in about a second: every frame differs.
    return pf.run_episode(
        pf.Scenario(controller="none", duration=3.0, pose_every=3, seed=1, **changes)
    )


def test_a_gif_holds_one_image_per_recorded_frame(tmp_path):
    e = falling()
    path = pf.animate(e, tmp_path / "fall.gif")
    with Image.open(path) as gif:
        assert gif.n_frames == len(e.pose_time)
        assert gif.size == (640, 320)
        # Real time: pose_every * dt = 0.06 s a frame.
        assert gif.info["duration"] == 60


def test_an_mp4_holds_one_image_per_recorded_frame(tmp_path):
    import imageio_ffmpeg

    e = falling(plant="analytic")
    path = pf.animate(e, tmp_path / "fall.mp4", fps=25)
    n, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert n == len(e.pose_time)


def test_the_frames_are_the_shared_drawing_of_the_poses():
    e = falling(debris_layout="endless")
    images = frames(e)
    assert len(images) == len(e.pose_time)
    assert images[0].shape == (320, 640, 3) and images[0].dtype == np.uint8
    # An endless field's frames hold round(4 * debris_per_metre) pieces each.
    assert e.body_kinds.count("debris") == round(4 * 11.0)
    k = len(images) // 2
    label = f"t = {e.pose_time[k]:.2f} s"
    assert np.array_equal(images[k], draw_frame(e.poses[k], e.body_kinds, label=label))


def test_an_episode_without_frames_or_a_bad_path_is_refused(tmp_path):
    e = pf.run_episode(pf.Scenario(controller="none", duration=0.2))
    with pytest.raises(ValueError, match=r"^episode: .*pose_every"):
        pf.animate(e, tmp_path / "x.gif")
    e = falling()
    with pytest.raises(ValueError, match=r"^path: "):
        pf.animate(e, tmp_path / "x.png")
    for fps in (0, -1.0, float("nan"), float("inf"), 200, 1e-3):
        with pytest.raises(ValueError, match=r"^fps: "):
            pf.animate(e, tmp_path / "x.gif", fps=fps)
    for fps in ("25", True, [25]):
        with pytest.raises(TypeError, match=r"^fps: "):
            pf.animate(e, tmp_path / "x.gif", fps=fps)
    bad_widths = [(10**6, ValueError), (8, ValueError), (640.0, TypeError), (True, TypeError)]
    for width, error in bad_widths:
        with pytest.raises(error, match=r"^width: "):
            pf.animate(e, tmp_path / "x.gif", width=width)
    assert not (tmp_path / "x.gif").exists()
    # numpy numbers are numbers.
    assert pf.animate(e, tmp_path / "y.gif", fps=np.float32(10), width=np.int64(64)).exists()
    with pytest.raises(TypeError, match=r"^episode: "):
        frames("not an episode")
    with pytest.raises(ValueError, match=r"^poses: "):
        draw_frame(np.zeros((3, 4)), ["cart", "pole", "debris"])


def test_the_cli_writes_an_animation_of_the_options_scenario(tmp_path, capsys):
    out = tmp_path / "lqr.gif"
    argv = ["animate", "--plant", "analytic", "--controller", "lqr", "--duration", "0.5"]
    assert cli.main([*argv, str(out)]) == 0
    with Image.open(out) as gif:
        # pose_every 2 by default: 25 steps give frames at 0, 2, ..., 24 and the end.
        assert gif.n_frames == 14
    assert "14 frames" in capsys.readouterr().out
    assert cli.main(["animate", "--plant", "bogus", str(out)]) == 2
    assert "plant" in capsys.readouterr().err
    assert (
        cli.main(["animate", "--debris-spread", "(-2.0, 2.0)", "--duration", "0.1", str(out)]) == 0
    )


# No branch: every passing example draws an image; the floor is nine tenths
# of the 60.
@reaches(drawn=54)
@settings(max_examples=60, deadline=None)
@given(
    values=st.lists(
        st.floats(allow_nan=True, allow_infinity=True)
        | st.sampled_from([1e308, -1e308, 0.0, 1e-300, 0.5]),
        min_size=15,
        max_size=15,
    ),
    size=st.tuples(st.integers(16, 64), st.integers(16, 64)),
)
def test_any_poses_draw_an_image_of_the_asked_size(values, size):
    poses = np.array(values).reshape(3, 5)
    image = draw_frame(poses, ["cart", "pole", "debris"], width=size[0], height=size[1])
    assert image.shape == (size[1], size[0], 3) and image.dtype == np.uint8
    reached("drawn")
