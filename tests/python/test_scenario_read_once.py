"""A scenario's controller sections are read once, for its scenario: Python's scenario edits read them
again (io::with_scenario), so a controller built after an edit is tuned for the edited line. The
Kalman filter of "+kf" takes its speed noise from the encoders' quantum 2 pi R / (counts dt): an
edited roller radius must reach it exactly as if the file had said so."""
import pickle

import numpy as np

import r2r

BASE = ("[simulation]\nduration = 0.1\nevent_time = 0.05\n[reference]\nv0 = 0.01\ntension = 30\n"
        "[effects.measurement]\nencoder_counts = 64\n")


def torques(sc):
    return np.asarray(r2r.run(sc, "lmpc+kf", seed=3).u)


def test_an_edited_radius_reaches_the_filter_as_the_files_would():
    sc = r2r.Scenario.from_toml(BASE, "edited.toml")
    before = torques(sc)
    radius = [r * 1.5 for r in sc.line.R]
    sc.line.R = radius
    as_file = r2r.Scenario.from_toml(
        BASE.replace("[reference]", "[line]\nR = [" + ", ".join(repr(r) for r in radius) + "]\n[reference]"), "file.toml")
    np.testing.assert_array_equal(torques(sc), torques(as_file))
    assert not np.array_equal(torques(sc), before)  # the radius matters here
    # The edit travels with the pickle (Dask workers) and the sections are read for it there too.
    np.testing.assert_array_equal(torques(pickle.loads(pickle.dumps(sc))), torques(as_file))

