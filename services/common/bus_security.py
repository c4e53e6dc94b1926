"""The bus's security: Zenoh's TLS with mutual authentication, and Zenoh's access control by certificate name.

With ``bus.tls_dir`` set, every session (the router's, each service's) authenticates the other end of each link by a
certificate of the cell's own CA and shows its own, whose common name is its identity: the service's name
(a service's health check runs in its container with its certificate: ``Bus(identity=...)``). A peer without a
certificate of that CA opens no link at all.

Every session carries the same access control. The ACL says, for the keys whose misuse moves the robot, stops it or
speaks for another service, which identities may publish or answer on them (:data:`OWNED`) and which may ask them
(:data:`ASKED`); everyone else's message is dropped where it arrives (the router, or the peer it reached directly).
Keys not listed are open to every identity of the cell: any of them holds a certificate only this CA issued.

``cell certs DIR`` (:func:`issue`) makes the CA, a certificate per identity and the router's configuration for the
official ``eclipse/zenoh`` image.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from services.common.files import write_atomic

CA_FILE = "ca.pem"
CA_KEY_FILE = "ca.key"
ROUTER = "router"
# Every identity a certificate is issued for: the router, the services, the simulator's camera process, the
# launcher, and the tools of people and benches (``tools``, ``bench``). No other name gets a certificate.
SERVICES = ("egm_gateway", "motion", "ft", "vision", "process", "api", "opcua", "viz", "sim_robot")
IDENTITIES = (ROUTER, *SERVICES, "sim_cameras", "launcher", "tools", "bench")

PUBLISH = ("put", "delete", "declare_queryable", "reply")  # what an owner alone does on its keys
ASK = ("query",)
TOKEN = ("liveliness_token",)

# key expression below cell/<id>/v1 -> who alone publishes on it or answers it
OWNED: dict[str, tuple[str, ...]] = {
    "egm_gateway/**": ("egm_gateway",),  # robot state, controller state, EGM stats, its stop; io and arm answered
    "motion/robot/command": ("motion",),
    "motion/goal": ("motion",),
    "motion/plan": ("motion",),
    "motion/plan/made": ("motion",),
    "motion/scene": ("motion",),
    "motion/scene/state": ("motion",),
    "motion/status": ("motion",),
    "motion/health": ("motion",),
    "motion/servo/pbvs": ("vision",),
    "motion/servo/compliance": ("ft",),
    "motion/limit/vacuum": ("process",),
    "motion/teleop": ("api",),
    "motion/speed": ("api",),
    "ft/**": ("ft",),
    "vision/**": ("vision",),
    "process/**": ("process",),
    "vacuum/**": ("process",),  # the vacuum watch's protective stop
    "camera/*/image": ("sim_cameras",),
    "camera/*/trigger": ("sim_cameras",),
    "camera/*/preview": ("vision",),
    "sim/**": ("sim_robot",),
    **{f"{s}/**": (s,) for s in ("api", "opcua", "viz", "sim_robot", "sim_cameras", "launcher")},
}

# key expression -> who alone may query it: what moves the robot, changes the job or the force reading
ASKED: dict[str, tuple[str, ...]] = {
    "motion/goal": ("process", "api", "ft"),  # ft: the load identification's poses
    "motion/plan": ("process", "api"),
    "motion/scene": ("process", "api"),
    "egm_gateway/io": ("process",),
    "egm_gateway/arm": ("motion",),
    "ft/identify": ("api", "launcher"),
    "ft/payload": ("process", "api", "launcher"),
    "ft/guard": ("process",),
    "ft/compliance": ("process",),
    "vision/localise": ("process",),
    "vision/pbvs/**": ("process",),
    "process/command": ("api", "opcua", "launcher", "tools", "bench"),
    "process/jobs": ("api", "opcua", "tools", "bench"),
    "sim/fault": ("tools", "bench"),
    "camera/*/trigger": ("vision", "api", "bench"),
}


# The other end shows a certificate too. Names are not checked: the CA is the cell's own and issues one certificate
# per identity whatever the host (a container's name, a plant address); the access control works on the identity.
MUTUAL = {"enable_mtls": True, "verify_name_on_connect": False}


class SecurityError(ValueError):
    """The bus's certificates or their directory are missing or wrong."""


def tls_block(tls_dir: str, identity: str) -> dict[str, Any]:
    """Zenoh's ``transport/link/tls``: the cell's CA, ``identity``'s certificate both ways, the peer's required."""
    paths = tls_paths(tls_dir, identity)
    for f in (paths["root_ca_certificate"], paths["listen_certificate"], paths["listen_private_key"]):
        if not Path(f).is_file():
            raise SecurityError(f"bus.tls_dir {tls_dir}: no {Path(f).name} for {identity!r} (make the cell's "
                                f"certificates with `cell certs {tls_dir}`)")
    return paths | MUTUAL


def tls_paths(tls_dir: str, identity: str) -> dict[str, str]:
    d = Path(tls_dir)
    key, cert = str(d / f"{identity}.key"), str(d / f"{identity}.pem")
    return {"root_ca_certificate": str(d / CA_FILE), "listen_private_key": key, "listen_certificate": cert,
            "connect_private_key": key, "connect_certificate": cert}


def access_control(identities: Sequence[str] = IDENTITIES) -> dict[str, Any]:
    """Zenoh's ``access_control``: each entry of :data:`OWNED` and :data:`ASKED` denies its messages to every other
    identity, on the way in (where a message arrives: the router, or the peer it reached directly). The router's own
    links are not checked again: what it forwards was checked as it came in."""
    rules, subjects, policies = [], [], []

    def deny(name: str, key: str, messages: tuple[str, ...], allowed: Iterable[str]) -> None:
        # never the router: it forwards the others' messages (each checked where it entered the router)
        others = [i for i in identities if i not in set(allowed) and i != ROUTER]
        if not others:
            return
        rules.append({"id": name, "permission": "deny", "flows": ["ingress"], "messages": list(messages),
                      "key_exprs": [f"cell/*/v1/{key}"]})
        subjects.append({"id": name, "cert_common_names": others})
        policies.append({"rules": [name], "subjects": [name]})

    for i, (key, owners) in enumerate(OWNED.items()):
        deny(f"owned-{i}", key, PUBLISH, owners)
    for i, (key, askers) in enumerate(ASKED.items()):
        deny(f"asked-{i}", key, ASK, askers)
    for s in identities:  # a service's liveliness token (and its singleton claim) is its own
        if s != ROUTER:
            deny(f"alive-{s}", f"alive/{s}", TOKEN, (s,))
            deny(f"claim-{s}", f"alive/{s}/**", TOKEN, (s,))
    return {"enabled": True, "default_permission": "allow", "rules": rules, "subjects": subjects, "policies": policies}


# ---- issuing --------------------------------------------------------------------------------------------------


def issue(out: Path, hosts: Sequence[str] = (), days: int = 825, names: Sequence[str] = IDENTITIES) -> list[Path]:
    """A CA (kept in ``out``, key readable by the owner only) and a certificate and key per identity, signed by it;
    ``zenoh-router.json5`` for the official router image (certificates under ``/run/secrets``). An existing CA is
    reused, so certificates can be added or renewed without re-issuing every one."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    unknown = sorted(set(names) - set(IDENTITIES))
    if unknown:
        raise SecurityError(f"no identity {', '.join(unknown)}: the cell's are {', '.join(IDENTITIES)}")
    out.mkdir(parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)

    def pem_key(k: Any) -> bytes:
        return bytes(k.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                     serialization.NoEncryption()))

    def public(path: Path, data: bytes) -> None:
        write_atomic(path, data)  # written 0600, as every key
        path.chmod(0o644)

    ca_cert_path, ca_key_path = out / CA_FILE, out / CA_KEY_FILE
    if ca_cert_path.exists() and ca_key_path.exists():
        ca = x509.load_pem_x509_certificate(ca_cert_path.read_bytes())
        ca_key = serialization.load_pem_private_key(ca_key_path.read_bytes(), password=None)
    else:
        ca_key = ec.generate_private_key(ec.SECP256R1())
        subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "panel-cell bus CA")])
        ca = (x509.CertificateBuilder().subject_name(subject).issuer_name(subject).public_key(ca_key.public_key())
              .serial_number(x509.random_serial_number()).not_valid_before(now)
              .not_valid_after(now + datetime.timedelta(days=3650))
              .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
              .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                           content_commitment=False, key_encipherment=False, data_encipherment=False,
                                           key_agreement=False, encipher_only=False, decipher_only=False),
                             critical=True)
              .sign(ca_key, hashes.SHA256()))
        write_atomic(ca_key_path, pem_key(ca_key))
        public(ca_cert_path, ca.public_bytes(serialization.Encoding.PEM))
    written = [ca_cert_path]
    for name in names:
        key = ec.generate_private_key(ec.SECP256R1())
        alt: list[x509.GeneralName] = [x509.DNSName(name.replace("_", "-")), x509.DNSName(name),
                                       x509.DNSName("localhost"),
                                       x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]
        for h in hosts:
            try:
                alt.append(x509.IPAddress(ipaddress.ip_address(h)))
            except ValueError:
                alt.append(x509.DNSName(h))
        cert = (x509.CertificateBuilder().subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
                .issuer_name(ca.subject).public_key(key.public_key()).serial_number(x509.random_serial_number())
                .not_valid_before(now).not_valid_after(now + datetime.timedelta(days=days))
                .add_extension(x509.SubjectAlternativeName(alt), critical=False)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                      ExtendedKeyUsageOID.CLIENT_AUTH]),
                               critical=False)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .sign(ca_key, hashes.SHA256()))  # type: ignore[arg-type]
        public(out / f"{name}.pem", cert.public_bytes(serialization.Encoding.PEM))
        write_atomic(out / f"{name}.key", pem_key(key))
        written.append(out / f"{name}.pem")
    router = router_config("/run/secrets", ["tls/0.0.0.0:7447"])
    public(out / "zenoh-router.json5", (json.dumps(router, indent=2) + "\n").encode())
    written.append(out / "zenoh-router.json5")
    return written


def router_config(tls_dir: str, listen: list[str]) -> dict[str, Any]:
    """The router's whole configuration as a file, for the official ``eclipse/zenoh`` image (``--config``)."""
    return {"mode": "router", "listen": {"endpoints": listen}, "scouting": {"multicast": {"enabled": False}},
            "adminspace": {"enabled": False},
            "transport": {"link": {"tls": tls_paths(tls_dir, ROUTER) | MUTUAL}},
            "access_control": access_control()}
