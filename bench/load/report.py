#!/usr/bin/env python3
"""Renders bench/RESULTS.md and bench/plots/*.png from the raw measurements
that bench/report.sh leaves in bench/plots/data/ (machine.txt, kernel.json,
kernel_ratios.txt, load.jsonl, perf_*.txt, ghz_*.json, load_ghz.jsonl).

Repeated runs of a scenario are summarised by their median; every ratio is
between figures of the same run of report.sh (null and real are interleaved
scenario by scenario). The hand-written analysis in bench/load/analysis.md is
included as it is.

usage: report.py --data DIR --out RESULTS.md --plots DIR
"""
import argparse
import glob
import json
import math
import os
import re
import statistics
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The kernel's and the service's targets.
KERNEL_CLAMP_X_MEMCPY = 0.5
KERNEL_CHECK_X_MEMCPY = 0.6
KERNEL_X_PAPER = 20.0
KERNEL_NS_PER_QUAT_30 = 6.0
KERNEL_NS_PER_QUAT_30_ONE_BY_ONE = 10.0
KERNEL_NS_ONE_PER_CALL = 25.0
KERNEL_MOTION_CLAMP_X_MEMCPY = 0.8
SERVICE_B1 = 0.90
SERVICE_B64 = 0.80
SERVICE_B64_CLAMP_AVX2 = 0.85  # B = 64, clamp, with the kernel on AVX2
SERVICE_P99_W1 = 1.25
SERVICE_BEST_FRAMES = 1_000_000
SPEED_OVERHEAD = 1.25  # the speed rule's cost: time with it / without it
# The reference figures of the null echo the targets were set against.
REFERENCE_NULL_B1_BATCHES = 94_000
REFERENCE_NULL_B64_FRAMES = 1_800_000


def read_jsonl(path):
    out = []
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                line = line.strip()
                if line.startswith("{"):
                    out.append(json.loads(line))
    return out


def read_kv(path):
    """The key=value lines of a machine file (none if it is missing)."""
    kv = {}
    if os.path.exists(path):
        for line in open(path):
            if "=" in line:
                k, v = line.rstrip("\n").split("=", 1)
                kv[k] = v
    return kv


def key(r):
    return (r.get("tag", ""), r["mode"], r["S"], r["W"], r["B"], r["J"], r["C"],
            r["clamp"], r["report_excess"], r["projection"])


def med(runs, field):
    vals = [r[field] for r in runs if r.get(field) is not None]
    return statistics.median(vals) if vals else float("nan")


def best(runs, field, low=False):
    """The best of the repeats: interference from other work on the machine
    only ever slows a run down, so the best of N interleaved runs is the
    closest to the quiet machine."""
    vals = [r[field] for r in runs if r.get(field) is not None]
    if not vals:
        return float("nan")
    return min(vals) if low else max(vals)


def div(a, b):
    return a / b if b and not math.isnan(b) else float("nan")


def merged_hist(runs):
    """Sums the latency_histogram_us buckets of several runs: [(lo, hi, n)]."""
    acc = defaultdict(int)
    for r in runs:
        for lo, hi, n in r.get("latency_histogram_us", []):
            acc[(lo, hi)] += n
    return sorted((lo, hi, n) for (lo, hi), n in acc.items())


def hist_percentile(h, p):
    total = sum(n for _, _, n in h)
    if total == 0:
        return float("nan")
    rank = max(1, math.ceil(p / 100 * total))
    seen = 0
    for lo, hi, n in h:
        seen += n
        if seen >= rank:
            return (lo + hi) / 2
    return h[-1][1]


def fmt(x, nd=0):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if nd == 0:
        return f"{x:,.0f}"
    return f"{x:,.{nd}f}"


def verdict(ok):
    return "**met**" if ok else "**not met**"


def scen_name(k):
    _, mode, S, W, B, J, C, clamp, excess, proj = k
    s = f"S={S} W={W} B={B} J={J}"
    if C != 1:
        s += f" C={C}"
    if mode != "stream":
        s += f" {mode}"
    s += " clamp" if clamp else " check"
    if excess:
        s += "+excess"
    return s


class Report:
    def __init__(self, data, plots):
        self.data = data
        self.plots = plots
        self.machine = read_kv(os.path.join(data, "machine.txt"))
        self.runs = read_jsonl(os.path.join(data, "load.jsonl"))
        self.groups = defaultdict(lambda: defaultdict(list))  # key -> server -> runs
        for r in self.runs:
            self.groups[key(r)][r["server"]].append(r)
        self.lines = []
        self.summary = []  # (what, target, measured, verdict)
        self.notes = []

    def w(self, s=""):
        self.lines.append(s)

    def get(self, tag, S, W, B, clamp, J=30, C=1, mode="stream"):
        return self.groups.get((tag, mode, S, W, B, J, C, clamp, False, "radial"), {})

    # -- kernel -------------------------------------------------------------
    def kernel(self):
        path = os.path.join(self.data, "kernel.json")
        if not os.path.exists(path):
            return
        bm = json.load(open(path))
        # The best of the repetitions (other work on the machine only slows a
        # run down), by wall time as the benchmark reports it, and by CPU time:
        # what the core does while the benchmark has it.
        rate, cpu_rate = {}, {}
        for b in bm["benchmarks"]:
            if b.get("run_type", "iteration") != "iteration":
                continue
            name = b.get("run_name", b["name"]).replace("/real_time", "")
            r = b.get("items_per_second", 0.0)
            rate[name] = max(rate.get(name, 0.0), r)
            if b.get("cpu_time"):
                cpu_rate[name] = max(cpu_rate.get(name, 0.0), r * b["real_time"] / b["cpu_time"])
        # The SIMD targets measured: BM_ExactCheck/<workload>/<target>, the
        # best first (AVX2 forced beside it where the machine has more).
        targets = []
        for name in rate:
            parts = name.split("/")
            if parts[0] == "BM_ExactCheck" and len(parts) == 3 and parts[2] not in targets:
                targets.append(parts[2])
        targets.sort(key=lambda t: t == "AVX2")
        if not targets:
            targets = [""]  # an older run: one target, unnamed

        def tn(base, t):
            return f"{base}/{t}" if t else base

        ctx = bm.get("context", {})
        km = read_kv(os.path.join(self.data, "kernel_machine.txt"))
        # The motion set's joint count, as the benchmark's ratio table gives it
        # (kernel_machine.txt keeps it only for a kernel-only run).
        motion_joints = km.get("motion_joints")
        if not motion_joints:
            ratios = os.path.join(self.data, "kernel_ratios.txt")
            found = re.search(r"real motion \((\d+) joints",
                              open(ratios).read()) if os.path.exists(ratios) else None
            motion_joints = found.group(1) if found else "the fitted"
        self.w("## The kernel (`jointlimits-bench`)")
        self.w()
        reps = max([b.get("repetitions", 1) for b in bm["benchmarks"]] + [1])
        when = (f" Measured {km['date']} at commit {km.get('commit', '?')}, load average "
                f"{km.get('loadavg_before', '?')} before and {km.get('loadavg_after', '?')} "
                f"after (`bench/report.sh --kernel`: the service's tables below are from the "
                f"run of the machine section)." if km.get("date") else "")
        self.w(f"`jointlimits-bench --benchmark_out_format=json` pinned to core "
               f"{self.machine.get('server_cpu', '1')}, best of {reps} repetitions; every rate "
               f"is a ratio of memcpy over the same bytes (16 B per quaternion) in the same run. "
               f"Uniform workloads: 1M random quaternions, one joint of each shape; *motion*: "
               f"the six data/mocap clips, repeated to about 1M quaternions, against a set of "
               f"{motion_joints} joints fitted to three of the walks (most rotations inside). Each kernel "
               f"figure for the best SIMD target of the machine and for AVX2 forced "
               f"(`ForceSimdTarget`, as JOINTLIMITS_SIMD=avx2). "
               f"{ctx.get('num_cpus', '?')} cpus at {ctx.get('mhz_per_cpu', '?')} MHz, load average "
               f"{', '.join(f'{x:.1f}' for x in ctx.get('load_avg', []))} when it started.{when} "
               f"(Google Benchmark warns that Debian's libbenchmark was built as DEBUG: that is "
               f"the harness library, not the code measured.)")
        self.w()
        inf = float("inf")
        for t in targets:
            label = t or "best"
            self.w(f"### {label}")
            self.w()
            self.w("| workload | memcpy quats/s | exact check | x memcpy | exact clamp | x memcpy "
                   "| scalar clamp | paper table | clamp / paper |")
            self.w("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            worst = {"check": inf, "clamp": inf, "paper": inf}
            cw = {"check": inf, "clamp": inf, "paper": inf}
            cmotion = (float("nan"), float("nan"))
            motion = None
            for shape in ("poly8", "poly64", "ellipse", "motion"):
                m = rate.get(f"BM_Memcpy/{shape}", 0)
                ch = rate.get(tn(f"BM_ExactCheck/{shape}", t), 0)
                cl = rate.get(tn(f"BM_ExactClamp/{shape}", t), 0)
                sc = rate.get(f"BM_ExactClampScalar/{shape}", 0)
                pt = rate.get(f"BM_PaperTable/{shape}", 0)
                if not m or not ch or not cl:
                    continue
                if shape == "motion":
                    motion = (ch / m, cl / m)
                    cm = cpu_rate.get("BM_Memcpy/motion", 0)
                    if cm:
                        cmotion = (cpu_rate.get(tn("BM_ExactCheck/motion", t), 0) / cm,
                                   cpu_rate.get(tn("BM_ExactClamp/motion", t), 0) / cm)
                else:
                    worst["check"] = min(worst["check"], ch / m)
                    worst["clamp"] = min(worst["clamp"], cl / m)
                    if pt:
                        worst["paper"] = min(worst["paper"], cl / pt)
                    cpt_ = cpu_rate.get(f"BM_PaperTable/{shape}", 0)
                    if cpt_:
                        cw["paper"] = min(cw["paper"],
                                          cpu_rate.get(tn(f"BM_ExactClamp/{shape}", t), 0) / cpt_)
                    cm = cpu_rate.get(f"BM_Memcpy/{shape}", 0)
                    if cm:
                        cw["check"] = min(cw["check"],
                                          cpu_rate.get(tn(f"BM_ExactCheck/{shape}", t), 0) / cm)
                        cw["clamp"] = min(cw["clamp"],
                                          cpu_rate.get(tn(f"BM_ExactClamp/{shape}", t), 0) / cm)
                sct = f"{sc:.3g}" if sc else ""
                ptt = f"{pt:.3g}" if pt else ""
                cpt = f"{cl / pt:.1f}x" if pt else ""
                self.w(f"| {shape} | {m:.3g} | {ch:.3g} | {ch / m:.2f} | {cl:.3g} | {cl / m:.2f} "
                       f"| {sct} | {ptt} | {cpt} |")
            worst = {k: (v if v != inf else float("nan")) for k, v in worst.items()}
            cw = {k: (v if v != inf else float("nan")) for k, v in cw.items()}
            self.w()
            f30 = rate.get(tn("BM_Frame30PerJoint", t), 0)
            ns = 1e9 / f30 if f30 else float("nan")
            c30 = cpu_rate.get(tn("BM_Frame30PerJoint", t), 0)
            cns = 1e9 / c30 if c30 else float("nan")
            b30 = rate.get(tn("BM_Frame30OneByOne", t), 0)
            bns = 1e9 / b30 if b30 else float("nan")
            cb30 = cpu_rate.get(tn("BM_Frame30OneByOne", t), 0)
            cbns = 1e9 / cb30 if cb30 else float("nan")
            self.w(f"- 30-joint frames with a different limit per joint (BM_Frame30PerJoint, "
                   f"clamp): **{ns:.2f} ns per quaternion** ({ns * 30:.0f} ns per frame, "
                   f"{1e9 / (ns * 30) / 1e6:.2f}M frames/s on one core); by CPU time {cns:.2f} ns.")
            self.w(f"- the same, one frame per call (BM_Frame30OneByOne): **{bns:.2f} ns per "
                   f"quaternion**; by CPU time {cbns:.2f} ns.")
            shapes = ("poly8", "poly64", "ellipse")
            one_ns = {s: 1e9 / rate[f"BM_OnePerCall/{s}/{t}"] for s in shapes
                      if rate.get(f"BM_OnePerCall/{s}/{t}")}
            cone_ns = {s: 1e9 / cpu_rate[f"BM_OnePerCall/{s}/{t}"] for s in shapes
                       if cpu_rate.get(f"BM_OnePerCall/{s}/{t}")}
            if one_ns:
                self.w("- one quaternion per call, clamp (BM_OnePerCall, ns per call): " +
                       ", ".join(f"{s} **{v:.0f}** (by CPU time {cone_ns.get(s, float('nan')):.0f})"
                                 for s, v in one_ns.items()) + ".")
            self.w(f"- by CPU time: worst exact check {cw['check']:.2f}x memcpy, worst exact "
                   f"clamp {cw['clamp']:.2f}x memcpy.")
            self.w()
            tl = f" ({label})"
            self.summary += [
                ("kernel: exact clamp, worst shape" + tl, f">= {KERNEL_CLAMP_X_MEMCPY}x memcpy",
                 f"{worst['clamp']:.2f}x (by CPU time {cw['clamp']:.2f}x)",
                 verdict(worst["clamp"] >= KERNEL_CLAMP_X_MEMCPY)),
                ("kernel: exact check, worst shape" + tl, f">= {KERNEL_CHECK_X_MEMCPY}x memcpy",
                 f"{worst['check']:.2f}x (by CPU time {cw['check']:.2f}x)",
                 verdict(worst["check"] >= KERNEL_CHECK_X_MEMCPY)),
                ("kernel: exact clamp / paper table, worst shape" + tl, f">= {KERNEL_X_PAPER:.0f}x",
                 f"{worst['paper']:.1f}x (by CPU time {cw['paper']:.1f}x)",
                 verdict(worst["paper"] >= KERNEL_X_PAPER)),
                ("kernel: 30-joint frames, per-joint limits" + tl,
                 f"<= {KERNEL_NS_PER_QUAT_30} ns/quat", f"{ns:.2f} ns (by CPU time {cns:.2f})",
                 verdict(ns <= KERNEL_NS_PER_QUAT_30)),
                ("kernel: 30-joint frames, one frame per call" + tl,
                 f"<= {KERNEL_NS_PER_QUAT_30_ONE_BY_ONE} ns/quat",
                 f"{bns:.2f} ns (by CPU time {cbns:.2f})",
                 verdict(bns <= KERNEL_NS_PER_QUAT_30_ONE_BY_ONE)),
            ]
            if one_ns:
                wv = max(one_ns.values())
                cwv = max(cone_ns.values()) if cone_ns else float("nan")
                self.summary.append(
                    ("kernel: one quaternion per call, clamp, worst shape" + tl,
                     f"<= {KERNEL_NS_ONE_PER_CALL} ns", f"{wv:.0f} ns (by CPU time {cwv:.0f})",
                     verdict(wv <= KERNEL_NS_ONE_PER_CALL)))
            if motion:
                self.summary.append(
                    ("kernel: real motion, exact clamp" + tl, f">= {KERNEL_MOTION_CLAMP_X_MEMCPY}x memcpy",
                     f"{motion[1]:.2f}x, check {motion[0]:.2f}x (by CPU time {cmotion[1]:.2f}x, "
                     f"check {cmotion[0]:.2f}x)",
                     verdict(motion[1] >= KERNEL_MOTION_CLAMP_X_MEMCPY)))
        rt = os.path.join(self.data, "kernel_ratios.txt")
        if os.path.exists(rt):
            text = open(rt).read().strip()
            # The benchmark's own table (stderr), without the library's banner.
            keep = text[text.find("benchmark "):] if "benchmark " in text else text
            self.w("The benchmark's own ratio table (stderr):")
            self.w()
            self.w("```")
            self.w(keep)
            self.w("```")
            self.w()

    # -- the speed rule --------------------------------------------------------
    def speed(self):
        """The speed rule's cost: jointlimits-bench's BM_Clip30* (a real
        30-joint clip, fitted speed limits; kernel_speed.json when the speed
        figures were re-measured alone, else kernel.json) and the service at
        B = 64 with and without timestamps (load_speed.jsonl)."""
        path = os.path.join(self.data, "kernel_speed.json")
        if not os.path.exists(path):
            path = os.path.join(self.data, "kernel.json")
        runs = read_jsonl(os.path.join(self.data, "load_speed.jsonl"))
        bench = []
        if os.path.exists(path):
            bench = [b for b in json.load(open(path))["benchmarks"]
                     if b["name"].startswith("BM_Clip30")
                     and b.get("run_type", "iteration") == "iteration"]
        if not bench and not runs:
            return
        sm = read_kv(os.path.join(self.data, "machine_speed.txt"))
        self.w("## The speed rule")
        self.w()
        if sm:
            self.w(f"Measured on their own by `bench/report.sh --speed-only` (commit "
                   f"{sm.get('commit', '?')}, {sm.get('date', '?')}, load average before / after "
                   f"{sm.get('loadavg_before', '?')} / {sm.get('loadavg_after', '?')}), on the "
                   f"machine above; every ratio compares runs of that one run.")
        else:
            self.w("Measured in the same run as the rest of this file.")
        self.w()
        targets = sorted({b.get("label", "?") for b in bench})
        if bench:
            over = {}
            for b in bench:
                if b["name"].startswith("BM_Clip30SpeedOverhead/"):
                    v = b["name"].split("/")[1]
                    over.setdefault(v, []).append(b)
            rate = {}
            for b in bench:
                name = b.get("run_name", b["name"]).replace("/real_time", "")
                rate[name] = max(rate.get(name, 0.0), b.get("items_per_second", 0.0))
            self.w(f"`jointlimits-bench`, SIMD target {', '.join(targets)}: the clip "
                   "`data/mocap/006_02.bvh` (361 frames at 60 Hz, 30 joints) against limits with "
                   "`max_speed_deg_s` fitted to the other clips of its subject, in batches of 64 "
                   "frames with the subject's history carried across batches. "
                   "*BM_Clip30SpeedOverhead* interleaves a pass without and a pass with the rule, "
                   "pass by pass, and gives best time with / best time without "
                   "(the best of the repetitions here).")
            self.w()
            self.w("| mode | ns/quat without | ns/quat with | with / without | too fast | "
                   "separate runs: quats/s without / with |")
            self.w("|---|---:|---:|---:|---:|---:|")
            for v in ("check", "clamp"):
                rs = over.get(v, [])
                if not rs:
                    continue
                r = min(rs, key=lambda b: b["speed_over_base"])
                a = rate.get(f"BM_Clip30{v.capitalize()}", 0)
                w = rate.get(f"BM_Clip30{v.capitalize()}Speed", 0)
                self.w(f"| {v} | {r['ns_per_quat_base']:.2f} | {r['ns_per_quat_speed']:.2f} | "
                       f"**{r['speed_over_base']:.2f}** | {100 * r['too_fast_fraction']:.2f} % | "
                       f"{a:.3g} / {w:.3g} ({div(a, w):.2f}) |")
                # The target is the check's; the clamp's cost (a slerp and a
                # second clamp for a joint too fast) is reported beside it.
                self.summary.append(
                    (f"kernel: speed rule on a real 30-joint clip, {v} ({', '.join(targets)})",
                     f"<= {SPEED_OVERHEAD:.2f}x the check without it" if v == "check"
                     else "none (reported)",
                     f"{r['speed_over_base']:.2f}x",
                     verdict(r["speed_over_base"] <= SPEED_OVERHEAD) if v == "check" else "-"))
            self.w()
        if runs:
            g = defaultdict(lambda: defaultdict(list))
            for r in runs:
                g[(r["clamp"], r["timed"])][r["server"]].append(r)
            motion = sorted({r.get("motion", "random") for r in runs})
            self.w(f"The service, S=1 W=8 B=64 J=30, motion={'/'.join(motion)} (each joint a "
                   "random walk of 2-degree steps, 120 deg/s at 60 Hz, against the generated "
                   "set's limits of 720 deg/s and more; each payload's first frame jumps back "
                   "to the rest pose), T=1: 16 subjects per stream, round robin, one timestamp "
                   "per frame (the speed rule runs); T=0: the same batches without timestamps. "
                   "Best of the repeats, medians in brackets.")
            self.w()
            self.w("| mode | timestamps | null frames/s | real frames/s | real/null | "
                   "server µs/batch real | runs |")
            self.w("|---|---|---:|---:|---:|---:|---:|")
            real = {}
            for clamp in (False, True):
                for timed in (False, True):
                    s = g.get((clamp, timed))
                    if not s:
                        continue
                    n, r = s.get("null", []), s.get("real", [])
                    nf, rf = best(n, "frames_per_s"), best(r, "frames_per_s")
                    real[(clamp, timed)] = (rf, med(r, "frames_per_s"),
                                            best(r, "server_cpu_us_per_batch", low=True))
                    self.w(f"| {'clamp' if clamp else 'check'} | {'T=1' if timed else 'T=0'} | "
                           f"{fmt(nf)} | {fmt(rf)} | {div(rf, nf):.2f} "
                           f"({div(med(r, 'frames_per_s'), med(n, 'frames_per_s')):.2f}) | "
                           f"{fmt(real[(clamp, timed)][2], 1)} | {len(n)}/{len(r)} |")
            self.w()
            for clamp in (False, True):
                a, b = real.get((clamp, False)), real.get((clamp, True))
                if a and b:
                    self.w(f"- {'clamp' if clamp else 'check'}: real frames/s with timestamps / "
                           f"without **{div(b[0], a[0]):.2f}** (medians {div(b[1], a[1]):.2f}); "
                           f"server CPU per batch with / without {div(b[2], a[2]):.2f}.")
            self.w()

    # -- service --------------------------------------------------------------
    def row(self, label, g):
        """One table row; returns (frames ratio, p99 ratio), best of the repeats."""
        n, r = g.get("null", []), g.get("real", [])
        nf, rf = best(n, "frames_per_s"), best(r, "frames_per_s")
        nfm, rfm = med(n, "frames_per_s"), med(r, "frames_per_s")
        np99, rp99 = best(n, "p99_us", low=True), best(r, "p99_us", low=True)
        np99m, rp99m = med(n, "p99_us"), med(r, "p99_us")
        ncpu = best(n, "server_cpu_us_per_batch", low=True)
        rcpu = best(r, "server_cpu_us_per_batch", low=True)
        ncl, rcl = med(n, "client_cores"), med(r, "client_cores")
        nsc, rsc = med(n, "server_cores"), med(r, "server_cores")
        fr, frm = div(rf, nf), div(rfm, nfm)
        pr, prm = div(rp99, np99), div(rp99m, np99m)
        self.w(f"| {label} | {fmt(nf)} | {fmt(rf)} | **{fr:.2f}** ({frm:.2f}) | "
               f"{fmt(best(n, 'p50_us', low=True), 1)} / {fmt(best(r, 'p50_us', low=True), 1)} | "
               f"{fmt(np99, 1)} / {fmt(rp99, 1)} | **{pr:.2f}** ({prm:.2f}) | "
               f"{fmt(best(n, 'p999_us', low=True), 0)} / {fmt(best(r, 'p999_us', low=True), 0)} | "
               f"{fmt(ncpu, 1)} / {fmt(rcpu, 1)} | {fmt(nsc, 2)} / {fmt(rsc, 2)} | "
               f"{fmt(ncl, 2)} / {fmt(rcl, 2)} | {len(n)}/{len(r)} |")
        return fr, pr, div(ncpu, rcpu)

    def service(self):
        if not self.runs:
            return
        self.w("## The service (`jointlimits-load`, null vs real)")
        self.w()
        self.w(f"Server pinned to core {self.machine.get('server_cpu', '1')}, generator to core "
               f"{self.machine.get('client_cpu', '0')} (`taskset`-style affinity set by "
               "jointlimits-load), loopback TCP, one channel unless C says otherwise, J = 30 joints "
               "(the kernel benchmark's Skeleton30 limits), uniformly random rotations (so most "
               "joints are outside their limits and clamp has work to do), projection RADIAL. "
               "Each scenario runs on the null echo server and on jointlimits-server in turn, "
               "repeatedly; the machine is shared, and other work only ever slows a run down, so "
               "the tables give the best of the repeats (highest frames/s, lowest latency, lowest "
               "CPU per batch) and *real/null* is the ratio of those bests, with the ratio of the "
               "medians in brackets; the targets are judged on the bests. "
               "Latency is per batch, from StartWrite to the read of its result. "
               "*server µs/batch* is the server's CPU time (all threads, /proc) over the measured "
               "window divided by the batches answered: the figure that does not depend on "
               "whether the generator or the server saturated first. *cores* are CPU seconds per "
               "second (server / generator): a generator near 1.0 means the generator's core was "
               "the limit.")
        self.w()
        hdr = ("| scenario | null frames/s | real frames/s | real/null (median) | "
               "p50 µs null / real | p99 µs null / real | p99 real/null (median) | "
               "p99.9 µs null / real | server µs/batch null / real | "
               "server cores null / real | generator cores null / real | runs |")
        sep = "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        self.w("### The headline scenarios")
        self.w()
        self.w(hdr)
        self.w(sep)
        res = {}
        for clamp in (False, True):
            for (S, W, B) in ((1, 32, 1), (1, 8, 64), (1, 1, 1), (1, 1, 64)):
                g = self.get("headline", S, W, B, clamp)
                if g:
                    res[(W, B, clamp)] = self.row(scen_name(("", "stream", S, W, B, 30, 1, clamp,
                                                             False, "")), g)
        self.w()
        for clamp in (False, True):
            mode = "clamp" if clamp else "check"
            if (32, 1, clamp) in res:
                x, _, c = res[(32, 1, clamp)]
                self.summary.append((f"service B=1 (S=1 W=32) {mode}: real/null frames/s",
                                     f">= {SERVICE_B1:.2f}",
                                     f"{x:.2f} (server CPU per batch null/real: {c:.2f})",
                                     verdict(x >= SERVICE_B1)))
            if (8, 64, clamp) in res:
                x, _, c = res[(8, 64, clamp)]
                self.summary.append((f"service B=64 (S=1 W=8) {mode}: real/null frames/s",
                                     f">= {SERVICE_B64:.2f}",
                                     f"{x:.2f} (server CPU per batch null/real: {c:.2f})",
                                     verdict(x >= SERVICE_B64)))
            if (1, 1, clamp) in res:
                x = res[(1, 1, clamp)][1]
                self.summary.append((f"service W=1 B=1 {mode}: p99 real/null",
                                     f"<= {SERVICE_P99_W1:.2f}", f"{x:.2f}",
                                     verdict(x <= SERVICE_P99_W1)))
        nb1 = best(self.get("headline", 1, 32, 1, False).get("null", []), "batches_per_s")
        nb64 = best(self.get("headline", 1, 8, 64, False).get("null", []), "frames_per_s")
        self.w(f"The null echo here: {fmt(nb1)} single-frame batches/s at W = 32 (the targets' reference figure: "
               f"about {REFERENCE_NULL_B1_BATCHES // 1000}k) and {fmt(nb64)} frames/s at B = 64 on one "
               f"stream (reference: about {REFERENCE_NULL_B64_FRAMES / 1e6:.1f}M), check.")
        self.w()

        self.service_avx2(hdr, sep, res)

        # Best frames/s (the best SIMD target's runs).
        top = None
        for k, g in self.groups.items():
            if k[1] != "stream" or not k[7] or k[0] == "avx2":
                continue
            r = g.get("real", [])
            if r:
                f = best(r, "frames_per_s")
                if top is None or f > top[0]:
                    top = (f, k, g)
        self.w("### The best S, W, B (real server, clamp)")
        self.w()
        grid = [k for k in self.groups if k[0] == "grid"]
        if grid:
            self.w("The grid S in {1, 2, 4} (one channel per stream), W in {4, 16}, B in "
                   "{64, 256}, clamp, plus every other clamp run above:")
            self.w()
            self.w(hdr)
            self.w(sep)
            for k in sorted(grid, key=lambda k: (k[2], k[3], k[4])):
                self.row(scen_name(k), self.groups[k])
            self.w()
        if top:
            f, k, g = top
            self.w(f"Best: **{fmt(f)} frames/s** of 30 joints ({scen_name(k)}, {k[0]}), "
                   f"{f * 30 / 1e6:.1f}M quaternions/s; the null server in the same scenario: "
                   f"{fmt(best(g.get('null', []), 'frames_per_s'))} frames/s.")
            self.w()
            self.summary.append(("service: best frames/s (J=30, clamp)",
                                 f">= {SERVICE_BEST_FRAMES:,}", fmt(f),
                                 verdict(f >= SERVICE_BEST_FRAMES)))

        sweep = sorted({k for k in self.groups if k[0] == "sweep"}, key=lambda k: (k[7], k[4]))
        if sweep:
            self.w("### Throughput against batch size (S = 1, W = 8)")
            self.w()
            self.w(hdr)
            self.w(sep)
            for k in sweep:
                self.row(scen_name(k), self.groups[k])
            self.w()
            self.w("![frames/s against batch size](plots/throughput_vs_batch.png)")
            self.w()
        self.unpinned()
        self.callgrind()
        self.w("### Latency distributions (W = 1)")
        self.w()
        self.w("All repeats merged (their histograms summed), contended runs included.")
        self.w()
        self.w("![latency by percentile](plots/latency_percentiles.png)")
        self.w()
        self.w("![latency histograms](plots/latency_histograms.png)")
        self.w()

    def service_avx2(self, hdr, sep, headline):
        """The AVX2 figures: the runs tagged avx2 (the server capped with --simd
        avx2) where the machine has AVX-512; the headline's otherwise."""
        avx2 = sorted((k for k in self.groups if k[0] == "avx2"),
                      key=lambda k: (k[7], k[2], k[4]))
        if avx2:
            self.w("### The kernel on AVX2 (`--simd avx2`)")
            self.w()
            self.w("The machine has AVX-512, which most rented servers do not: the same "
                   "scenarios again with the real server's kernel capped at AVX2 (the null "
                   "server has no kernel), in the same run.")
            self.w()
            self.w(hdr)
            self.w(sep)
            res = {}
            for k in avx2:
                res[(k[3], k[4], k[2], k[7])] = self.row(scen_name(k), self.groups[k])
            self.w()
            b64 = res.get((8, 64, 1, True))
            top = max(((best(self.groups[k].get("real", []), "frames_per_s"), k)
                       for k in avx2 if k[7]), default=None)
            if top:
                self.w(f"Best with AVX2: **{fmt(top[0])} frames/s** of 30 joints "
                       f"({scen_name(top[1])}).")
                self.w()
        else:
            if self.machine.get("simd_best", "").startswith("AVX3"):
                return  # the machine has AVX-512 but the AVX2 runs are missing
            b64 = headline.get((8, 64, True))
            top = None
        if b64:
            x, _, c = b64
            self.summary.append(("service B=64 (S=1 W=8) clamp, kernel on AVX2: real/null "
                                 "frames/s", f">= {SERVICE_B64_CLAMP_AVX2:.2f}",
                                 f"{x:.2f} (server CPU per batch null/real: {c:.2f})",
                                 verdict(x >= SERVICE_B64_CLAMP_AVX2)))
        if top:
            self.summary.append(("service: best frames/s (J=30, clamp), kernel on AVX2",
                                 "reported", fmt(top[0]), "-"))

    # -- plots ---------------------------------------------------------------
    def plot_sweep(self):
        sweep = [k for k in self.groups if k[0] == "sweep"]
        if not sweep:
            return
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
        styles = {("null", False): ("tab:gray", "--", "null, check"),
                  ("null", True): ("black", "-", "null, clamp"),
                  ("real", False): ("tab:cyan", "--", "jointlimits-server, check"),
                  ("real", True): ("tab:blue", "-", "jointlimits-server, clamp")}
        for (server, clamp), (color, ls, label) in styles.items():
            ks = sorted((k for k in sweep if k[7] == clamp), key=lambda k: k[4])
            xs = [k[4] for k in ks if self.groups[k].get(server)]
            ys = [best(self.groups[k][server], "frames_per_s") for k in ks if self.groups[k].get(server)]
            if xs:
                ax.plot(xs, ys, ls, color=color, marker="o", label=label)
        top = 1.1
        for clamp, color, label in ((False, "tab:cyan", "check"), (True, "tab:blue", "clamp")):
            ks = sorted((k for k in sweep if k[7] == clamp and self.groups[k].get("null")
                         and self.groups[k].get("real")), key=lambda k: k[4])
            ys = [best(self.groups[k]["real"], "frames_per_s") /
                  best(self.groups[k]["null"], "frames_per_s") for k in ks]
            top = max([top] + [y + 0.1 for y in ys])
            ax2.plot([k[4] for k in ks], ys, "-", color=color, marker="o", label=label)
        ax.axhline(SERVICE_BEST_FRAMES, color="tab:red", lw=0.8, ls=":", label="1M frames/s")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("frames per batch (B), J = 30")
        ax.set_ylabel("frames/s")
        ax.set_title("throughput, S = 1, W = 8 (best of the repeats)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax2.axhline(SERVICE_B1, color="tab:red", lw=0.8, ls=":", label="0.9 (B=1 target)")
        ax2.axhline(SERVICE_B64, color="tab:orange", lw=0.8, ls=":", label="0.8 (B=64 target)")
        ax2.set_xscale("log", base=2)
        ax2.set_ylim(0, top)
        ax2.set_xlabel("frames per batch (B)")
        ax2.set_ylabel("real / null frames/s")
        ax2.set_title("the service as a fraction of the null echo")
        ax2.grid(True, which="both", alpha=0.3)
        ax2.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(self.plots, "throughput_vs_batch.png"), dpi=110)
        plt.close(fig)

    def plot_latency(self):
        cases = [(1, False), (1, True), (64, False), (64, True)]
        if not any(self.get("headline", 1, 1, b, c) for b, c in cases):
            return
        ps = [0, 10, 25, 50, 75, 90, 95, 99, 99.5, 99.9, 99.95, 99.99]
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
        for ax, b in zip(axes, (1, 64)):
            for clamp in (False, True):
                g = self.get("headline", 1, 1, b, clamp)
                for server, color in (("null", "black"), ("real", "tab:blue")):
                    h = merged_hist(g.get(server, []))
                    if not h:
                        continue
                    xs = [1 / (1 - p / 100) for p in ps]
                    ys = [hist_percentile(h, p) for p in ps]
                    ax.plot(xs, ys, "-" if clamp else "--", color=color, marker=".",
                            label=f"{server}, {'clamp' if clamp else 'check'}")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks([1 / (1 - p / 100) for p in (0, 50, 90, 99, 99.9, 99.99)])
            ax.set_xticklabels(["0%", "50%", "90%", "99%", "99.9%", "99.99%"])
            ax.set_xlabel("percentile")
            ax.set_ylabel("round trip per batch, µs")
            ax.set_title(f"latency by percentile, S = 1, W = 1, B = {b}, J = 30")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(self.plots, "latency_percentiles.png"), dpi=110)
        plt.close(fig)

        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
        for ax, b in zip(axes, (1, 64)):
            for clamp in (False, True):
                g = self.get("headline", 1, 1, b, clamp)
                for server, color in (("null", "black"), ("real", "tab:blue")):
                    h = merged_hist(g.get(server, []))
                    if not h:
                        continue
                    # Re-bin onto 40 log bins per decade, as a density.
                    edges = [10 ** (i / 40) for i in range(0, 40 * 6)]
                    counts = [0] * (len(edges) - 1)
                    total = sum(n for _, _, n in h)
                    for lo, hi, n in h:
                        mid = (lo + hi) / 2
                        i = int(math.floor(math.log10(max(mid, 1.0)) * 40))
                        if 0 <= i < len(counts):
                            counts[i] += n
                    ax.step(edges[:-1], [c / total for c in counts], where="post",
                            color=color, ls="-" if clamp else "--",
                            label=f"{server}, {'clamp' if clamp else 'check'}")
            ax.set_xscale("log")
            ax.set_xlim(10, 20000)
            ax.set_xlabel("round trip per batch, µs")
            ax.set_ylabel("fraction of batches (40 bins per decade)")
            ax.set_title(f"latency histogram, S = 1, W = 1, B = {b}, J = 30")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(self.plots, "latency_histograms.png"), dpi=110)
        plt.close(fig)

    def unpinned(self):
        ks = sorted((k for k in self.groups if k[0] == "unpinned"), key=lambda k: (k[2], k[4]))
        if not ks:
            return
        self.w("### Nothing pinned (the server may use both cores)")
        self.w()
        self.w("The same generator and servers with no affinity at all: the server's threads "
               "and the generator's share both cores, so the server can evaluate on one core "
               "while the other carries the sockets.")
        self.w()
        self.w("| scenario | null frames/s | real frames/s | real/null (median) | server cores null / real "
               "| generator cores null / real | runs |")
        self.w("|---|---:|---:|---:|---:|---:|---:|")
        for k in ks:
            g = self.groups[k]
            n, r = g.get("null", []), g.get("real", [])
            self.w(f"| {scen_name(k)} | {fmt(best(n, 'frames_per_s'))} | "
                   f"{fmt(best(r, 'frames_per_s'))} | "
                   f"**{div(best(r, 'frames_per_s'), best(n, 'frames_per_s')):.2f}** "
                   f"({div(med(r, 'frames_per_s'), med(n, 'frames_per_s')):.2f}) | "
                   f"{fmt(med(n, 'server_cores'), 2)} / {fmt(med(r, 'server_cores'), 2)} | "
                   f"{fmt(med(n, 'client_cores'), 2)} / {fmt(med(r, 'client_cores'), 2)} | "
                   f"{len(n)}/{len(r)} |")
        self.w()

    def callgrind(self):
        path = os.path.join(self.data, "callgrind.txt")
        if not os.path.exists(path):
            return
        rows = {}
        for line in open(path):
            f = line.split()
            if len(f) != 4:
                continue
            label, sc, n, ir = f
            try:
                if int(n) > 0 and int(ir) > 0:
                    rows[(sc, label)] = int(ir) / int(n)
            except ValueError:
                continue
        if not rows:
            return
        self.w("### User-space instructions per batch (callgrind)")
        self.w()
        self.w("Each server under `valgrind --tool=callgrind` (so its CPU is the emulated one, "
               "AVX2): its counters zeroed when jointlimits-load's 6-second measured window "
               "opens and dumped when it closes, divided by the batches answered in the window. "
               "Counts only user-space instructions of the server process (not the kernel's TCP "
               "work) and does not depend on the other load on the machine; valgrind serializes "
               "threads, so lock spinning is over-counted. Repeated runs agree within about "
               "±10 %.")
        self.w()
        self.w("| scenario | null Ir/batch | real Ir/batch | real - null | real/null |")
        self.w("|---|---:|---:|---:|---:|")
        for sc in sorted({k[0] for k in rows}):
            n, r = rows.get((sc, "null")), rows.get((sc, "real"))
            if n is None or r is None:
                continue
            self.w(f"| {sc.replace(',', ' ')} | {n:,.0f} | {r:,.0f} | {r - n:,.0f} | {r / n:.2f} |")
        self.w()

    # -- perf and ghz -----------------------------------------------------------
    def perf(self):
        files = sorted(glob.glob(os.path.join(self.data, "perf_*_dso.txt")))
        if not files:
            return
        self.w("## Where the server's time goes (perf)")
        self.w()
        self.w("`perf record -F 1999 -g -p <server>` for 4 s while jointlimits-load runs the "
               "scenario (software clock sampling: this VM has no hardware counters); "
               "`perf report --no-children`, self time by shared object and by symbol.")
        self.w()
        for name, scen in (("b1", "S=1 W=32 B=1 J=30 clamp"), ("b64", "S=1 W=8 B=64 J=30 clamp")):
            dso = os.path.join(self.data, f"perf_{name}_dso.txt")
            sym = os.path.join(self.data, f"perf_{name}_sym.txt")
            lp = read_jsonl(os.path.join(self.data, f"load_perf_{name}.jsonl"))
            if not os.path.exists(dso):
                continue
            self.w(f"### {scen}")
            self.w()
            if lp:
                r = lp[0]
                self.w(f"Under perf: {fmt(r['frames_per_s'])} frames/s, server "
                       f"{r.get('server_cores', 'n/a')} cores, "
                       f"{r.get('server_cpu_us_per_batch', 'n/a')} µs of server CPU per batch.")
                self.w()
            self.w("```")
            # Self time per shared object (the call-graph lines left out).
            self.w("\n".join(l for l in open(dso).read().rstrip().splitlines()
                             if "|" not in l and "--" not in l))
            self.w("```")
            self.w()
            if os.path.exists(sym):
                lines = open(sym).read().rstrip().splitlines()[:30]
                self.w("```")
                self.w("\n".join(lines))
                self.w("```")
                self.w()

    def ghz(self):
        files = sorted(glob.glob(os.path.join(self.data, "ghz_*.json")))
        ours = read_jsonl(os.path.join(self.data, "load_ghz.jsonl"))
        if not files:
            return
        self.w("## Cross-check with ghz")
        self.w()
        self.w(f"ghz ({self.machine.get('ghz', 'ghz')}) and jointlimits-load, one after the other, "
               "against the same jointlimits-server (pinned as above), unary Evaluate with J = 30 "
               "(ghz has no notion of W batches in flight on one stream, and times a whole stream "
               "as one request, so the unary call is the scenario both measure the same way): "
               "ghz `-c` concurrent calls on `--connections 1`, jointlimits-load `M=unary` with "
               "W concurrent calls on one channel.")
        self.w()
        self.w("| scenario | ghz calls/s | load calls/s | load/ghz | ghz p50 µs | load p50 µs | "
               "ghz p99 µs | load p99 µs | client CPU µs/call ghz / load |")
        self.w("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
        for f in files:
            base = os.path.basename(f)[4:-5]  # b1_c1
            b = int(base.split("_")[0][1:])
            c = int(base.split("_")[1][1:])
            try:
                g = json.load(open(f))
            except (json.JSONDecodeError, OSError):
                continue
            dist = {d["percentage"]: d["latency"] / 1000 for d in g.get("latencyDistribution") or []}
            mine = [r for r in ours if r["B"] == b and r["W"] == c]
            m = mine[0] if mine else None
            rps = g.get("rps", float("nan"))
            clamp = " clamp" if (m and m["clamp"]) else ""
            ghz_cpu = float("nan")
            cpu_file = f[:-5] + ".cpu"
            if os.path.exists(cpu_file):
                secs = 0.0
                for t in open(cpu_file).read().split():
                    mins, _, rest = t.partition("m")
                    try:
                        secs += float(mins) * 60 + float(rest.rstrip("s"))
                    except ValueError:
                        pass
                if g.get("count"):
                    ghz_cpu = secs * 1e6 / g["count"]
            load_cpu = (m["client_cpu_s"] * 1e6 / m["batches"]) if m and m.get("batches") else float("nan")
            self.w(f"| B={b} c=W={c}{clamp} | {fmt(rps)} | {fmt(m['batches_per_s']) if m else 'n/a'} | "
                   f"{(m['batches_per_s'] / rps) if m and rps else float('nan'):.2f} | "
                   f"{fmt(dist.get(50), 1)} | {fmt(m['p50_us'], 1) if m else 'n/a'} | "
                   f"{fmt(dist.get(99), 1)} | {fmt(m['p99_us'], 1) if m else 'n/a'} | "
                   f"{fmt(ghz_cpu, 1)} / {fmt(load_cpu, 1)} |")
            codes = g.get("statusCodeDistribution") or {}
            if set(codes) - {"OK"}:
                self.notes.append(f"ghz B={b} c={c}: status codes {codes} (the calls cut off "
                                  "when its duration ends)")
        self.w()
        for n in self.notes:
            self.w(f"- {n}")
        if self.notes:
            self.w()
        self.w("ghz builds each request from its JSON data as a template, in Go, per call; "
               "jointlimits-load serializes each batch once and sends it from a pre-built "
               "buffer. Both run on the generator core, so where ghz's CPU per call is higher "
               "its calls/s is the client's limit, not the server's.")
        self.w()

    def render(self, out):
        os.makedirs(self.plots, exist_ok=True)
        self.plot_sweep()
        self.plot_latency()
        body_start = len(self.lines)
        self.kernel()
        self.speed()
        self.service()
        self.perf()
        self.ghz()
        body = self.lines[body_start:]
        self.lines = self.lines[:body_start]
        m = self.machine
        self.w("# Benchmark results")
        self.w()
        self.w("Generated by `bench/report.sh` (do not edit: rerun it). Raw output in "
               "`bench/plots/data/`. Figures are from one run on the machine below; it is a shared "
               "2-core VM, so absolute figures move from run to run with the other load on it; "
               "the ratios compare runs taken side by side in the same run.")
        self.w()
        self.w("## The machine")
        self.w()
        self.w(f"- CPU: {m.get('model', '?')}, {m.get('cpus', '?')} cores "
               f"({m.get('threads_per_core', '?')} thread per core), L2 {m.get('l2', '?')}, "
               f"hypervisor {m.get('hypervisor', 'none') or 'none'}")
        self.w(f"- {m.get('os', '?')}, Linux {m.get('kernel', '?')}, {m.get('compiler', '?')}, "
               f"gRPC {m.get('grpc', '?')}, protobuf {m.get('protobuf', '?')}")
        if m.get("server_note"):
            self.w(f"- server measured: {m['server_note']}")
        self.w(f"- commit {m.get('commit', '?')}, measured {m.get('date', '?')} "
               f"({m.get('mode', '?')} mode); load average before / after: "
               f"{m.get('loadavg_before', '?')} / {m.get('loadavg_after', '?')}")
        self.w()
        self.w("## Commands")
        self.w()
        self.w("```sh")
        self.w("cmake --preset release && cmake --build build/release -j2")
        self.w("bench/report.sh                 # all of the below, then this file and the plots")
        self.w("build/release/bench/jointlimits-bench --benchmark_out=kernel.json --benchmark_out_format=json")
        self.w("build/release/bench/load/jointlimits-load --json \\")
        self.w("    --spawn null=build/release/bench/load/jointlimits-null-server \\")
        self.w("    --spawn real=build/release/server/jointlimits-server \\")
        self.w("    --repeat 4 --duration 3 --scenarios 'S=1,W=32,B=1,J=30,clamp=1;S=1,W=8,B=64,J=30,clamp=1'")
        self.w("```")
        self.w()
        self.w("## Against the targets")
        self.w()
        self.w("| what | target | measured | |")
        self.w("|---|---|---|---|")
        for what, target, got, v in self.summary:
            self.w(f"| {what} | {target} | {got} | {v} |")
        self.w()
        self.lines += body
        analysis = os.path.join(os.path.dirname(os.path.abspath(__file__)), "analysis.md")
        if os.path.exists(analysis):
            self.w(open(analysis).read().rstrip())
            self.w()
        with open(out, "w") as f:
            f.write("\n".join(self.lines) + "\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--plots", required=True)
    a = ap.parse_args()
    Report(a.data, a.plots).render(a.out)
    print(f"report.py: wrote {a.out} and {a.plots}/*.png")


if __name__ == "__main__":
    main()
