"""The still-view blueprint (srbm/viz/still_view.py): written where asked, and a bad camera
vector is a one-line usage error."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO


def test_the_still_view_blueprint_is_written_and_bad_vectors_are_refused(tmp_path):
    out = tmp_path / "still.rbl"
    ok = subprocess.run([sys.executable, "-m", "srbm.viz.still_view", str(out), "--target", "4,1.3,0.5"],
                        cwd=REPO, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert out.is_file() and out.stat().st_size > 100
    bad = subprocess.run([sys.executable, "-m", "srbm.viz.still_view", str(tmp_path / "x.rbl"), "--target", "4,1"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "three numbers" in bad.stderr and not (tmp_path / "x.rbl").exists()
