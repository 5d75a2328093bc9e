"""Test PKI for the TLS tests: CAs and certificates made with Debian's
openssl CLI (EC P-256, valid for a day), and channel credentials from them."""

import subprocess
from dataclasses import dataclass
from pathlib import Path

import grpc

OPENSSL = "openssl"


def _run(*args, cwd):
    subprocess.run([OPENSSL, *args], cwd=str(cwd), check=True,
                   capture_output=True, timeout=60)


def make_ca(d, name):
    """d/<name>.pem and d/<name>.key: a self-signed CA."""
    _run("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256",
         "-nodes", "-keyout", f"{name}.key", "-out", f"{name}.pem", "-days", "1",
         "-subj", f"/CN={name}",
         "-addext", "basicConstraints=critical,CA:TRUE",
         "-addext", "keyUsage=critical,keyCertSign,cRLSign", cwd=d)
    return d / f"{name}.pem", d / f"{name}.key"


def make_cert(d, name, ca, server):
    """d/<name>.pem and d/<name>.key signed by `ca` (a make_ca name): a
    server certificate for 127.0.0.1 and localhost, or a client one."""
    ext = d / f"{name}.ext"
    if server:
        ext.write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n"
                       "extendedKeyUsage=serverAuth\n")
    else:
        ext.write_text("extendedKeyUsage=clientAuth\n")
    _run("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256",
         "-nodes", "-keyout", f"{name}.key", "-out", f"{name}.csr",
         "-subj", f"/CN={name}", cwd=d)
    _run("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem",
         "-CAkey", f"{ca}.key", "-CAcreateserial", "-out", f"{name}.pem",
         "-days", "1", "-extfile", ext.name, cwd=d)
    return d / f"{name}.pem", d / f"{name}.key"


@dataclass
class Pki:
    dir: Path

    def path(self, name):
        return self.dir / name

    def read(self, name):
        return (self.dir / name).read_bytes()

    def credentials(self, ca="ca", client=None):
        """Channel credentials trusting `ca`, presenting `client`'s
        certificate when given."""
        if client is None:
            return grpc.ssl_channel_credentials(
                root_certificates=self.read(f"{ca}.pem"))
        return grpc.ssl_channel_credentials(
            root_certificates=self.read(f"{ca}.pem"),
            private_key=self.read(f"{client}.key"),
            certificate_chain=self.read(f"{client}.pem"))


def make_pki(d):
    """ca signs server and client; rogue (another CA) signs rogue_server and
    rogue_client."""
    d = Path(d)
    d.mkdir(parents=True, exist_ok=True)
    make_ca(d, "ca")
    make_ca(d, "rogue")
    make_cert(d, "server", "ca", server=True)
    make_cert(d, "client", "ca", server=False)
    make_cert(d, "rogue_server", "rogue", server=True)
    make_cert(d, "rogue_client", "rogue", server=False)
    return Pki(d)
