"""Certificates for the TLS links between routers, made with ``openssl`` (Debian's ``openssl``
command; no Python dependency): one certificate authority per deployment, one key and
certificate per router signed by it.

Each router's certificate names it (``CN=<router>``) and carries its addresses as subject
alternative names (``IP:10.0.0.5``, ``DNS:robot.local``), so the connecting router can check the
name it dialled (``verify_name_on_connect``). Keys are EC P-256; certificates are valid for
``days`` days; the CA key stays in ``ca/`` and is needed only to add a router later.
"""

from __future__ import annotations

import ipaddress
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path


class CertificateError(RuntimeError):
    """``openssl`` is missing or refused a request."""


@dataclass(frozen=True)
class RouterCertificate:
    """Where one router's TLS files are."""

    name: str
    certificate: Path
    private_key: Path


def _openssl(*args: str) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise CertificateError(
            "openssl is not installed (Debian: apt-get install openssl); it makes the TLS certificates"
        )
    result = subprocess.run([exe, *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise CertificateError(f"openssl {args[0]} failed ({result.returncode}): {result.stderr.strip()}")


def subject_alt_names(addresses: list[str]) -> str:
    """``IP:...`` for addresses, ``DNS:...`` for host names, comma-joined (openssl's syntax)."""
    if not addresses:
        raise CertificateError("a router certificate needs at least one address or host name")
    names = []
    for address in addresses:
        try:
            ipaddress.ip_address(address)
            names.append(f"IP:{address}")
        except ValueError:
            names.append(f"DNS:{address}")
    return ",".join(names)


def make_authority(directory: Path, name: str = "surrogate-ca", days: int = 825) -> Path:
    """A self-signed CA in ``directory`` (``ca.pem``, ``ca.key``); returns the certificate's path."""
    directory.mkdir(parents=True, exist_ok=True)
    key, cert = directory / "ca.key", directory / "ca.pem"
    _openssl("ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", str(key))
    _openssl(
        "req", "-x509", "-new", "-key", str(key), "-sha256", "-days", str(days), "-subj", f"/CN={name}",
        "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        "-out", str(cert),
    )  # fmt: skip
    key.chmod(0o600)
    return cert


def make_router_certificate(
    ca_directory: Path, directory: Path, name: str, addresses: list[str], days: int = 825
) -> RouterCertificate:
    """Key and certificate for router ``name`` reachable at ``addresses``, signed by the CA in
    ``ca_directory``; usable both to listen (server) and to connect (client, for mutual TLS)."""
    directory.mkdir(parents=True, exist_ok=True)
    key, cert = directory / f"{name}.key", directory / f"{name}.pem"
    san = subject_alt_names(addresses)
    with tempfile.TemporaryDirectory() as tmp:
        csr, ext = Path(tmp) / "req.csr", Path(tmp) / "ext.cnf"
        ext.write_text(
            f"subjectAltName={san}\nbasicConstraints=critical,CA:FALSE\n"
            "keyUsage=critical,digitalSignature,keyAgreement\nextendedKeyUsage=serverAuth,clientAuth\n"
        )
        _openssl("ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", str(key))
        _openssl("req", "-new", "-key", str(key), "-subj", f"/CN={name}", "-out", str(csr))
        _openssl(
            "x509", "-req", "-in", str(csr), "-CA", str(ca_directory / "ca.pem"), "-CAkey", str(ca_directory / "ca.key"),
            "-CAcreateserial", "-days", str(days), "-sha256", "-extfile", str(ext), "-out", str(cert),
        )  # fmt: skip
    key.chmod(0o600)
    return RouterCertificate(name, cert, key)
