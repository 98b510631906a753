"""The settings schema seen from Python: make_controller's keywords are `r2r run`'s flags with the
same rules, and the controllers share one horizon meaning and one torque-limit default."""
import pytest

import r2r


@pytest.fixture()
def sc(short_scenario_file):
    return r2r.Scenario.load(short_scenario_file)


def test_keywords_are_the_cli_flags_with_their_rules(sc):
    c = r2r.make_controller(sc, "mppi", samples=200, horizon=4, on_collapse="ess_temperature", r_follows_temperature=False)
    assert c.settings.samples == 200
    assert c.settings.horizon == 4 and c.horizon == 5  # 4 control moves: Algorithm 1's H = 5 reference points
    with pytest.raises(r2r.ConfigError, match=r"horizon.*must be an integer in \[2, 10000\]"):
        r2r.make_controller(sc, "lmpc", horizon=1)
    with pytest.raises(r2r.ConfigError, match="must be > 0"):
        r2r.make_controller(sc, "mppi", lambda_=0.0)
    with pytest.raises(r2r.ConfigError, match="must be one of"):
        r2r.make_controller(sc, "mppi", on_collapse="retry")
    with pytest.raises(r2r.ConfigError, match="unknown setting"):
        r2r.make_controller(sc, "mppi", horizn=3)


def test_normals_keyword_picks_the_stream(sc):
    default = r2r.make_controller(sc, "mppi", samples=64, horizon=4)
    fast = r2r.make_controller(sc, "mppi", samples=64, horizon=4, normals="icdf16")
    assert default.settings.normals == r2r.NormalTransform.box_muller
    assert fast.settings.normals == r2r.NormalTransform.icdf16
    with pytest.raises(r2r.ConfigError, match="must be one of"):
        r2r.make_controller(sc, "mppi", normals="ziggurat")
    # The two streams plan differently from the same state and seed.
    a = r2r.run_closed_loop(sc, default)
    b = r2r.run_closed_loop(sc, fast)
    assert list(a.u[-1]) != list(b.u[-1])


def test_one_horizon_and_one_torque_limit_for_every_controller(tmp_path):
    path = tmp_path / "bare.toml"
    path.write_text("[simulation]\nduration = 0.2\nevent_time = 0.0\n[reference]\nv0 = 0.01\ntension = 30\n", encoding="utf-8")
    sc = r2r.Scenario.load(str(path))
    mppi = r2r.make_controller(sc, "mppi", samples=64, horizon=6)
    lmpc = r2r.make_controller(sc, "lmpc", horizon=6)
    pi = r2r.make_controller(sc, "pi")
    assert mppi.settings.horizon == lmpc.settings.horizon == 6 and mppi.horizon == lmpc.horizon == 7
    assert mppi.settings.u_max == lmpc.settings.u_max == pi.settings.u_max == [50.0]
