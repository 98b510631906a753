"""Every controller-section key is settable from Python (issue 17 item 6): make_controller(sc, "pi",
kp=0.3) sets [pi] kp as the file would; sections={...} names the section; unknown, ambiguous or
invalid keys raise ConfigError naming the key and the rule."""
import numpy as np
import pytest

import r2r

BASE = """
name = "kw"
[line]
n = 3
[simulation]
duration = 0.8
event_time = 0.2
[reference]
v0 = 0.01
tension = [30.0, {step_at = 0.2, from = 30.0, to = 36.0}, 30.0]
"""


def scenario(extra=""):
    return r2r.Scenario.from_toml(BASE + extra, "kw.toml")


def test_bare_key_equals_the_same_key_in_the_file():
    sc = scenario()
    by_keyword = r2r.run(sc, "pi", seed=2, kp=[4.0, 5.0, 6.0], ki=2.5)
    in_file = r2r.run(scenario("[pi]\nkp = [4.0, 5.0, 6.0]\nki = 2.5\n"), "pi", seed=2)
    default = r2r.run(sc, "pi", seed=2)
    np.testing.assert_array_equal(by_keyword.u, in_file.u)
    assert not np.array_equal(by_keyword.u, default.u)  # the keyword took effect


def test_sections_form_and_numpy_arrays():
    sc = scenario()
    a = r2r.run(sc, "pi", seed=1, sections={"pi": {"kp": np.array([4.0, 5.0, 6.0])}})
    b = r2r.run(scenario("[pi]\nkp = [4.0, 5.0, 6.0]\n"), "pi", seed=1)
    np.testing.assert_array_equal(a.u, b.u)


def test_a_quality_band_keyword_judges_the_run():
    sc = scenario()
    c = r2r.make_controller(sc, "lmpc", sections={"quality": {"band": 2.0}})
    assert c is not None


@pytest.mark.parametrize("kw, words", [
    ({"kpp": 1.0}, ["unknown setting 'kpp'", "did you mean 'kp'"]),
    ({"kp": -1.0}, ["pi.kp", ">= 0"]),
    ({"kp": "fast"}, ["pi.kp", "number"]),
    ({"band": 1.0}, ["several sections", "cost", "quality"]),
    ({"sections": {"pii": {"kp": 1}}}, ["unknown section 'pii'", "did you mean 'pi'"]),
    ({"sections": {"pi": {"kq": 1}}}, ["pi.kq", "unknown key"]),
    ({"sections": {"pi": {}}}, ["is empty"]),
    ({"sections": [1]}, ["must be a dict"]),
    ({"kp": {"a": 1}}, ["kp", "must be a number, bool, str or a list"]),
])
def test_bad_keywords_name_the_key_and_the_rule(kw, words):
    with pytest.raises(r2r.ConfigError) as e:
        r2r.make_controller(scenario(), "pi", **kw)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_keywords_reach_the_experiment_runner():
    sc = scenario()
    spec = r2r.ControllerSpec("pi_kp", kind="pi", kp=[4.0, 5.0, 6.0])
    res = r2r.run_experiment([sc], [spec], [2], keep_trajectories=True)
    direct = r2r.run(sc, "pi", seed=2, kp=[4.0, 5.0, 6.0])
    np.testing.assert_array_equal(res.runs[0].trajectory.u, direct.u)


def test_every_key_of_every_controller_section_reaches_its_reader():
    """Walks the key tables (r2r.settings_keys, the tables of `r2r keys`): every key of every
    controller section is a make_controller keyword, read with the file's rule (a value of the wrong
    type is refused naming section.key, never as an unknown setting)."""
    sc = scenario()
    assert set(r2r.controller_sections()) <= set(r2r.settings_sections())
    walked = 0
    for section in r2r.controller_sections():
        for key in r2r.settings_keys(section):
            with pytest.raises(r2r.ConfigError) as e:
                r2r.make_controller(sc, "pi", sections={section: {key: "not-a-value"}})
            assert f"{section}.{key}" in str(e.value), (section, key, str(e.value))
            assert "unknown" not in str(e.value), (section, key, str(e.value))
            walked += 1
    assert walked > 60
    with pytest.raises(r2r.ConfigError):
        r2r.settings_keys("mpc")
