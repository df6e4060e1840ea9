"""FitSettings.validate: the fit refuses values it cannot use, by the CLI option's name, before any
work, and the API and the commands refuse the same values (review R4)."""

import pytest

from stillwave.cli import main
from stillwave.errors import InputError
from stillwave.fit.stage import FitSettings, fit_scene


@pytest.mark.parametrize("changes, option", [
    ({"max_evals": 0}, "--max-evals"),
    ({"max_evals": -5}, "--max-evals"),
    ({"max_evals": 2.5}, "--max-evals"),
    ({"budget_seconds": 0}, "--budget-seconds"),
    ({"budget_seconds": float("nan")}, "--budget-seconds"),
    ({"refine_share": 7}, "--refine-share"),
    ({"refine_share": -0.1}, "--refine-share"),
    ({"detail_weight": -3}, "--detail-weight"),
    ({"camera_prior": float("inf")}, "--camera-prior"),
    ({"horizon_prior": -1}, "--horizon-prior"),
    ({"grid": 100}, "--grid"),
    ({"grid": 4}, "--grid"),
    ({"final_grid": 4096}, "--final-grid"),
    ({"final_views": 0}, "--final-views"),
    ({"optimizer": "simplex"}, "--optimizer"),
    ({"energy": "fast"}, "--energy"),
    ({"refine": "fast"}, "--refine"),
    ({"colors": "guess"}, "--colors"),
    ({"backbone": "resnet"}, "--backbone"),
    ({"ranges": "wide"}, "--ranges"),
    ({"vgg16": "/no/such/vgg16.pth"}, "--vgg16"),
    ({"seed": 1.5}, "--seed"),
])
def test_bad_settings_are_refused_by_name(changes, option):
    with pytest.raises(InputError, match=option):
        FitSettings(**changes).validate()


def test_good_settings_pass():
    FitSettings().validate()
    FitSettings(max_evals=1, grid=256, final_grid=512, final_views=3, refine=None, refine_share=0.0,
                detail_weight=0.0, camera_prior=0.05, horizon_prior=5.0, ranges="authors").validate()


def test_fit_scene_refuses_before_touching_the_scene(scene_dir):
    before = {p.name: p.stat().st_mtime_ns for p in scene_dir.iterdir()}
    with pytest.raises(InputError, match="--max-evals"):
        fit_scene(scene_dir, FitSettings(max_evals=0))
    assert {p.name: p.stat().st_mtime_ns for p in scene_dir.iterdir()} == before


@pytest.mark.parametrize("argv", [["--max-evals", "0"], ["--grid", "100"], ["--refine-share", "5"]])
def test_fit_command_says_one_line(scene_dir, capsys, argv):
    assert main(["fit", str(scene_dir), "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert argv[0] in err and "Traceback" not in err


def test_animate_refuses_max_evals_0_like_fit_and_timelapse(tmp_path):
    from stillwave.animation import AnimateSettings, animate

    photo = tmp_path / "p.png"
    from stillwave.io import save_png
    import numpy as np

    save_png(photo, np.full((64, 96, 3), 128, np.uint8))
    with pytest.raises(InputError, match="--max-evals"):
        animate(photo, tmp_path / "out", AnimateSettings(max_evals=0))
    assert not (tmp_path / "out").exists()
