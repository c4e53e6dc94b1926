"""The two-panel assembly job on the lock-step simulator (egm_gateway, motion, sim_robot, ft, vision, process)."""

from __future__ import annotations

import csv
import io

import pytest

import schemas
from bench import job
from services.process import machine
from services.process.store import Store

# the whole two-panel job in lock-step: about 2.5 min on 2 cores, longer on a machine that loses time to its host
pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


def test_two_panel_job_on_the_simulator(tmp_path) -> None:
    """The configured job (tip onto assembly_a against its board, mid onto assembly_b against the first panel), created
    through /api/v1/jobs and started over OPC UA (StartJob), runs to complete, and an OPC UA client sees PackML's
    Execute then Complete and both panels counted; both panel records say placed; the true contact force stays
    below the guard; PBVS placed the first panel within its 1 mm tolerance of the nest and the second within it of the
    first (errors against sim/truth). The two records are complete and one and the same in the process's store, in
    GET /jobs/{id}, in the job's MCAP recording and in its CSV; each carries the truth the benchmark computes.
    The bus runs on Zenoh's TLS and access control: every flow of the job is one the ACL allows."""
    result = job.run(tmp_path, timeout=1500.0, api=True, tls=True)
    assert result["final"] == "complete", {k: result[k] for k in ("final", "reason", "trail")}
    assert [p["status"] for p in result["panels"]] == ["placed", "placed"]
    assert result["peak_contact_force_n"] < 450.0
    first, second = result["panels"]
    assert max(abs(e) for e in first["placement_error_xy_mm"]) <= 1.0
    assert max(abs(e) for e in second["relative_error_xy_mm"]) <= 1.0

    seen = result["api"]
    got = seen["job"]
    ua = seen["opcua"]  # started with StartJob over OPC UA; the subscription saw it run and complete
    assert ua["job"] == got["id"] and ua["placed_count"] == 2
    assert "Execute" in ua["execute_states"] and ua["execute_states"][-1] == "Complete", ua
    assert got["state"] == "complete" and got["order"] == "bench" and len(got["recordings"]) == 1
    store = Store(tmp_path / "process.db")
    try:
        stored = [store.panel(got["id"], i) for i in (0, 1)]
    finally:
        store.close()
    fields = set(schemas.PanelRecord.__struct_fields__)
    for rec, api_rec, mcap, st in zip(got["records"], seen["records"], seen["mcap_last"], stored, strict=True):
        assert {k: rec[k] for k in fields} == {k: api_rec[k] for k in fields} == mcap
        assert {k: v for k, v in st.items() if k != "context"} == {k: mcap[k] for k in fields - {"job", "panel_index"}}
        assert rec["recording"] == got["recordings"][0] and rec["status"] == "placed"
        assert set(rec["step_start"]) == set(rec["step_end"]) == set(machine.CYCLE)
        assert {"contact", "grip", "place"} <= set(rec["settled_force"]) and rec["release_kpa"] and rec["carry_min_kpa"]
        assert len(rec["placement_error_mm"]) == 3 and rec["sim_truth"] is not None
        assert rec["events"] == []  # nobody intervened
    truth_0 = got["records"][0]["sim_truth"]
    assert [round(x * 1000, 2) for x in truth_0["error_xy"]] == first["placement_error_xy_mm"]
    truth_1 = got["records"][1]["sim_truth"]
    assert truth_1["relative_to"] == 0
    rows = list(csv.DictReader(io.StringIO(seen["csv"])))
    assert [(r["panel_index"], r["status"], r["stamp"]) for r in rows] == [
        (str(r["panel_index"]), r["status"], str(r["stamp"])) for r in got["records"]]
    status, text = seen["recording_csv"][got["recordings"][0]]  # the recording's own CSV: a row per step of a panel
    per_step = list(csv.DictReader(io.StringIO(text)))
    assert status == 200 and {r["panel_index"] for r in per_step} == {"0",
                                                                      "1"} and len(per_step) >= 2 * len(machine.CYCLE)
    assert [r["sim_truth.error_xy"] for r in rows] == [" ".join(map(str, r["sim_truth"]["error_xy"]))
                                                       for r in got["records"]]
