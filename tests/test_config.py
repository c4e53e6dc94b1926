"""Configuration layers (defaults → cell file → environment) and their validation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.common import config
from services.common.cell import CellError, PoseSpec


def test_cell_file_loads_and_describes_the_cell() -> None:
    """The shipped cell file is valid and holds the reference cell's parts."""
    cfg = config.load(environ={})
    d = cfg.description
    assert {p.name for p in d.panels} == {"tip", "mid"}
    assert {n.kind for n in d.nests} == {"pickup", "assembly"}
    assert len(d.tool.cups) == 6
    overhead = cfg.cell().camera("overhead")
    assert (overhead.width, overhead.height, overhead.fx) == (5472, 3648, 4968.1)
    ids = [range(b.first_id, b.first_id + b.rows * b.cols) for p in d.panels + d.nests for b in p.boards]
    flat = [i for r in ids for i in r]
    assert len(flat) == len(set(flat)), "marker ids must be distinct across boards"


def test_layers_override_in_order(tmp_path: Path) -> None:
    """A cell-file value overrides the default; an environment value overrides the cell file."""
    f = tmp_path / "cell.toml"
    f.write_text('cell_id = "from_file"\n[egm]\nport = 7000\nwatchdog_cycles = 5\n')
    cfg = config.load(f, environ={"CELL__EGM__PORT": "7001"})
    assert cfg.cell_id == "from_file"
    assert cfg.egm.port == 7001  # environment wins
    assert cfg.egm.watchdog_cycles == 5  # file wins over default
    assert cfg.egm.answer_deadline_s == config.EgmConfig().answer_deadline_s  # default


def test_cell_file_from_environment(tmp_path: Path) -> None:
    """CELL_FILE names the cell file."""
    f = tmp_path / "other.toml"
    f.write_text('cell_id = "other"\n')
    assert config.load(environ={"CELL_FILE": str(f)}).cell_id == "other"


def test_environment_lists_are_json() -> None:
    """A list-valued variable is read as JSON."""
    cfg = config.load(environ={"CELL__BUS__CONNECT": '["tcp/127.0.0.1:9"]'})
    assert cfg.bus.connect == ["tcp/127.0.0.1:9"]


def test_each_wire_is_described_once_at_the_cells_end() -> None:
    """The simulator's ends of the EGM, RWS and RDT wires follow the cell's own settings unless set; set, they stay
    (containers: the two ends' hosts differ)."""
    cfg = config.load(environ={"CELL__EGM__PORT": "6600", "CELL__EGM__RWS_URL": "http://127.0.0.2:8990",
                               "CELL__FT__RDT_ADDRESS": "127.0.0.3:49999"})
    assert (cfg.sim.egm_remote, cfg.sim.rws_bind, cfg.sim.rdt_bind) == \
        ("127.0.0.1:6600", "127.0.0.2:8990", "127.0.0.3:49999")
    assert config.load(environ={"CELL__EGM__BIND_HOST": "0.0.0.0"}).sim.egm_remote == "127.0.0.1:6510"
    apart = config.load(environ={"CELL__SIM__EGM_REMOTE": "10.0.0.5:6510", "CELL__SIM__RWS_BIND": "0.0.0.0:8880",
                                 "CELL__SIM__RDT_BIND": "0.0.0.0:49152"})
    assert (apart.sim.egm_remote, apart.sim.rws_bind, apart.sim.rdt_bind) == \
        ("10.0.0.5:6510", "0.0.0.0:8880", "0.0.0.0:49152")
    with pytest.raises(config.ConfigError, match="names no host"):
        config.load(environ={"CELL__EGM__RWS_URL": "sim_robot:8880"})


@pytest.mark.parametrize(
    "env, named",
    [
        ({"CELL__EGM__PROT": "1"}, "prot"),
        ({"CELL__EGM__PORT": "abc"}, "egm.port"),
        ({"CELL__SIM__MODE": "fast"}, "sim.mode"),
        ({"CELL__NOPE": "1"}, "nope"),
        ({"CELL__PROCESS__GUARD_STALE_S": "2.0"}, "process.guard_stale_s"),  # GuardSet's at most 1 s
        ({"CELL__PROCESS__GUARD_STALE_S": "0"}, "process.guard_stale_s"),
    ],
)
def test_bad_environment_names_the_key(env: dict[str, str], named: str) -> None:
    """An unknown key, a wrong type or a value outside its choices fails, naming the key."""
    with pytest.raises(config.ConfigError, match=named.replace(".", r"\.")):
        config.load(environ=env)


def test_bad_cell_file_names_the_key(tmp_path: Path) -> None:
    """A typo in the cell file fails at load with the file and the key."""
    f = tmp_path / "cell.toml"
    f.write_text("[egm]\nwatchdog = 3\n")
    with pytest.raises(config.ConfigError, match=r"cell\.toml.*watchdog"):
        config.load(f, environ={})


def test_unreadable_cell_files_fail_clearly(tmp_path: Path) -> None:
    """A missing file or broken TOML is a ConfigError naming the file."""
    with pytest.raises(config.ConfigError, match="does not exist"):
        config.load(tmp_path / "missing.toml", environ={})
    f = tmp_path / "broken.toml"
    f.write_text("[egm\n")
    with pytest.raises(config.ConfigError, match="broken.toml"):
        config.load(f, environ={})


def test_named_joint_poses() -> None:
    """Joint poses are written in degrees and read in radians; an unknown name lists the known ones."""
    cell = config.load(environ={}).cell()
    assert np.allclose(cell.joint_pose("home"), np.radians([0, 0, 0, 0, 90, 0]))
    with pytest.raises(CellError, match="home"):
        cell.joint_pose("nowhere")


def test_pose_spec_rotation() -> None:
    """rpy (fixed axes x, y, z) in degrees: yaw 90° turns x into y; the rotation is orthonormal."""
    T = PoseSpec(xyz=[1.0, 2.0, 3.0], rpy_deg=[0.0, 0.0, 90.0]).matrix()
    assert np.allclose(T[:3, 0], [0, 1, 0]) and np.allclose(T[:3, 3], [1, 2, 3])
    R = PoseSpec(rpy_deg=[10.0, -20.0, 30.0]).matrix()[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
