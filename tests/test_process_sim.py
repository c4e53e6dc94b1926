"""The two-panel assembly job on the lock-step simulator (egm_gateway, motion, sim_robot, ft, vision, process)."""

from __future__ import annotations

import pytest

from bench import job

# the whole two-panel job in lock-step: about 2.5 min on 2 cores, longer on a machine that loses time to its host
pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


def test_two_panel_job_on_the_simulator(tmp_path) -> None:
    """The configured job (tip onto assembly_a against its board, mid onto assembly_b against the first panel) runs to
    complete; both panel records say placed; the true contact force stays below the guard; PBVS placed the first panel
    within its 1 mm tolerance of the nest and the second within it of the first (errors against sim/truth)."""
    result = job.run(tmp_path, timeout=1500.0)
    assert result["final"] == "complete", {k: result[k] for k in ("final", "reason", "trail")}
    assert [p["status"] for p in result["panels"]] == ["placed", "placed"]
    assert result["peak_contact_force_n"] < 450.0
    first, second = result["panels"]
    assert max(abs(e) for e in first["placement_error_xy_mm"]) <= 1.0
    assert max(abs(e) for e in second["relative_error_xy_mm"]) <= 1.0
