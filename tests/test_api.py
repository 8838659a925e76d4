"""The Python API: shapes, defaults, determinism and bad input."""

import numpy as np
import pytest

import pfpendulum as pf


def test_resample_with_given_uniform_follows_the_rule():
    w = np.array([0.1, 0.2, 0.7])
    assert pf.resample(w, uniforms=[0.5]).tolist() == [1, 2, 2]
    assert pf.resample(w, uniforms=[0.5]).dtype == np.int64


def test_shared_filter_shapes_and_determinism():
    ys = np.linspace(0.1, 0.3, 50)
    a = pf.SharedLikelihoodFilter(seed=3)
    b = pf.SharedLikelihoodFilter(seed=3)
    ea, eb = a.run(ys), b.run(ys)
    assert ea.shape == (50, 2)
    assert np.array_equal(ea, eb)
    assert a.particles.shape == (500, 2)
    assert a.weights.shape == (500,)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_particles": 0}, "n_particles"),
        ({"ranges": [(1.0, 0.0), (0.0, 1.0)]}, "ranges[0]"),
        ({"observation_std": float("nan")}, "observation_std"),
        ({"process_std": [0.1, -1.0]}, "process_std[1]"),
        ({"resampling": "nope"}, "resampling"),
    ],
)
def test_shared_filter_rejects_bad_arguments_by_name(kwargs, name):
    with pytest.raises(ValueError, match=r"^" + name.replace("[", r"\[").replace("]", r"\]")):
        pf.SharedLikelihoodFilter(**kwargs)
