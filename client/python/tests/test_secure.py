"""The Python client against a secured server: TLS, mutual TLS, bearer
tokens (good, wrong, read scope refused a Put, removed after a reload), and
every conformance vector over mutual TLS with a token."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import grpc
import pytest

import jointlimits
from jointlimits import JointLimitsError, Tls

import test_vectors as tv
from conftest import Server

SOURCE = Path(os.environ.get("JOINTLIMITS_SOURCE_DIR",
                             Path(__file__).resolve().parents[3]))
sys.path.insert(0, str(SOURCE / "tests" / "server"))
import jltls  # noqa: E402  (the server tests' PKI, made with openssl)

READ = "read-token-0123456789abcdef"
ADMIN = "admin-token-0123456789abcdef"
WRONG = "wrong-token-0123456789abcdef"
SET = {"name": "sec", "joints": [{"joint": "j", "ellipse": {
    "halfAngleXDeg": 30, "halfAngleYDeg": 30}}]}
FRAME = [[[0.0, 0.0, 0.0, 1.0]]]


def write_tokens(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.chmod(0o600)
    os.replace(tmp, path)


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    return jltls.make_pki(tmp_path_factory.mktemp("pki"))


@pytest.fixture(scope="module")
def tls_server(pki, tmp_path_factory):
    """TLS, no client certificate asked, no tokens."""
    s = Server(tmp_path_factory.mktemp("tls") / "data",
               args=["--tls-cert", str(pki.path("server.pem")),
                     "--tls-key", str(pki.path("server.key"))],
               tls=Tls(ca=pki.path("ca.pem"))).start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def tokens(tmp_path_factory):
    path = tmp_path_factory.mktemp("tokens") / "tokens"
    write_tokens(path, f"reader read {READ}\nops admin {ADMIN}\n")
    return path


@pytest.fixture(scope="module")
def mtls_server(pki, tokens, tmp_path_factory):
    """Mutual TLS and tokens, the token file reread every 0.1 s."""
    s = Server(tmp_path_factory.mktemp("mtls") / "data",
               args=["--tls-cert", str(pki.path("server.pem")),
                     "--tls-key", str(pki.path("server.key")),
                     "--tls-client-ca", str(pki.path("ca.pem")),
                     "--tokens", str(tokens), "--reload-interval-s", "0.1"],
               tls=mtls(pki), token=ADMIN).start()
    yield s
    s.stop()


def mtls(pki, client="client"):
    return Tls(ca=pki.path("ca.pem"), cert=pki.path(f"{client}.pem"),
               key=pki.path(f"{client}.key"))


def test_tls_with_the_servers_ca(tls_server, pki):
    with jointlimits.Client(tls_server.addr, tls=Tls(ca=pki.path("ca.pem"))) as c:
        assert c.put(SET).version >= 1
        assert c.evaluate("sec", FRAME).status.tolist() == [[0]]
    # The CA as bytes, and the name the certificate carries.
    with jointlimits.Client(tls_server.addr, tls=Tls(
            ca=pki.read("ca.pem"), server_name="localhost")) as c:
        assert [s.name for s in c.list()] == ["sec"]


@pytest.mark.parametrize("tls", ["rogue_ca", "wrong_name", "plaintext"])
def test_tls_that_does_not_match_fails(tls_server, pki, tls):
    option = {"rogue_ca": Tls(ca=pki.path("rogue.pem")),
              "wrong_name": Tls(ca=pki.path("ca.pem"),
                                server_name="wrong.example"),
              "plaintext": None}[tls]
    with jointlimits.Client(tls_server.addr, timeout=5, tls=option) as c:
        with pytest.raises(JointLimitsError) as e:
            c.list()
    assert e.value.code == grpc.StatusCode.UNAVAILABLE


def test_tls_files_that_cannot_be_read(tmp_path):
    with pytest.raises(ValueError, match="Tls.ca: cannot read"):
        jointlimits.Client("127.0.0.1:1", tls=Tls(ca=tmp_path / "none.pem"))
    with pytest.raises(ValueError, match="cert and key go together"):
        jointlimits.Client("127.0.0.1:1", tls=Tls(cert=b"x"))


def test_mtls_needs_a_client_certificate(mtls_server, pki):
    with jointlimits.Client(mtls_server.addr, tls=mtls(pki), token=ADMIN) as c:
        assert c.put(SET).name == "sec"
    for tls in (Tls(ca=pki.path("ca.pem")), mtls(pki, "rogue_client")):
        with jointlimits.Client(mtls_server.addr, timeout=5, tls=tls,
                                token=ADMIN) as c:
            with pytest.raises(JointLimitsError) as e:
                c.list()
        assert e.value.code == grpc.StatusCode.UNAVAILABLE


def test_tokens(mtls_server, pki):
    with jointlimits.Client(mtls_server.addr, tls=mtls(pki), token=ADMIN) as c:
        c.put(SET)
    with jointlimits.Client(mtls_server.addr, tls=mtls(pki), token=WRONG) as c:
        assert "hidden" in repr(c) and WRONG not in repr(c)
        with pytest.raises(JointLimitsError) as e:
            c.evaluate("sec", FRAME)
        assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
        assert WRONG not in str(e.value)
        with pytest.raises(JointLimitsError) as e:
            list(c.stream([jointlimits.Batch("sec", FRAME)]))
        assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
    with jointlimits.Client(mtls_server.addr, tls=mtls(pki)) as c:
        with pytest.raises(JointLimitsError) as e:
            c.list()
        assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
    with jointlimits.Client(mtls_server.addr, tls=mtls(pki), token=READ) as c:
        assert c.evaluate("sec", FRAME).status.tolist() == [[0]]
        assert [r.seq for r in c.stream([jointlimits.Batch("sec", FRAME)] * 3)] \
            == [1, 2, 3]
        with pytest.raises(JointLimitsError) as e:
            c.put(SET)
        assert e.value.code == grpc.StatusCode.PERMISSION_DENIED
        with pytest.raises(JointLimitsError) as e:
            c.delete("sec")
        assert e.value.code == grpc.StatusCode.PERMISSION_DENIED
    with pytest.raises(ValueError, match="token"):
        jointlimits.Client(mtls_server.addr, token="two words")


def test_a_token_removed_by_a_reload_is_refused(mtls_server, pki, tokens):
    with jointlimits.Client(mtls_server.addr, tls=mtls(pki), token=READ) as c:
        c.list()
        write_tokens(tokens, f"ops admin {ADMIN}\n")
        try:
            deadline = time.monotonic() + 20
            while True:
                try:
                    c.list()
                except JointLimitsError as e:
                    assert e.code == grpc.StatusCode.UNAUTHENTICATED
                    break
                assert time.monotonic() < deadline, "the token still works"
                time.sleep(0.05)
        finally:
            write_tokens(tokens, f"reader read {READ}\nops admin {ADMIN}\n")


def test_conformance_vectors_over_mtls_with_a_token(mtls_server, pki):
    """Every vector through a mutual-TLS channel with a token, judged by the
    one checker exactly as test_vectors.py judges the plaintext runs."""
    assert len(tv.FILES) >= 20
    with jointlimits.Client(mtls_server.addr, timeout=30, tls=mtls(pki),
                            token=ADMIN) as c:
        for path in tv.FILES:
            v = tv.vector_check.load_vector(path)
            v.name = path.stem
            c.put(v.limit_set)
            r = c.evaluate(v.limit_set["name"], v.rotations, clamp=v.clamp,
                           projection=tv._projection(v.projection),
                           report_excess=v.report_excess)
            tv._judge(v, tv._got(c, v, r, "evaluate over mTLS"))
