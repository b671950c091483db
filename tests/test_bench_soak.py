"""``bench/soak.py`` keeps working: a few seconds of each part yield memory and timing figures."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench" / "soak.py"


@pytest.mark.slow
def test_a_short_soak_samples_memory_and_reports_both_parts(tmp_path):
    out = tmp_path / "soak.json"
    subprocess.run([sys.executable, str(BENCH), "--wall-minutes", "0.05", "--lockstep-minutes", "0.01",
                    "--steps", "1", "--sample-seconds", "0.2", "--json", str(out)], check=True, timeout=600)
    figures = json.loads(out.read_text())
    wall, walks = figures["wall"], figures["lockstep"]
    assert wall["ticks"] == 3000  # 3 s at 1 kHz, every tick run
    assert wall["samples"] >= 5 and wall["rss_end_mib"] > 50  # sampled while the loop ran: a MuJoCo process
    assert 0 <= wall["overruns"] <= wall["ticks"] and wall["lateness_p99_ms"] >= 0
    assert walks["walks"] >= 1 and walks["completed"] == walks["walks"]  # every walk ended on its feet
    assert walks["samples"] >= 2 and walks["median_rtf"] > 0
