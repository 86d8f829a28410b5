"""A study's cluster settings: TLS for a ``tls://`` scheduler, and the command that resumes a study.

A scheduler on a shared network is reached over TLS (``dask scheduler --protocol tls
--tls-ca-file … --tls-cert … --tls-key …``; Dask's TLS is mutual: the client shows a
certificate the scheduler's CA signed). :func:`tls_security` makes the client's
``distributed.security.Security`` from ``--tls-ca-file``, ``--tls-cert`` and ``--tls-key``, or,
where they are left out, from Dask's own config (``distributed.comm.tls.ca-file``,
``distributed.comm.tls.client.cert``, ``distributed.comm.tls.client.key``, e.g. the
``DASK_DISTRIBUTED__COMM__TLS__CA_FILE`` variable), and refuses a ``tls://`` address without
them, a file that does not exist or does not load, and TLS files for another address, before
anything starts. :func:`resume_command` is the command line that resumes an interrupted study
(the store skips the finished rows).
"""

from __future__ import annotations

import os
import shlex
import ssl
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: the options' names, in the order of ``tls_security``'s arguments
TLS_OPTIONS = ("--tls-ca-file", "--tls-cert", "--tls-key")
#: where Dask's config keeps each (a value holding a newline is the PEM text itself)
TLS_CONFIG = (
    "distributed.comm.tls.ca-file",
    "distributed.comm.tls.client.cert",
    "distributed.comm.tls.client.key",
)


def is_tls(address: str) -> bool:
    """Whether ``address`` names a scheduler reached over TLS (``tls://host:port``)."""
    return address.strip().lower().startswith("tls://")


def tls_security(address: str, ca_file: str = "", cert: str = "", key: str = "") -> Any:
    """The client's security for ``address``: None for a ``tcp://`` one or a local cluster.

    Args:
        address: the scheduler (``--address``; "" for a local cluster).
        ca_file: the CA certificate the scheduler's certificate is checked against (PEM file).
        cert: this client's certificate (PEM file; it may hold the key too).
        key: this client's private key (PEM file; "" when ``cert`` holds it).

    Returns:
        a ``distributed.security.Security`` requiring encryption, or None.

    Raises:
        ValueError: TLS files for an address that is not ``tls://``; a ``tls://`` address
            without a CA file and a certificate (options or Dask's config); a file that does
            not exist; a CA, certificate or key that does not load.
    """
    options = dict(zip(TLS_OPTIONS, (ca_file, cert, key), strict=True))
    if not is_tls(address):
        given = [opt for opt, value in options.items() if value]
        if given:
            raise ValueError(
                f"{', '.join(given)} need a tls:// --address (got {address or 'a local cluster'!r})"
            )
        return None
    import dask.config
    from distributed.security import Security

    values = {
        opt: value or dask.config.get(name, None) or ""
        for (opt, value), name in zip(options.items(), TLS_CONFIG, strict=True)
    }
    missing = [opt for opt in TLS_OPTIONS[:2] if not values[opt]]
    if missing:
        raise ValueError(
            f"--address {address} needs {' and '.join(missing)} (a CA file and this client's "
            f"certificate; --tls-key unless the certificate file holds the key), or Dask's config "
            f"{' and '.join(TLS_CONFIG[TLS_OPTIONS.index(m)] for m in missing)}"
        )
    for opt, value in values.items():
        if value and "\n" not in value and not Path(value).is_file():
            raise ValueError(f"{opt} {value}: no such file")
    ca_file, cert, key = values.values()
    _check_loads(ca_file, cert, key)
    return Security(
        tls_ca_file=ca_file,
        tls_client_cert=cert,
        tls_client_key=key or None,
        require_encryption=True,
    )


def _check_loads(ca_file: str, cert: str, key: str) -> None:
    """Load the CA and the certificate chain as the client will (files or PEM text).

    Raises:
        ValueError: either does not load (not PEM, a key that does not match).
    """
    pem = "\n" in ca_file
    try:
        context = ssl.create_default_context(
            ssl.Purpose.SERVER_AUTH,
            cafile=None if pem else ca_file,
            cadata=ca_file if pem else None,
        )
    except (ssl.SSLError, ValueError) as exc:
        raise ValueError(f"--tls-ca-file {_name(ca_file)}: not a CA certificate ({exc})") from None
    if "\n" in cert or "\n" in key:
        return  # PEM text from Dask's config: Dask writes it to files itself
    try:
        context.load_cert_chain(cert, key or None)
    except (ssl.SSLError, ValueError) as exc:
        raise ValueError(
            f"--tls-cert {cert}{f' / --tls-key {key}' if key else ''}: the certificate and its "
            f"key do not load ({exc})"
        ) from None


def _name(value: str) -> str:
    """A file's name, or ``<PEM text>`` for a config value holding the PEM itself."""
    return "<PEM text>" if "\n" in value else value


def resume_command(argv: Sequence[str], cwd: str | None = None) -> str:
    """The shell line that runs this study again with the same options, from the same folder.

    The launcher is the ``impact_study`` executable when that is what runs, else this Python
    with ``-m impact_bringup.study``; ``argv`` are the options (without the program).
    """
    program = sys.argv[0] if sys.argv and Path(sys.argv[0]).name == "impact_study" else ""
    launcher = [program] if program else [sys.executable, "-m", "impact_bringup.study"]
    return f"cd {shlex.quote(cwd or os.getcwd())} && {shlex.join([*launcher, *argv])}"
