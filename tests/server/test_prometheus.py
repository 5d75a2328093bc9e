"""A real Prometheus (Debian's `prometheus`, installed by
scripts/install-deps.sh) scrapes a real server; the counters it reads back
through its HTTP query API equal the traffic sent."""

import json
import os
import shutil
import subprocess
import time
import urllib.parse
import urllib.request

import numpy as np

import jlserver
from jlserver import IDENTITY, batch, put, status_bytes

PROMETHEUS = shutil.which("prometheus") or "/usr/bin/prometheus"


class Prometheus:
    """A Prometheus process scraping `targets` every second, on a free
    loopback port, its data in `directory`."""

    def __init__(self, directory, targets):
        self.directory = directory
        self.config = directory / "prometheus.yml"
        self.config.write_text(
            "global:\n"
            "  scrape_interval: 1s\n"
            "  scrape_timeout: 1s\n"
            "scrape_configs:\n"
            "  - job_name: jointlimits\n"
            "    static_configs:\n"
            f"      - targets: {json.dumps(targets)}\n")
        self.proc = None
        self.log_path = directory / "prometheus.log"

    def start(self, timeout=60):
        assert os.access(PROMETHEUS, os.X_OK), (
            f"{PROMETHEUS} not found: scripts/install-deps.sh installs "
            "Debian's prometheus package")
        for _ in range(5):
            self.address = f"127.0.0.1:{jlserver.free_port()}"
            with open(self.log_path, "ab") as log:
                self.proc = subprocess.Popen(
                    [PROMETHEUS, f"--config.file={self.config}",
                     f"--storage.tsdb.path={self.directory / 'tsdb'}",
                     f"--web.listen-address={self.address}",
                     "--storage.tsdb.retention.time=1h", "--log.level=warn"],
                    stdout=log, stderr=subprocess.STDOUT)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and self.proc.poll() is None:
                try:
                    with urllib.request.urlopen(
                            f"http://{self.address}/-/ready", timeout=2) as r:
                        if r.status == 200:
                            return self
                except OSError:
                    pass
                time.sleep(0.1)
            if self.proc.poll() is None:
                break
        raise AssertionError("prometheus did not start:\n" + self.log())

    def log(self):
        return self.log_path.read_text(errors="replace")

    def query(self, expr):
        """The value of an instant query's single sample, or None."""
        url = (f"http://{self.address}/api/v1/query?"
               + urllib.parse.urlencode({"query": expr}))
        with urllib.request.urlopen(url, timeout=10) as r:
            body = json.load(r)
        assert body["status"] == "success", body
        result = body["data"]["result"]
        assert len(result) <= 1, result
        return float(result[0]["value"][1]) if result else None

    def wait_for(self, expected, timeout=90):
        """Polls until every query gives its expected value (never more);
        returns the last values."""
        deadline = time.monotonic() + timeout
        while True:
            got = {expr: self.query(expr) for expr in expected}
            for expr, value in got.items():
                assert value is None or value <= expected[expr], (expr, got)
            if got == expected:
                return got
            assert time.monotonic() < deadline, (
                f"prometheus never read {expected}; last {got}\n" + self.log())
            time.sleep(0.25)

    def stop(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def test_prometheus_reads_back_the_traffic(make_server, tmp_path):
    server = make_server(metrics=True)
    prom = Prometheus(tmp_path, [f"127.0.0.1:{server.metrics_port()}"])
    prom.start()
    try:
        put(server, jlserver.simple_set("prom", joints=3))
        rng = np.random.default_rng(7)
        outside = jlserver.swing_twist_quat(45, 70)  # swing outside only
        frames = swing = 0
        for i in range(12):
            rot = np.tile(IDENTITY, (i + 1, 3, 1))
            rot[:, i % 3] = outside
            if i % 4 == 0:
                rot[rng.integers(0, i + 1), :] = outside
            r = server.constraints().Evaluate(batch(i, "prom", rot),
                                              timeout=10)
            frames += i + 1
            swing += int(np.count_nonzero(status_bytes(r) & 1))
        stream = [batch(i, "prom", np.tile(outside, (5, 3, 1)))
                  for i in range(6)]
        assert len(list(server.constraints().Stream(iter(stream),
                                                    timeout=20))) == 6
        frames += 30
        swing += 90
        job = 'job="jointlimits"'
        evaluate = f'{job},grpc_method="Evaluate"'
        prom.wait_for({
            f'up{{{job}}}': 1,
            f'jointlimits_frames_evaluated_total{{{job},limit_set="prom"}}':
                frames,
            f'jointlimits_rotations_evaluated_total{{{job},limit_set="prom"}}':
                3 * frames,
            f'jointlimits_rotations_outside_total{{{job},limit_set="prom",'
            f'kind="swing"}}': swing,
            f'jointlimits_rotations_outside_total{{{job},limit_set="prom",'
            f'kind="twist"}}': 0,
            f'grpc_server_handled_total{{{evaluate},grpc_code="OK"}}': 12,
            f'grpc_server_msg_received_total{{{job},grpc_method="Stream"}}': 6,
            f'jointlimits_store_writes_total{{{job},op="put",result="ok"}}': 1,
            f'jointlimits_limit_sets{{{job}}}': 1,
        })
        # A histogram Prometheus can take quantiles of.
        p99 = prom.query(
            f'histogram_quantile(0.99, sum by (le) '
            f'(grpc_server_handling_seconds_bucket{{{evaluate}}}))')
        assert p99 is not None and 0 < p99 <= 10, p99
    finally:
        prom.stop()


def _dashboard():
    import importlib.util
    path = jlserver.SOURCE_DIR / "docker" / "grafana" / "check_dashboard.py"
    spec = importlib.util.spec_from_file_location("check_dashboard", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    dash = json.loads(module.DEFAULT.read_text())
    return module, dash


def test_every_dashboard_query_answers(make_server, tmp_path):
    """Each query of docker/grafana's dashboard, run by a real Prometheus on
    a real server's metrics, is valid PromQL and finds series: the names and
    labels it uses are the server's."""
    check, dash = _dashboard()
    assert check.check(dash) == []
    server = make_server(metrics=True)
    prom = Prometheus(tmp_path, [f"127.0.0.1:{server.metrics_port()}"])
    prom.start()
    try:
        put(server, jlserver.simple_set("dash", joints=2))
        outside = jlserver.swing_twist_quat(0, 80, 120)
        for i in range(5):
            server.constraints().Evaluate(
                batch(i, "dash", np.tile(outside, (4, 2, 1))), timeout=10)
        list(server.constraints().Stream(
            iter([batch(1, "dash", [[IDENTITY, IDENTITY]]),
                  batch(2, "dash", [[IDENTITY]])]), timeout=20))
        prom.wait_for({'jointlimits_frames_evaluated_total{limit_set="dash"}':
                       21})
        time.sleep(2.5)  # more scrapes after the traffic, for rate()
        empty = []
        for title, expr in check.queries(dash, rate_interval="30s",
                                         job="jointlimits"):
            url = (f"http://{prom.address}/api/v1/query?"
                   + urllib.parse.urlencode({"query": expr}))
            with urllib.request.urlopen(url, timeout=10) as r:
                body = json.load(r)
            assert body["status"] == "success", (title, expr, body)
            if not body["data"]["result"]:
                empty.append((title, expr))
        assert not empty, f"queries that found no series: {empty}"
    finally:
        prom.stop()


def test_the_dashboard_check_rejects_broken_dashboards():
    check, dash = _dashboard()
    broken = {
        "overlap": lambda d: d["panels"][1]["gridPos"].update(x=0, y=0),
        "repeated id": lambda d: d["panels"][1].update(id=d["panels"][0]["id"]),
        "unbalanced": lambda d: d["panels"][0]["targets"][0].update(
            expr="sum(rate(x[1m])"),
        "undefined variable": lambda d: d["panels"][0]["targets"][0].update(
            expr="up{job=\"$nope\"}"),
        "off the grid": lambda d: d["panels"][0]["gridPos"].update(x=20, w=8),
        "no datasource variable": lambda d: d["templating"]["list"].pop(0),
    }
    for name, mutate in broken.items():
        d = json.loads(json.dumps(dash))
        mutate(d)
        assert check.check(d), f"the check accepted a dashboard with {name}"
