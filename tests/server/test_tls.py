"""TLS and mutual TLS (--tls-cert, --tls-key, --tls-client-ca), certificate
reloading, and the plaintext rule: plaintext only on loopback unless
--plaintext is given."""

import os
import shutil
import signal
import subprocess
import time

import grpc
import pytest

import jlserver
import jltls
from jlserver import IDENTITY, SERVING, batch, health_pb2, health_pb2_grpc, pb

pytestmark = pytest.mark.skipif(shutil.which(jltls.OPENSSL) is None,
                                reason="the openssl CLI is not installed")


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    return jltls.make_pki(tmp_path_factory.mktemp("pki"))


def tls_args(pki, server="server", client_ca=None):
    args = ["--tls-cert", str(pki.path(f"{server}.pem")),
            "--tls-key", str(pki.path(f"{server}.key"))]
    if client_ca is not None:
        args += ["--tls-client-ca", str(pki.path(f"{client_ca}.pem"))]
    return args


def health(address, credentials, timeout=5):
    """The health status over a fresh channel; the grpc.RpcError's code when
    the call fails."""
    with jlserver.make_channel(address, credentials) as channel:
        try:
            return health_pb2_grpc.HealthStub(channel).Check(
                health_pb2.HealthCheckRequest(), timeout=timeout).status
        except grpc.RpcError as e:
            return e.code()


def test_tls_serves_and_refuses_plaintext_clients(make_server, pki):
    s = make_server(args=tls_args(pki), credentials=pki.credentials())
    stored = jlserver.put(s, jlserver.simple_set("tls"))
    assert stored.version == 1
    r = s.constraints().Evaluate(batch(1, "tls", [[IDENTITY]]), timeout=10)
    assert r.seq == 1 and r.limit_set_version == 1
    results = list(s.constraints().Stream(
        iter([batch(i, "tls", [[IDENTITY]]) for i in range(5)]), timeout=10))
    assert [r.seq for r in results] == list(range(5))
    # A plaintext client gets nowhere, nor does one that trusts another CA.
    assert health(s.address, None) == grpc.StatusCode.UNAVAILABLE
    assert (health(s.address, pki.credentials(ca="rogue"))
            == grpc.StatusCode.UNAVAILABLE)
    assert health(s.address, pki.credentials()) == SERVING
    assert "listening on" in s.log() and "TLS (" in s.log()


def test_mutual_tls_requires_a_client_certificate_from_the_ca(make_server, pki):
    s = make_server(args=tls_args(pki, client_ca="ca"),
                    credentials=pki.credentials(client="client"))
    jlserver.put(s, jlserver.simple_set("m"))
    assert health(s.address, pki.credentials(client="client")) == SERVING
    # No client certificate, or one another CA signed: the handshake fails.
    for creds in (pki.credentials(), pki.credentials(client="rogue_client")):
        with jlserver.make_channel(s.address, creds) as channel:
            stub = jlserver.pb_grpc.ConstraintsStub(channel)
            code, _ = jlserver.rpc_code(stub.Evaluate,
                                        batch(1, "m", [[IDENTITY]]), timeout=5)
            assert code == grpc.StatusCode.UNAVAILABLE
        assert health(s.address, creds) == grpc.StatusCode.UNAVAILABLE
    assert "mutual TLS" in s.log()


def test_renewed_certificate_is_served_without_restart(make_server, pki,
                                                       tmp_path):
    cert, key = tmp_path / "live.pem", tmp_path / "live.key"
    shutil.copy(pki.path("server.pem"), cert)
    shutil.copy(pki.path("server.key"), key)
    s = make_server(args=["--tls-cert", str(cert), "--tls-key", str(key),
                          "--reload-interval-s", "1"],
                    credentials=pki.credentials())
    assert health(s.address, pki.credentials(ca="rogue")) != SERVING
    # Renewal: the key first, then the certificate, each renamed into place.
    for src, dst in ((pki.path("rogue_server.key"), key),
                     (pki.path("rogue_server.pem"), cert)):
        shutil.copy(src, str(dst) + ".new")
        os.replace(str(dst) + ".new", dst)
    deadline = time.monotonic() + 15
    while health(s.address, pki.credentials(ca="rogue")) != SERVING:
        assert time.monotonic() < deadline, "the new certificate is not served"
        time.sleep(0.2)
    assert health(s.address, pki.credentials()) == grpc.StatusCode.UNAVAILABLE


def run_server(args, env=None, timeout=20):
    return subprocess.run([jlserver.SERVER_BIN, *args], capture_output=True,
                          text=True, timeout=timeout,
                          env=dict(os.environ, **(env or {})))


@pytest.mark.parametrize("listen", ["0.0.0.0:{port}", "[::]:{port}",
                                    ":{port}"])
def test_plaintext_is_refused_off_loopback(tmp_path, listen):
    address = listen.format(port=jlserver.free_port())
    r = run_server(["--listen", address, "--data-dir", str(tmp_path / "d")])
    assert r.returncode == 2, r
    assert "refusing to serve plaintext" in r.stderr
    assert "--plaintext" in r.stderr
    assert not (tmp_path / "d").exists()  # refused before touching the store


@pytest.mark.parametrize("how", ["flag", "env"])
def test_plaintext_when_asked(tmp_path, how):
    port = jlserver.free_port()
    args = ["--data-dir", str(tmp_path / "d"), "--listen", f"0.0.0.0:{port}"]
    env = dict(os.environ)
    if how == "flag":
        args.append("--plaintext")
    else:
        env["JOINTLIMITS_PLAINTEXT"] = "true"
    s = jlserver.ServerProcess(tmp_path / "d", args=args, use_flags=False,
                               env=env, log_path=tmp_path / "s.log")
    s.address = f"127.0.0.1:{port}"
    with open(s.log_path, "ab") as log:
        s.proc = subprocess.Popen([jlserver.SERVER_BIN, *args], stdout=log,
                                  stderr=subprocess.STDOUT, env=env)
    try:
        assert s.wait_serving(20), s.log()
        assert "plaintext (--plaintext)" in s.log()
    finally:
        s.kill()


def test_loopback_plaintext_needs_no_flag(server):
    # The fixture's server: 127.0.0.1, no TLS flags (as `make run`).
    assert server.health_status() == SERVING
    assert "plaintext (loopback only" in server.log()


@pytest.mark.parametrize("args", [
    ["--tls-cert", "c.pem"],
    ["--tls-key", "k.pem"],
    ["--tls-client-ca", "ca.pem"],
    ["--tls-cert", "c.pem", "--tls-key", "k.pem", "--plaintext"],
])
def test_inconsistent_tls_flags_are_usage_errors(tmp_path, args):
    r = run_server(args + ["--data-dir", str(tmp_path / "d")])
    assert r.returncode == 2, r


@pytest.mark.parametrize("cert,key,ca,words", [
    ("missing.pem", "server.key", None, ["--tls-cert", "cannot read"]),
    ("server.pem", "missing.key", None, ["--tls-key", "cannot read"]),
    ("server.pem", "client.key", None, ["is not the key"]),
    ("garbage.pem", "server.key", None, ["--tls-cert", "no PEM certificate"]),
    ("server.pem", "garbage.pem", None, ["--tls-key", "no unencrypted PEM"]),
    ("server.pem", "server.key", "garbage.pem", ["--tls-client-ca"]),
    ("server.key", "server.key", None, ["--tls-cert", "no PEM certificate"]),
])
def test_bad_tls_files_stop_the_start(tmp_path, pki, cert, key, ca, words):
    (pki.dir / "garbage.pem").write_text("-----BEGIN CERTIFICATE-----\nnope\n")
    args = ["--listen", f"127.0.0.1:{jlserver.free_port()}",
            "--data-dir", str(tmp_path / "d"),
            "--tls-cert", str(pki.path(cert)), "--tls-key", str(pki.path(key))]
    if ca is not None:
        args += ["--tls-client-ca", str(pki.path(ca))]
    r = run_server(args)
    assert r.returncode == 1, r
    for w in words:
        assert w in r.stderr, r.stderr


def test_tokens_over_tls(make_server, pki, tmp_path):
    tokens = tmp_path / "tokens"
    tokens.write_text("ops admin tls-admin-token-0123456789\n")
    tokens.chmod(0o600)
    s = make_server(args=tls_args(pki, client_ca="ca") +
                    ["--tokens", str(tokens)],
                    credentials=pki.credentials(client="client"),
                    token="tls-admin-token-0123456789")
    assert jlserver.put(s, jlserver.simple_set("t")).version == 1
    with jlserver.make_channel(s.address,
                               pki.credentials(client="client")) as channel:
        code, _ = jlserver.rpc_code(
            jlserver.pb_grpc.LimitSetsStub(channel).ListLimitSets,
            pb.ListLimitSetsRequest(), timeout=5)
    assert code == grpc.StatusCode.UNAUTHENTICATED


@pytest.mark.parametrize("value,serves", [("", True), ("false", True),
                                          ("0", True), ("true", False)])
def test_plaintext_env_with_tls(make_server, pki, value, serves):
    """The image sets JOINTLIMITS_PLAINTEXT=true; TLS users unset it."""
    env = dict(os.environ, JOINTLIMITS_PLAINTEXT=value)
    s = make_server(args=tls_args(pki), env=env, credentials=pki.credentials(),
                    start=False)
    s.start(expect_serving=serves)
    if serves:
        assert health(s.address, pki.credentials()) == SERVING
    else:
        assert s.proc.wait(20) == 2
        assert "exclude each other" in s.log()


def test_plaintext_health_port_beside_mutual_tls(make_server, pki):
    port = jlserver.free_port()
    # (gRPC's health service ends Watch calls only at the shutdown deadline.)
    s = make_server(args=tls_args(pki, client_ca="ca") +
                    ["--health-listen", f"127.0.0.1:{port}",
                     "--shutdown-timeout-s", "1"],
                    credentials=pki.credentials(client="client"))
    health_address = f"127.0.0.1:{port}"
    assert health(health_address, None) == SERVING
    # Only health there: the services answer UNIMPLEMENTED.
    with jlserver.make_channel(health_address) as channel:
        code, _ = jlserver.rpc_code(
            jlserver.pb_grpc.LimitSetsStub(channel).ListLimitSets,
            pb.ListLimitSetsRequest(), timeout=5)
        assert code == grpc.StatusCode.UNIMPLEMENTED
    # The main port still wants TLS and a client certificate.
    assert health(s.address, None) == grpc.StatusCode.UNAVAILABLE
    assert health(s.address, pki.credentials()) == grpc.StatusCode.UNAVAILABLE
    # It drains with the server.
    watch = jlserver.health_pb2_grpc.HealthStub(
        jlserver.make_channel(health_address)).Watch(
            health_pb2.HealthCheckRequest(), timeout=20)
    assert next(watch).status == SERVING
    s.proc.send_signal(signal.SIGTERM)
    statuses = []
    try:
        for r in watch:
            statuses.append(r.status)
    except grpc.RpcError:
        pass
    assert jlserver.NOT_SERVING in statuses, statuses
    assert s.proc.wait(15) == 0
    assert "health only, plaintext, on" in s.log()
