from __future__ import annotations

import json

import numpy as np
import pytest

from stillwave.errors import ParamError
from stillwave.params import (
    N_PARAMS,
    PARAM_NAMES,
    PARAM_SPECS,
    Params,
    load_params_file,
    params_from_demo,
    params_from_json,
    params_to_demo,
    params_to_json,
    parse_set_args,
)


def test_table_matches_the_paper():
    # 21 numbers of the supplemental table plus the patch size
    assert N_PARAMS == 22
    spec = {s.name: (s.lo, s.hi) for s in PARAM_SPECS}
    assert spec["windspeed"] == (1.5, 30.0)
    assert spec["winddir"] == (0.0, 180.0)
    assert spec["choppiness"] == (0.0, 3.0)
    assert spec["height"] == (1.0, 75.0)
    assert spec["angle"] == (45.0, 105.0)
    assert spec["fov"] == (45.0, 90.0)
    assert all(spec[f"oc_{c}"] == (0.0, 1.0) for c in "rgb")
    assert all(spec[f"sh0_{c}"] == (0.0, 2.0) for c in "rgb")
    assert sum(1 for n in PARAM_NAMES if n.startswith("sh1")) == 9
    assert all(spec[n] == (-1.0, 1.0) for n in PARAM_NAMES if n.startswith("sh1"))
    for s in PARAM_SPECS:
        assert s.lo <= s.default <= s.hi


def test_unit_vector_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        u = rng.random(N_PARAMS)
        p = Params.from_unit(u)
        np.testing.assert_allclose(p.to_unit(), u, atol=1e-12)
        assert Params.from_unit(p.to_unit()) == p or np.allclose(Params.from_unit(p.to_unit()).to_unit(), p.to_unit())
    assert Params.from_unit(np.zeros(N_PARAMS)).windspeed == 1.5
    assert Params.from_unit(np.ones(N_PARAMS)).windspeed == 30.0
    assert Params.from_unit(np.full(N_PARAMS, 2.0)).fov == 90.0  # clipped


def test_demo_format_round_trip_exact():
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = Params.from_unit(rng.random(N_PARAMS))
        d = params_to_demo(p)
        assert set(d) == {"windspeed", "winddir", "choppiness", "height", "angle", "fov", "geometrySize", "oc", "sh"}
        assert len(d["sh"]) == 27 and d["sh"][12:] == [0.0] * 15
        text = json.dumps(d)
        assert params_from_demo(json.loads(text)) == p
    # a list of objects is a time-lapse
    ps = [Params(), Params().replace(windspeed=9.0)]
    assert params_from_json(json.loads(json.dumps([params_to_demo(p) for p in ps]))) == ps


def test_own_format_round_trip_exact(tmp_path):
    ps = [Params.from_unit(np.random.default_rng(i).random(N_PARAMS)) for i in range(3)]
    assert params_from_json(json.loads(json.dumps(params_to_json(ps)))) == ps
    from stillwave.params import dump_params_file

    f = tmp_path / "p.json"
    dump_params_file(f, ps)
    assert load_params_file(str(f)) == ps
    dump_params_file(f, ps[0], demo=True)
    assert load_params_file(str(f)) == [ps[0]]


def test_sh_layout():
    p = Params().replace(sh0_r=0.1, sh1z_g=0.2, sh1x_b=0.3, sh1y_r=-0.4)
    d = params_to_demo(p)
    assert d["sh"][0] == 0.1 and d["sh"][4] == 0.2 and d["sh"][8] == 0.3 and d["sh"][9] == -0.4
    assert p.sh.shape == (4, 3) and p.sh[1, 1] == 0.2 and p.sh[3, 0] == -0.4


@pytest.mark.parametrize(
    "change,needle",
    [({"windspeed": 31.0}, "windspeed"), ({"fov": 10}, "[45, 90]"), ({"angle": float("nan")}, "angle"), ({"height": "high"}, "height")],
)
def test_errors_name_parameter_value_and_range(change, needle):
    with pytest.raises(ParamError) as e:
        Params.from_dict(change)
    assert needle in str(e.value)


def test_demo_errors():
    d = params_to_demo(Params())
    bad = dict(d, sh=d["sh"][:10])
    with pytest.raises(ParamError, match="27"):
        params_from_demo(bad)
    with pytest.raises(ParamError, match="geometrySize"):
        params_from_demo({k: v for k, v in d.items() if k != "geometrySize"})
    with pytest.raises(ParamError, match="windspeed.*outside"):
        params_from_demo(dict(d, windspeed=100))


def test_set_args():
    p = parse_set_args(["windspeed=12", "fov=60", "geometrySize=300"], Params())
    assert (p.windspeed, p.fov, p.patch_size) == (12.0, 60.0, 300.0)
    with pytest.raises(ParamError, match="unknown parameter"):
        parse_set_args(["wind=3"], Params())
    with pytest.raises(ParamError, match="NAME=VALUE"):
        parse_set_args(["windspeed"], Params())
    with pytest.raises(ParamError, match="not a number"):
        parse_set_args(["windspeed=fast"], Params())


def test_broken_json_file(tmp_path):
    f = tmp_path / "p.json"
    f.write_text("{not json")
    with pytest.raises(ParamError, match="not valid JSON"):
        load_params_file(str(f))
