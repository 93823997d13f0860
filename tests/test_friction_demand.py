"""srbm.bench.friction_demand: the |F_xy| / F_z statistics on hand-made forces, and a short run of
the published policy whose reference side must respect the friction cone the library was solved
with (robot.mu = 0.6)."""

from __future__ import annotations

import json
import math

import numpy as np

from srbm.bench import friction_demand as fd


def test_stance_ratios_keep_loaded_stance_feet_only():
    force = np.array([[[30.0, 40.0, 100.0],     # 0.5, loaded and in stance
                       [3.0, 4.0, 10.0]],       # under min_force
                      [[0.0, 0.0, 200.0],       # 0.0
                       [60.0, 80.0, 500.0]]])   # 0.2, but not in stance
    stance = np.array([[True, True], [True, False]])
    r = fd.stance_ratios(force, stance, min_force=50.0)
    np.testing.assert_allclose(np.sort(r), [0.0, 0.5])


def test_ratio_stats_closed_form():
    r = np.linspace(0.0, 1.0, 101)              # 0.00, 0.01, ..., 1.00
    s = fd.ratio_stats(r, floor=0.25)
    assert math.isclose(s["median"], 0.5) and math.isclose(s["p95"], 0.95) and math.isclose(s["max"], 1.0)
    assert math.isclose(s["above_floor"], 76 / 101)       # 0.25 (at the floor: sliding) .. 1.00
    assert s["samples"] == 101
    empty = fd.ratio_stats(np.zeros(0), floor=0.25)
    assert empty["samples"] == 0 and math.isnan(empty["p95"])


def test_cli_on_the_published_policy(tmp_path, reference_library):
    out, png = tmp_path / "demand.json", tmp_path / "demand.png"
    code = fd.main(["policies/run_robust.pt", f"reference.dir={reference_library}", "termination=lenient",
                    "--speeds", "1.0", "--episodes", "2", "--steps", "40", "--out", str(out), "--plot", str(png)])
    assert code == 0 and png.stat().st_size > 0
    result = json.loads(out.read_text())
    cell = result["speeds"]["1"]
    assert cell["robot"]["samples"] > 0 and cell["reference"]["samples"] > 0
    # the SRBM's forces were solved inside the cone mu = 0.6; the robot's floor has friction 1.0
    assert cell["reference"]["max"] <= 0.6 + 1e-6
    assert cell["robot"]["max"] <= 1.0 + 0.05


def test_bad_input_is_one_line(reference_library, capsys):
    import pytest

    for args in (["policies/run_robust.pt", "env/sim=nope"],
                 ["policies/run_robust.pt", f"reference.dir={reference_library}", "--speeds", "9.0"],
                 ["policies/not_there.pt", f"reference.dir={reference_library}"]):
        with pytest.raises(SystemExit) as exc:
            fd.main(args)
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.startswith("friction_demand: ") and len(err.strip().splitlines()) == 1, err
