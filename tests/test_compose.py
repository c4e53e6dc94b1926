"""compose.yaml and the Dockerfile against the code: commands, configuration, addresses, state, health, restarts.

compose.yaml is parsed (PyYAML) and its ``${VAR...}`` references are resolved the way compose resolves
them, so each service's environment is loaded through the cell's own configuration loader: a key the
code does not know, an address the simulator and the gateway disagree on, or a state folder without a
volume fails here, in a second, rather than on a Docker host (tests/test_containers.py runs them there).
"""

from __future__ import annotations

import importlib.util
import ipaddress
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pytest
import yaml

from services.api.settings import Settings
from services.common import config as config_mod
from services.common.config import CellConfig
from services.common.localcell import LOCKSTEP
from services.launcher import SERVICES, SIM_SERVICES

ROOT = Path(__file__).resolve().parents[1]
WORKDIR = "/cell"  # the image's working directory: the repository's root inside the container
API_TOKENS = {"CELL_API_VIEWER_TOKEN": "v" * 32, "CELL_API_OPERATOR_TOKEN": "o" * 32, "CELL_API_ADMIN_TOKEN": "a" * 32}
OPCUA_PASSWORDS = {"CELL_OPCUA_VIEWER_PASSWORD": "w" * 24, "CELL_OPCUA_OPERATOR_PASSWORD": "p" * 24}
TOKENS = API_TOKENS | OPCUA_PASSWORDS
STATE = {  # the folders each service keeps state in (relative to the repository), from the configuration
    "process": lambda c: [str(Path(c.process.db).parent)],
    "ft": lambda c: [c.ft.data_dir],
    "vision": lambda c: [c.vision.data_dir],
    "api": lambda c: [str(Path(c.api.audit_log).parent), c.api.recordings_dir],
    "opcua": lambda c: [c.opcua.data_dir],
}


class Missing(KeyError):
    """A ``${VAR:?message}`` whose variable is unset: compose refuses the file."""


_REF = re.compile(r"\$\{(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:(?P<op>:?[-?])(?P<arg>[^}]*))?\}")


def _interpolate(node: Any, environ: Mapping[str, str]) -> Any:
    """Resolve ``${VAR}``, ``${VAR:-default}``, ``${VAR-default}``, ``${VAR:?err}``, ``${VAR?err}`` as compose does."""
    if isinstance(node, dict):
        return {k: _interpolate(v, environ) for k, v in node.items()}
    if isinstance(node, list):
        return [_interpolate(v, environ) for v in node]
    if not isinstance(node, str):
        return node

    def one(m: re.Match[str]) -> str:
        name, op, arg = m["name"], m["op"], m["arg"]
        value = environ.get(name)
        unset = value is None or (value == "" and op is not None and op.startswith(":"))
        if op in (":-", "-"):
            return arg if unset else str(value)
        if op in (":?", "?"):
            if unset:
                raise Missing(f"{name}: {arg}")
            return str(value)
        return value or ""

    return _REF.sub(one, node)


def _images() -> Any:
    """docker/images.py, which builds the images compose.yaml runs (a script, not a package)."""
    spec = importlib.util.spec_from_file_location("cell_images", ROOT / "docker" / "images.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _raw() -> dict[str, Any]:
    return yaml.safe_load((ROOT / "compose.yaml").read_text())


def _compose(environ: Mapping[str, str] | None = None) -> dict[str, Any]:
    return _interpolate(_raw(), TOKENS if environ is None else environ)


def _env(svc: dict[str, Any], shell: Mapping[str, str]) -> dict[str, str]:
    """The container's environment: a variable without a value is taken from the shell, or left unset."""
    out: dict[str, str] = {}
    for name, value in (svc.get("environment") or {}).items():
        if value is None:
            if name in shell:
                out[name] = shell[name]
        else:
            out[name] = str(value)
    return out


def _config(name: str, shell: Mapping[str, str] | None = None) -> CellConfig:
    svc = _compose(dict(TOKENS, **(shell or {})))["services"][name]
    return config_mod.load(environ=_env(svc, shell or {}))


def _host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


def _address(svc: dict[str, Any]) -> str:
    return svc["networks"]["cell"]["ipv4_address"]


# ---- the services and their commands -----------------------------------------------------------------


def test_services_and_commands_match_the_launcher() -> None:
    """Every launcher service is a compose service with the identical command, and nothing else but the router.
    Each runs the real cell's image (the Dockerfile's target cell), the simulator the simulated cell's (target sim):
    the names docker/images.py builds."""
    services = _compose()["services"]
    images = _images()
    assert set(services) - {"zenoh"} == set(SERVICES)
    for name, argv in SERVICES.items():
        assert services[name]["command"] == argv, name
        sim = name in SIM_SERVICES
        assert services[name]["image"] == (images.SIM_IMAGE if sim else images.CELL_IMAGE), name
        assert services[name]["build"] == {"context": ".", "target": "sim" if sim else "cell"}, name


def test_simulator_is_a_profile() -> None:
    """The simulated cell runs only under the `sim` profile; the rest run on a real cell too."""
    services = _compose()["services"]
    for name in SERVICES:
        assert ("sim" in services[name].get("profiles", [])) == (name in SIM_SERVICES), name
    assert "profiles" not in services["zenoh"]


def test_restart_policy_and_init_everywhere() -> None:
    """Every container, the router included, is restarted unless stopped and runs under an init (signals, zombies)."""
    for name, svc in _compose()["services"].items():
        assert svc.get("restart") == "unless-stopped", name
        assert svc.get("init") is True, name


def test_every_service_has_a_health_check() -> None:
    """Each Python service's health check is its liveliness token on the bus (services.healthcheck NAME); the
    router's is its listening socket; intervals and timeouts are set and the timeout is below the interval."""
    services = _compose()["services"]
    assert (ROOT / "services" / "healthcheck.py").is_file()
    for name, svc in services.items():
        check = svc.get("healthcheck")
        assert check, f"{name} has no health check"
        if name in SERVICES:
            assert check["test"] == ["CMD", "python", "-m", "services.healthcheck", name], name
        for key in ("interval", "timeout", "retries", "start_period"):
            assert key in check, (name, key)
        assert _seconds(check["timeout"]) < _seconds(check["interval"]), name
    router_port = _host_port(services["zenoh"]["command"][services["zenoh"]["command"].index("--listen") + 1])[1]
    assert f":{router_port:04X} " in services["zenoh"]["healthcheck"]["test"][1]


def _seconds(text: str) -> float:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)(ms|s|m)", text)
    assert m, text
    return float(m[1]) * {"ms": 1e-3, "s": 1.0, "m": 60.0}[m[2]]


# ---- configuration: every service's environment loads, the bus is wired --------------------------------


@pytest.mark.parametrize("name", sorted(SERVICES))
def test_each_services_environment_is_a_valid_configuration(name: str) -> None:
    """The environment compose gives a service passes the cell's configuration loader (no unknown key, no bad value)."""
    cfg = _config(name)
    # the loop's services and the camera frames' ends link directly, the rest are clients
    assert set(cfg.bus.peers) == {"egm_gateway", "motion", "ft", "vision", "sim_cameras"}


def test_every_service_reaches_the_router() -> None:
    """Services connect to the router container's listening port and listen on every interface (peer links)."""
    services = _compose()["services"]
    router = services["zenoh"]["command"]
    port = _host_port(router[router.index("--listen") + 1])[1]
    for name in SERVICES:
        bus = _config(name).bus
        assert bus.connect == [f"tcp/zenoh:{port}"], name
        assert all(_host_port(e)[0] == "tcp/0.0.0.0" for e in bus.listen), name
        assert "zenoh" in services[name]["depends_on"], name


def test_the_bus_is_published_on_loopback_only() -> None:
    """The bus has no authentication: the router's port is published on the host's loopback, not the plant network."""
    for mapping in _compose()["services"]["zenoh"]["ports"]:
        assert mapping.startswith("127.0.0.1:"), mapping


def test_simulated_cell_wiring() -> None:
    """Under the sim profile the simulator sends EGM to the gateway's fixed address and port, the gateway accepts
    that address as the controller, RWS and RDT point at the simulator's servers, and every socket of the simulator
    is bound to all interfaces (a loopback bind cannot reach another container)."""
    services = _compose()["services"]
    gw, sim_svc = services["egm_gateway"], services["sim_robot"]
    gw_cfg, sim, ft = _config("egm_gateway"), _config("sim_robot").sim, _config("ft").ft
    gw_ip, sim_ip = _address(gw), _address(sim_svc)

    assert gw_cfg.egm.bind_host == "0.0.0.0"
    assert _host_port(sim.egm_remote) == (gw_ip, gw_cfg.egm.port)
    assert gw_cfg.egm.controller_host == sim_ip
    for bind in (sim.egm_bind, sim.rws_bind, sim.rdt_bind):
        assert _host_port(bind)[0] == "0.0.0.0", bind
    rws = re.fullmatch(r"http://(?P<host>[^:/]+):(?P<port>\d+)/?", gw_cfg.egm.rws_url)
    assert rws and rws["host"] in ("sim_robot", sim_ip) and int(rws["port"]) == _host_port(sim.rws_bind)[1]
    assert _host_port(ft.rdt_address) == (sim_ip, _host_port(sim.rdt_bind)[1])


def test_fixed_addresses_are_in_the_subnet_and_outside_the_dynamic_range() -> None:
    """The two fixed addresses lie in the cell network's subnet but not where Docker hands out addresses itself,
    so no other container can take them first."""
    compose = _compose()
    (pool,) = compose["networks"]["cell"]["ipam"]["config"]
    subnet, dynamic = ipaddress.ip_network(pool["subnet"]), ipaddress.ip_network(pool["ip_range"])
    fixed = [ipaddress.ip_address(_address(compose["services"][n])) for n in ("egm_gateway", "sim_robot")]
    assert len(set(fixed)) == 2
    for ip in fixed:
        assert ip in subnet and ip not in dynamic and ip != subnet.network_address + 1


def test_real_robot_addresses_come_from_the_shell() -> None:
    """Without the sim profile the controller's and the F/T box's addresses and the RWS URL are the variables the
    docs name; RWS credentials pass through when set and are otherwise unset (an empty user is not the default)."""
    shell = {"CELL_CONTROLLER_HOST": "192.0.2.10", "CELL_RWS_URL": "http://192.0.2.10",
             "CELL_FT_RDT_ADDRESS": "192.0.2.20:49152",
             "CELL_RWS_USER": "cell", "CELL_RWS_PASSWORD": "secret"}
    gw = _config("egm_gateway", shell)
    assert (gw.egm.controller_host, gw.egm.rws_url) == ("192.0.2.10", "http://192.0.2.10")
    assert _config("ft", shell).ft.rdt_address == "192.0.2.20:49152"
    svc = _compose(dict(TOKENS, **shell))["services"]["egm_gateway"]
    env = _env(svc, shell)
    assert (env[gw.egm.rws_user_env], env[gw.egm.rws_password_env]) == ("cell", "secret")
    bare = _env(_compose()["services"]["egm_gateway"], {})
    assert gw.egm.rws_user_env not in bare and gw.egm.rws_password_env not in bare


def test_lockstep_settings_pass_through() -> None:
    """The lock-step settings `make run-lockstep` uses (`cell up --lockstep`: localcell.LOCKSTEP) reach the services
    that read them when the shell (or .env) sets them, and leave the configuration's own values when it does not (no
    second copy of the defaults in compose.yaml); docs/containers.md lists every one of them."""
    makefile = (ROOT / "Makefile").read_text()
    assert "--lockstep" in re.search(r"^run-lockstep:.*?\n((?:\t.*\n)+)", makefile, re.M)[1]
    assert "--lockstep" not in re.search(r"^run:.*?\n((?:\t.*\n)+)", makefile, re.M)[1]  # `make run` is real time
    shell = dict(LOCKSTEP)
    assert "CELL__SIM__MODE" in shell
    guide = (ROOT / "docs" / "containers.md").read_text()
    assert all(f"{var}={value}" in guide for var, value in shell.items()), "docs/containers.md lists another set"
    defaults = {name: _config(name) for name in ("egm_gateway", "motion", "sim_robot", "process")}
    owners = {"CELL__EGM__": "egm_gateway", "CELL__MOTION__": "motion", "CELL__SIM__": "sim_robot",
              "CELL__PROCESS__": "process"}
    for var, value in shell.items():
        owner = next(o for prefix, o in owners.items() if var.startswith(prefix))
        svc = _compose(dict(TOKENS, **shell))["services"][owner]
        assert svc["environment"].get(var, "missing") is None, f"{var} is not passed through to {owner}"
        assert _env(svc, shell)[var] == value
        section, key = var.removeprefix("CELL__").lower().split("__")
        assert getattr(getattr(_config(owner, shell), section), key) == _value(value), var
        assert getattr(getattr(defaults[owner], section), key) \
            == getattr(getattr(config_mod.load(environ={}), section), key)


def _value(text: str) -> Any:
    """An environment value as the configuration reads it: JSON when it parses, else the string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def test_published_ports_match_the_configuration() -> None:
    """EGM is published on the port the gateway binds, the API on the port it serves."""
    services = _compose()["services"]
    assert f"{_config('egm_gateway').egm.port}:{_config('egm_gateway').egm.port}/udp" \
        in services["egm_gateway"]["ports"]
    api = _config("api").api
    assert any(m.endswith(f":{api.port}") for m in services["api"]["ports"])
    assert "ports" not in services["motion"] and "ports" not in services["process"]


# ---- the API's tokens ----------------------------------------------------------------------------------


def test_api_requires_its_tokens() -> None:
    """compose refuses to start without the three token variables; with them the api listens on all interfaces with
    bearer tokens (never development mode), one user per role, each token read from the variable it names."""
    for missing in TOKENS:  # the api's and the OPC UA server's
        with pytest.raises(Missing, match=missing):
            _compose({k: v for k, v in TOKENS.items() if k != missing})
    svc = _compose()["services"]["api"]
    env = _env(svc, {})
    cfg = config_mod.load(environ=env)
    settings = Settings.from_config(cfg, environ=env)
    assert settings.host == "0.0.0.0" and not settings.dev_mode
    assert sorted(u.role for u in settings.tokens.values()) == ["admin", "operator", "viewer"]
    assert {t.env for t in cfg.api.tokens} == set(API_TOKENS)
    assert json.loads(_raw()["services"]["api"]["environment"]["CELL__API__TOKENS"])  # JSON, not a TOML-ish string


def test_opcua_requires_its_users() -> None:
    """The OPC UA server listens on all interfaces with user names and passwords (never development mode: no
    anonymous session, no None policy), a viewer and an operator, each password read from the variable it names."""
    from services.opcua.service import users_of

    svc = _compose()["services"]["opcua"]
    env = _env(svc, {})
    cfg = config_mod.load(environ=env)
    users, dev = users_of(cfg.opcua, env)
    assert cfg.opcua.host == "0.0.0.0" and not dev and cfg.opcua.port == 4840
    assert sorted(u.role for _, u in users.values()) == ["operator", "viewer"]
    assert {u.env for u in cfg.opcua.users} == set(OPCUA_PASSWORDS)


# ---- state that must survive a container restart -------------------------------------------------------


def test_state_folders_are_named_volumes() -> None:
    """Each folder a service writes state to (process DB, identified loads, taught poses, audit log, recordings) is a
    named volume mounted at that folder in the image; no two services share a volume; each volume is declared."""
    compose = _compose()
    services, declared = compose["services"], set(compose.get("volumes") or {})
    owners: dict[str, str] = {}
    for name, folders in STATE.items():
        mounts = dict(reversed(v.split(":")[:2]) for v in services[name].get("volumes", []))  # target -> source
        for folder in folders(_config(name)):
            assert not Path(folder).is_absolute(), folder
            target = f"{WORKDIR}/{folder}"
            assert target in mounts, f"{name}: {target} is not a volume (lost when the container is recreated)"
            source = mounts[target]
            assert source in declared, f"{source} is not a named volume"
            assert owners.setdefault(source, name) == name, f"{source} shared by {owners[source]} and {name}"
    for name in set(SERVICES) - set(STATE):
        assert not services[name].get("volumes"), f"{name} keeps no state"


def test_image_layout_matches_the_volumes() -> None:
    """The Dockerfile works in /cell (where the volumes are mounted), runs the code from there, and creates the state
    folders for its unprivileged user, so named volumes start out writable by it."""
    text = (ROOT / "Dockerfile").read_text()
    assert f"WORKDIR {WORKDIR}" in text
    assert f"PYTHONPATH={WORKDIR}" in text
    assert re.search(r"^USER \S+", text, re.M), "the services do not run as root"
    made = re.search(r"mkdir -p ([^\n&]+)", text)
    assert made
    for folders in STATE.values():
        for folder in folders(CellConfig()):
            assert folder in made[1].split(), folder


# ---- the image -----------------------------------------------------------------------------------------


def test_dockerfile_installs_what_the_services_import() -> None:
    """The cell's image copies schemas, services and config, installs the project's dependencies from pyproject.toml
    (not a second list that can drift), and the system library pinocchio's wheel links (libgomp1); the simulator's
    image is the same code over the same dependencies and the `sim` extra."""
    text = (ROOT / "Dockerfile").read_text()
    for needed in ("COPY schemas ./schemas", "COPY services ./services", "COPY config ./config", "COPY pyproject.toml",
                   "['project']['dependencies']", "['project']['optional-dependencies']['sim']", "pip install",
                   "libgomp1", "FROM deps AS cell", "FROM deps AS sim-deps", "FROM sim-deps AS sim",
                   "COPY --from=cell /cell /cell"):
        assert needed in text, needed
    assert (ROOT / "config" / "cell.toml").is_file()


def test_only_the_simulator_needs_the_sim_extra() -> None:
    """pybullet is the `sim` extra (not in the cell's image): no module outside the simulator imports it, and the
    development extra pulls the simulator in, so `make test` installs it."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(d.startswith("pybullet") for d in project["dependencies"])
    assert any(d.startswith("pybullet") for d in project["optional-dependencies"]["sim"])
    assert "panel-cell[sim]" in project["optional-dependencies"]["dev"]
    importing = {p.relative_to(ROOT).parts[:2] for p in [*(ROOT / "services").rglob("*.py"),
                                                         *(ROOT / "schemas").rglob("*.py")]
                 if re.search(r"^\s*(import|from) pybullet", p.read_text(), re.M)}
    assert importing == {("services", name) for name in SIM_SERVICES}, importing


def test_the_pages_lockstep_settings_are_the_launchers() -> None:
    """The lock-step settings docs/containers.md puts in .env are localcell.LOCKSTEP, which `cell up --lockstep` and
    the tests use (and the process's wall-clock bounds, which a loaded host needs), and compose passes each one to
    the service that reads it."""
    from tests.test_containers import doc_steps

    lines = [line for line in doc_steps()["lockstep"].splitlines() if re.fullmatch(r"CELL__\w+=\S+", line)]
    settings = dict(line.split("=", 1) for line in lines)
    assert {k: settings.get(k) for k in LOCKSTEP} == LOCKSTEP
    services = _raw()["services"]
    for name in settings:
        assert any(name in (svc.get("environment") or {}) for svc in services.values()), name
    _config("process", settings)  # the process's bounds are settings it knows


def test_dockerignore_keeps_secrets_and_state_out() -> None:
    """The build context never carries .env (the API tokens), local state, the virtual environment or git."""
    ignored = {line.strip() for line in (ROOT / ".dockerignore").read_text().splitlines()
               if line.strip() and not line.startswith("#")}
    assert {".env", "var", ".venv", ".git"} <= ignored


def test_router_image_matches_the_python_binding() -> None:
    """The router image's Zenoh major version is the one pyproject.toml pins the Python binding to."""
    image = _compose()["services"]["zenoh"]["image"]
    m = re.fullmatch(r"eclipse/zenoh:(\d+)\.(\d+)\.(\d+)", image)
    assert m, f"pin the router image to a release: {image}"
    dep = re.search(r'"eclipse-zenoh>=(\d+)[^,"]*,<(\d+)"', (ROOT / "pyproject.toml").read_text())
    assert dep and int(dep[1]) <= int(m[1]) < int(dep[2])


# ---- scaling: every service is a singleton ----------------------------------------------------------------


def test_every_service_is_a_singleton_and_documented() -> None:
    """Every service starts through cli() without opting out of the singleton claim, compose asks for no replicas,
    and docs/containers.md's scale table has a row for each service."""
    services = _compose()["services"]
    doc = (ROOT / "docs" / "containers.md").read_text()
    for name in SERVICES:
        main = (ROOT / "services" / name / "__main__.py").read_text()
        assert f'cli("{name}", main)' in main, name
        assert "singleton=False" not in main, name
        assert services[name].get("deploy", {}).get("replicas", 1) == 1, name
        assert re.search(rf"^\| `{name}` \| singleton", doc, re.M), f"{name} missing from the scale table"


# ---- compose.tls.yaml: the bus on TLS and access control ------------------------------------------------------


def test_the_tls_override_gives_each_container_its_own_identity_only(tmp_path: Path) -> None:
    """compose.tls.yaml over compose.yaml: every service's bus is tls/ to the router with its certificate directory
    at /run/secrets, and its secrets are the CA and its own identity's certificate and key (sim_robot's camera
    process has its own), every one a file ``cell certs`` writes; the router reads the configuration ``cell certs``
    wrote; each merged service's configuration loads and makes a Zenoh TLS configuration."""
    from services.common import bus_security
    from services.common.bus import zenoh_config

    tls = yaml.safe_load((ROOT / "compose.tls.yaml").read_text())
    services = _compose()["services"]
    assert set(tls["services"]) == set(services)
    assert tls["services"]["zenoh"]["command"] == ["--config", "/run/secrets/zenoh-router.json5"]
    written = {p.name for p in bus_security.issue(tmp_path / "certs")} | {
        p.name for p in (tmp_path / "certs").glob("*.key")}
    for name, secret in tls["secrets"].items():
        assert secret["file"] == f"./certs/{name}" and name in written, name
    for name, svc in tls["services"].items():
        own = {"zenoh": ["router"], "sim_robot": ["sim_robot", "sim_cameras"]}.get(name, [name])
        assert set(svc["secrets"]) - {"zenoh-router.json5"} \
            == {"ca.pem"} | {f"{i}.{e}" for i in own for e in ("pem", "key")}
        if name == "zenoh":
            continue
        env = _env(services[name], {}) | _env(svc, {})
        cfg = config_mod.load(environ=env | {"CELL__BUS__TLS_DIR": str(tmp_path / "certs")})
        assert all(e.startswith("tls/") for e in cfg.bus.connect + cfg.bus.listen)
        assert svc["environment"]["CELL__BUS__TLS_DIR"] == "/run/secrets"
        zenoh_config(cfg.bus, peer=name in cfg.bus.peers, identity=name)  # its certificate is there


def test_every_real_time_service_may_take_sched_fifo() -> None:
    """Each service that puts its threads under SCHED_FIFO (RealtimeThreads: the gateway, motion, ft, the simulator)
    gets CAP_SYS_NICE and an rtprio limit in its container; without them it falls back to nice, and logs so."""
    rt = {p.parent.name for p in (ROOT / "services").glob("*/service.py") if "RealtimeThreads(" in p.read_text()}
    assert rt == {"egm_gateway", "motion", "ft", "sim_robot"}
    for name, svc in _compose()["services"].items():
        if name in rt:
            assert "SYS_NICE" in svc.get("cap_add", []) and svc["ulimits"]["rtprio"] >= 99, name
        else:
            assert "cap_add" not in svc, name  # nothing more than it needs
    from tests.test_containers import doc_steps

    # docs/containers.md lowers the limit of exactly these where the host's hard limit is lower
    listed = re.search(r"for s in ([\w ]+); do", doc_steps()["rtprio"])
    assert listed and set(listed[1].split()) == rt
