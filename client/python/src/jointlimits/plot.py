"""Pictures of joint limits, drawn the way Liu & Prakash draw them.

    python -m jointlimits plot set.json --joint NAME [--poses poses.csv] --out fig.png
    python -m jointlimits plot set.json --all [--poses poses.csv] --out sheet.svg

One joint gets three panels:

* the swing limit seen from +z of its constraint frame in an azimuthal
  equidistant projection (polar angle psi from +z as the radius, azimuth
  alpha as the angle, rings every 15 or 30 degrees): the spherical polygon of
  key orientations joined by great arcs (sampled along each arc, so its edges
  bend as they do on the sphere), or the ellipse, and the observed swings as
  points, green inside, red outside;
* the same on a shaded sphere (orthographic view, the far side hidden);
* the twist range as an arc of the circle, around a histogram of the
  observed twists (bins outside the range in red).

Poses come from the CLI's CSVs: `jointlimits import` (frame,joint,x,y,z,w)
or a result of `jointlimits check --out` (its status column is then the
core's verdict; without one the verdict is computed here from the limit).
A pose's swing and twist are those of q_c = P^-1 q C (P, C the joint's
parent and child frames): a' = q_c z, and the twist 2 atan2(z, w) of q_c
taken with w >= 0.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from jointlimits.client import load_limit_set
from jointlimits.v1 import jointlimits_pb2 as pb

INSIDE = "#2a9d3f"
OUTSIDE = "#d62828"
BOUNDARY = "#1d3557"
FILL = "#a8c5e2"
STATUS_SWING_OUTSIDE = 1
STATUS_TWIST_OUTSIDE = 2


# --- quaternions (x, y, z, w), numpy ---------------------------------------

def _quat(msg: pb.Quat, present: bool) -> np.ndarray:
    if not present:
        return np.array([0.0, 0.0, 0.0, 1.0])
    q = np.array([msg.x, msg.y, msg.z, msg.w], dtype=np.float64)
    n = np.linalg.norm(q)
    return q / n if n > 0 else np.array([0.0, 0.0, 0.0, 1.0])


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) arrays in (x, y, z, w) order."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + bw * ax + ay * bz - az * by,
                     aw * by + bw * ay + az * bx - ax * bz,
                     aw * bz + bw * az + ax * by - ay * bx,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def _conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def _rotate_z(q: np.ndarray) -> np.ndarray:
    """R(q) +z for (..., 4) unit quaternions."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x),
                     1 - 2 * (x * x + y * y)], axis=-1)


def _direction(polar_deg, azimuth_deg) -> np.ndarray:
    p, a = np.radians(polar_deg), np.radians(azimuth_deg)
    return np.stack([np.sin(p) * np.cos(a), np.sin(p) * np.sin(a), np.cos(p)],
                    axis=-1)


def _polar_azimuth(d: np.ndarray):
    psi = np.degrees(np.arctan2(np.hypot(d[..., 0], d[..., 1]), d[..., 2]))
    alpha = np.degrees(np.arctan2(d[..., 1], d[..., 0]))
    return psi, alpha


# --- a joint's limit --------------------------------------------------------

@dataclass
class JointLimit:
    """One joint of a limit set, with what the pictures need."""

    name: str
    parent: np.ndarray  # P, (x, y, z, w)
    child: np.ndarray   # C
    kind: str           # "polygon", "ellipse" or "none"
    vertices: np.ndarray  # (N, 2): polar, azimuth in degrees (polygon)
    ellipse: Optional[tuple]
    twist: Optional[tuple]  # (min, max) degrees, or None: unlimited

    @staticmethod
    def from_message(j: pb.JointLimit) -> "JointLimit":
        kind = j.WhichOneof("swing") or "none"
        vertices = np.array([[v.polar_deg, v.azimuth_deg]
                             for v in j.polygon.vertices], dtype=np.float64)
        return JointLimit(
            name=j.joint,
            parent=_quat(j.parent_frame, j.HasField("parent_frame")),
            child=_quat(j.child_frame, j.HasField("child_frame")),
            kind=kind,
            vertices=vertices.reshape(-1, 2),
            ellipse=((j.ellipse.half_angle_x_deg, j.ellipse.half_angle_y_deg)
                     if kind == "ellipse" else None),
            twist=((j.twist.min_deg, j.twist.max_deg)
                   if j.HasField("twist") else None))

    def boundary_deg(self, alpha_deg: np.ndarray) -> np.ndarray:
        """f(alpha): where the half-meridian at azimuth alpha meets the swing
        boundary (180 when the swing is unlimited)."""
        alpha = np.asarray(alpha_deg, dtype=np.float64)
        if self.kind == "ellipse":
            a, b = (math.radians(x) for x in self.ellipse)
            t = np.radians(alpha)
            return np.degrees(a * b / np.sqrt((b * np.cos(t)) ** 2 +
                                              (a * np.sin(t)) ** 2))
        if self.kind != "polygon":
            return np.full(alpha.shape, 180.0)
        v = _direction(self.vertices[:, 0], self.vertices[:, 1])
        az = self.vertices[:, 1]
        # The sector k with alpha in [az_k, az_k+1) counter-clockwise.
        gap = np.mod(np.roll(az, -1) - az, 360.0)
        rel = np.mod(alpha[..., None] - az, 360.0)
        k = np.argmax(rel < gap, axis=-1)
        n = np.cross(v[k], v[(k + 1) % len(v)])
        t = np.radians(alpha)
        along = n[..., 0] * np.cos(t) + n[..., 1] * np.sin(t)
        # On the meridian m(psi) = sin psi u + cos psi z, n . m = 0.
        psi = np.arctan2(-n[..., 2], along)
        return np.degrees(np.mod(psi, math.pi))

    def edges(self, per_edge: int = 48) -> np.ndarray:
        """Points along the boundary, (M, 3), closed: great arcs between the
        key orientations (slerp), or the ellipse sampled by azimuth."""
        if self.kind == "polygon":
            v = _direction(self.vertices[:, 0], self.vertices[:, 1])
            out = []
            for i in range(len(v)):
                a, b = v[i], v[(i + 1) % len(v)]
                omega = math.acos(max(-1.0, min(1.0, float(a @ b))))
                t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
                if omega < 1e-9:
                    out.append(np.repeat(a[None], per_edge, axis=0))
                    continue
                out.append((np.sin((1 - t) * omega) * a +
                            np.sin(t * omega) * b) / math.sin(omega))
            pts = np.concatenate(out)
        elif self.kind == "ellipse":
            alpha = np.linspace(-180.0, 180.0, 8 * per_edge, endpoint=False)
            pts = _direction(self.boundary_deg(alpha), alpha)
        else:
            return np.zeros((0, 3))
        return np.concatenate([pts, pts[:1]])

    def area_sr(self) -> float:
        """The polygon's area (sum of its triangles with +z), or the
        ellipse's by integration."""
        if self.kind == "none":
            return 4 * math.pi
        alpha = np.linspace(-180.0, 180.0, 7201)[:-1]
        f = np.radians(self.boundary_deg(alpha))
        return float(np.sum(1 - np.cos(f)) * (2 * math.pi / len(alpha)))

    def analyse(self, rotations: np.ndarray):
        """Swing (psi, alpha) and twist of joint rotations q (n, 4), and
        whether each is inside: q_c = P^-1 q C."""
        q = np.asarray(rotations, dtype=np.float64).reshape(-1, 4)
        n = np.linalg.norm(q, axis=1, keepdims=True)
        q = q / np.where(n > 0, n, 1)
        qc = _mul(_mul(_conj(self.parent)[None], q), self.child[None])
        flip = (qc[:, 3] < 0) | ((qc[:, 3] == 0) & (qc[:, 2] < 0))
        qc[flip] *= -1
        psi, alpha = _polar_azimuth(_rotate_z(qc))
        twist = np.degrees(2 * np.arctan2(qc[:, 2], qc[:, 3]))
        twist = np.where(twist > 180, twist - 360, twist)
        swing_in = psi <= self.boundary_deg(alpha) + 1e-9
        if self.twist is None:
            twist_in = np.ones(len(q), dtype=bool)
        else:
            twist_in = (twist >= self.twist[0] - 1e-9) & \
                (twist <= self.twist[1] + 1e-9)
        return psi, alpha, twist, swing_in, twist_in


def joints_of(limit_set: pb.LimitSet) -> Dict[str, JointLimit]:
    return {j.joint: JointLimit.from_message(j) for j in limit_set.joints}


# --- poses --------------------------------------------------------------------

@dataclass
class Poses:
    rotations: np.ndarray  # (n, 4)
    status: Optional[np.ndarray]  # (n,) the core's status bytes, if given


def load_poses(path: str, joints: Sequence[str]) -> Dict[str, Poses]:
    """The rows of a pose or result CSV, per joint name (a joint given by its
    index in the set is mapped to its name)."""
    rows: Dict[str, List[List[float]]] = {j: [] for j in joints}
    status: Dict[str, List[int]] = {j: [] for j in joints}
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(line for line in f
                            if line.strip() and not line.startswith("#"))
        header = None
        for lineno, cells in enumerate(reader, 1):
            cells = [c.strip() for c in cells]
            if header is None and lineno == 1 and {"frame", "joint"} <= set(cells):
                header = {name: i for i, name in enumerate(cells)}
                continue
            cols = header or {n: i for i, n in
                              enumerate(["frame", "joint", "x", "y", "z", "w"])}
            try:
                name = cells[cols["joint"]]
                if name not in rows and name.isdigit() and int(name) < len(joints):
                    name = joints[int(name)]
                if name not in rows:
                    continue
                rows[name].append([float(cells[cols[c]]) for c in "xyzw"])
                if header is not None and "status" in header:
                    status[name].append(int(float(cells[header["status"]])))
            except (IndexError, KeyError, ValueError) as e:
                raise ValueError(f"{path}:{lineno}: not a pose row ({e})") from e
    out = {}
    for name, r in rows.items():
        if not r:
            continue
        s = np.array(status[name], dtype=np.uint8) if status[name] else None
        out[name] = Poses(np.array(r, dtype=np.float64), s)
    return out


# --- drawing ----------------------------------------------------------------

def _ring_step(rmax: float) -> float:
    return 15.0 if rmax <= 60 else 30.0


def _verdicts(limit: JointLimit, poses: Optional[Poses]):
    if poses is None or len(poses.rotations) == 0:
        return None
    psi, alpha, twist, swing_in, twist_in = limit.analyse(poses.rotations)
    if poses.status is not None and len(poses.status) == len(psi):
        swing_in = (poses.status & STATUS_SWING_OUTSIDE) == 0
        twist_in = (poses.status & STATUS_TWIST_OUTSIDE) == 0
    return psi, alpha, twist, swing_in, twist_in


def draw_swing_projection(ax, limit: JointLimit, verdicts=None,
                          label_vertices: bool = True) -> None:
    """The azimuthal equidistant view from +z on polar axes `ax`."""
    ax.set_theta_zero_location("E")
    ax.set_theta_direction(1)
    rmax = 10.0
    if limit.kind != "none":
        pts = limit.edges()
        psi, alpha = _polar_azimuth(pts)
        rmax = max(rmax, float(psi.max()))
        t = np.radians(alpha)
        ax.fill(t, psi, color=FILL, alpha=0.45, zorder=1, gid="swing-region")
        ax.plot(t, psi, color=BOUNDARY, lw=1.6, zorder=3, gid="swing-boundary")
    else:
        ax.text(0.5, 0.5, "swing unlimited", transform=ax.transAxes,
                ha="center", va="center", fontsize=8)
    if verdicts is not None:
        psi_s, alpha_s, _, swing_in, _ = verdicts
        rmax = max(rmax, float(np.max(psi_s)))
        for mask, color, gid in ((swing_in, INSIDE, "swings-inside"),
                                 (~swing_in, OUTSIDE, "swings-outside")):
            if np.any(mask):
                ax.scatter(np.radians(alpha_s[mask]), psi_s[mask], s=9,
                           c=color, lw=0, zorder=4, gid=gid)
    if limit.kind == "polygon":
        v = limit.vertices
        ax.scatter(np.radians(v[:, 1]), v[:, 0], s=22, c="black", zorder=5,
                   gid="key-orientations")
        if label_vertices:
            for k, (p, a) in enumerate(v):
                ax.annotate(str(k), (math.radians(a), p), fontsize=6,
                            xytext=(3, 3), textcoords="offset points")
    rmax = min(180.0, rmax * 1.12)
    step = _ring_step(rmax)
    ax.set_rlim(0, rmax)
    rings = np.arange(step, rmax + 1e-9, step)
    ax.set_rgrids(rings, labels=[f"{r:g}°" for r in rings], fontsize=6,
                  angle=112.5, color="#495057")
    ax.set_thetagrids(np.arange(0, 360, 45), fontsize=6)
    ax.grid(True, lw=0.4, alpha=0.6)


def _camera(view: np.ndarray):
    f = view / np.linalg.norm(view)
    hint = np.array([0.0, 0.0, 1.0])
    if abs(f @ hint) > 0.99:
        hint = np.array([1.0, 0.0, 0.0])
    right = np.cross(hint, f)
    right /= np.linalg.norm(right)
    up = np.cross(f, right)
    return f, right, up


def draw_swing_sphere(ax, limit: JointLimit, verdicts=None,
                      view=(0.35, -0.45, 0.82)) -> None:
    """The limit on a shaded unit sphere, orthographic, the far side hidden:
    the region's boundary, the key orientations, the swings, +z and a
    graticule about it."""
    from matplotlib.patches import Circle
    f, right, up = _camera(np.asarray(view, dtype=np.float64))
    n = 220
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    r2 = x * x + y * y
    nz = np.sqrt(np.clip(1 - r2, 0, 1))
    normal = (x[..., None] * right + y[..., None] * up + nz[..., None] * f)
    light = f + 0.6 * up - 0.4 * right
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(normal @ light, 0, 1)
    rgba = np.zeros((n, n, 4))
    rgba[..., 0] = 0.80 * shade
    rgba[..., 1] = 0.86 * shade
    rgba[..., 2] = 0.95 * shade
    rgba[..., 3] = (r2 <= 1).astype(float)
    ax.imshow(rgba, extent=(-1, 1, -1, 1), origin="lower", zorder=0,
              interpolation="bilinear")
    ax.add_patch(Circle((0, 0), 1, fill=False, lw=0.8, color="#555555"))

    def project(p):
        p = np.atleast_2d(p)
        return p @ right, p @ up, p @ f >= 0

    def curve(p, **kw):
        sx, sy, vis = project(p)
        # Split into visible runs.
        start = 0
        for i in range(1, len(vis) + 1):
            if i == len(vis) or vis[i] != vis[start]:
                if vis[start]:
                    ax.plot(sx[start:i + 1 if i < len(vis) else i],
                            sy[start:i + 1 if i < len(vis) else i], **kw)
                start = i

    # Graticule about +z: rings every 30 degrees, meridians every 45.
    for psi in range(30, 180, 30):
        a = np.linspace(0, 360, 181)
        curve(_direction(np.full_like(a, psi), a), color="#6c757d", lw=0.4,
              alpha=0.6, zorder=1)
    for az in range(0, 360, 45):
        p = np.linspace(0, 180, 91)
        curve(_direction(p, np.full_like(p, az)), color="#6c757d", lw=0.4,
              alpha=0.6, zorder=1)
    if limit.kind != "none":
        curve(limit.edges(), color=BOUNDARY, lw=1.6, zorder=3,
              gid="sphere-boundary")
    if verdicts is not None:
        psi_s, alpha_s, _, swing_in, _ = verdicts
        d = _direction(psi_s, alpha_s)
        sx, sy, vis = project(d)
        for mask, color in ((swing_in, INSIDE), (~swing_in, OUTSIDE)):
            m = mask & vis
            if np.any(m):
                ax.scatter(sx[m], sy[m], s=6, c=color, lw=0, zorder=4)
    if limit.kind == "polygon":
        sx, sy, vis = project(_direction(limit.vertices[:, 0],
                                         limit.vertices[:, 1]))
        ax.scatter(sx[vis], sy[vis], s=16, c="black", zorder=5)
    zx, zy, zvis = project(np.array([0.0, 0.0, 1.0]))
    if zvis[0]:
        ax.scatter(zx, zy, marker="+", s=60, c="black", zorder=6)
        ax.annotate("+z", (zx[0], zy[0]), fontsize=7, xytext=(4, -9),
                    textcoords="offset points")
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylim(-1.05, 1.05)
    ax.set_aspect("equal")
    ax.axis("off")


def draw_twist(ax, limit: JointLimit, verdicts=None) -> None:
    """The twist range as an arc around a histogram of the observed twists,
    0 at the top, counter-clockwise positive."""
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)
    ax.set_ylim(0, 1.15)
    ax.set_yticks([])
    ticks = np.arange(-135, 181, 45)
    ax.set_thetagrids(np.mod(ticks, 360),
                      labels=[("±180°" if t == 180 else f"{t}°") for t in ticks],
                      fontsize=6)
    if limit.twist is not None:
        lo, hi = limit.twist
        t = np.radians(np.linspace(lo, hi, 200))
        ax.plot(t, np.full_like(t, 1.07), color=INSIDE, lw=4, zorder=3,
                solid_capstyle="butt", gid="twist-range")
        for end in (lo, hi):
            ax.plot([math.radians(end)] * 2, [0.0, 1.12], color=INSIDE, lw=0.8,
                    zorder=3)
    else:
        t = np.linspace(0, 2 * math.pi, 200)
        ax.plot(t, np.full_like(t, 1.07), color=INSIDE, lw=1.5, ls="--",
                gid="twist-range")
        ax.text(0.5, -0.12, "twist unlimited", transform=ax.transAxes,
                ha="center", fontsize=7)
    if verdicts is not None:
        twist = verdicts[2]
        twist_in = verdicts[4]
        edges = np.arange(-180.0, 180.0 + 1e-9, 5.0)
        inside_counts, _ = np.histogram(twist[twist_in], bins=edges)
        outside_counts, _ = np.histogram(twist[~twist_in], bins=edges)
        top = max(1, int((inside_counts + outside_counts).max()))
        centres = np.radians(edges[:-1] + 2.5)
        width = math.radians(5.0) * 0.9
        h_in = 0.45 * inside_counts / top
        h_out = 0.45 * outside_counts / top
        ax.bar(centres, h_in, width=width, bottom=0.5, color=INSIDE,
               alpha=0.8, zorder=2, gid="twist-histogram")
        ax.bar(centres, h_out, width=width, bottom=0.5 + h_in, color=OUTSIDE,
               alpha=0.9, zorder=2)
    ax.grid(True, lw=0.4, alpha=0.5)


def _summary(limit: JointLimit, verdicts) -> str:
    parts = []
    if limit.kind == "polygon":
        parts.append(f"{len(limit.vertices)} key orientations, "
                     f"{limit.area_sr():.3f} sr")
    elif limit.kind == "ellipse":
        parts.append(f"ellipse {limit.ellipse[0]:g}° x {limit.ellipse[1]:g}°")
    else:
        parts.append("swing unlimited")
    if limit.twist is not None:
        parts.append(f"twist [{limit.twist[0]:.1f}°, {limit.twist[1]:.1f}°]")
    else:
        parts.append("twist unlimited")
    if verdicts is not None:
        inside = np.mean(verdicts[3] & verdicts[4])
        parts.append(f"{len(verdicts[0])} poses, {100 * inside:.1f}% inside")
    return "; ".join(parts)


def plot_joint(limit_set: pb.LimitSet, joint: str,
               poses: Optional[Poses] = None):
    """A figure of one joint: projection, sphere, twist."""
    from matplotlib.figure import Figure
    limits = joints_of(limit_set)
    if joint not in limits:
        raise KeyError(f'joint "{joint}" is not in set "{limit_set.name}" '
                       f'(it has {", ".join(limits) or "no joints"})')
    limit = limits[joint]
    verdicts = _verdicts(limit, poses)
    fig = Figure(figsize=(12.0, 4.4), dpi=100)
    ax1 = fig.add_axes((0.03, 0.09, 0.30, 0.72), projection="polar")
    ax2 = fig.add_axes((0.36, 0.09, 0.30, 0.72))
    ax3 = fig.add_axes((0.69, 0.09, 0.28, 0.72), projection="polar")
    draw_swing_projection(ax1, limit, verdicts)
    draw_swing_sphere(ax2, limit, verdicts)
    draw_twist(ax3, limit, verdicts)
    ax1.set_title("swing, seen from +z (polar angle as radius)", fontsize=8,
                  pad=14)
    ax2.set_title("swing on the sphere", fontsize=8, pad=14)
    ax3.set_title("twist about +z", fontsize=8, pad=14)
    fig.suptitle(f"{limit_set.name}: {joint}", fontsize=11, y=0.985)
    fig.text(0.5, 0.925, _summary(limit, verdicts), ha="center", fontsize=8)
    if verdicts is not None:
        from matplotlib.lines import Line2D
        fig.legend(handles=[
            Line2D([], [], ls="", marker="o", color=INSIDE, label="inside"),
            Line2D([], [], ls="", marker="o", color=OUTSIDE, label="outside"),
            Line2D([], [], ls="", marker="o", color="black",
                   label="key orientation"),
            Line2D([], [], color=BOUNDARY, label="limit")],
            loc="lower center", ncol=4, fontsize=7, frameon=False)
    return fig


def plot_all(limit_set: pb.LimitSet,
             poses: Optional[Dict[str, Poses]] = None, columns: int = 4):
    """Every joint of a set on one sheet: per joint its projection and its
    twist."""
    from matplotlib.figure import Figure
    limits = list(joints_of(limit_set).values())
    if not limits:
        raise KeyError(f'set "{limit_set.name}" has no joints')
    columns = max(1, min(columns, len(limits)))
    rows = (len(limits) + columns - 1) // columns
    cell_w, cell_h = 4.6, 2.6
    fig = Figure(figsize=(columns * cell_w, rows * cell_h + 0.6), dpi=100)
    top = 1 - 0.6 / (rows * cell_h + 0.6)
    for i, limit in enumerate(limits):
        r, c = divmod(i, columns)
        x0 = c / columns
        y0 = top - (r + 1) * (top / rows)
        w, h = 1 / columns, top / rows
        verdicts = _verdicts(limit, (poses or {}).get(limit.name))
        a = fig.add_axes((x0 + 0.06 * w, y0 + 0.12 * h, 0.46 * w, 0.70 * h),
                         projection="polar")
        b = fig.add_axes((x0 + 0.60 * w, y0 + 0.20 * h, 0.34 * w, 0.55 * h),
                         projection="polar")
        draw_swing_projection(a, limit, verdicts, label_vertices=False)
        draw_twist(b, limit, verdicts)
        title = limit.name
        if verdicts is not None:
            title += f"  ({100 * np.mean(verdicts[3] & verdicts[4]):.0f}% in)"
        a.set_title(title, fontsize=7, pad=8, loc="left")
    fig.suptitle(f"{limit_set.name}: {len(limits)} joints", fontsize=12,
                 y=1 - 0.2 / (rows * cell_h + 0.6))
    return fig


def main(argv: Optional[Sequence[str]] = None) -> int:
    """`python -m jointlimits plot ...` (see the module's docstring)."""
    import argparse
    p = argparse.ArgumentParser(
        prog="python -m jointlimits plot",
        description="Draw a limit set's swing polygons and twist ranges, "
                    "with observed poses coloured inside and outside.")
    p.add_argument("limits", help="limit-set file (protobuf JSON of LimitSet)")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--joint", help="the joint to draw")
    which.add_argument("--all", action="store_true",
                       help="every joint of the set on one sheet")
    p.add_argument("--poses", help="pose CSV (jointlimits import) or result "
                   "CSV (jointlimits check --out)")
    p.add_argument("--out", required=True, help="the picture: .png or .svg")
    args = p.parse_args(argv)
    ext = os.path.splitext(args.out)[1].lower()
    if ext not in (".png", ".svg"):
        p.error(f"--out {args.out}: the picture must be .png or .svg")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        p.exit(2, "plot needs matplotlib: pip install 'jointlimits[plot]' "
                  "(Debian: apt-get install python3-matplotlib)\n")
    from google.protobuf import json_format
    try:
        limit_set = load_limit_set(args.limits)
    except (OSError, ValueError, json_format.ParseError) as e:
        p.exit(3, f"{args.limits}: {e}\n")
    names = [j.joint for j in limit_set.joints]
    poses = None
    if args.poses:
        try:
            poses = load_poses(args.poses, names)
        except (OSError, ValueError) as e:
            p.exit(3, f"{e}\n")
    try:
        fig = (plot_all(limit_set, poses) if args.all else
               plot_joint(limit_set, args.joint,
                          (poses or {}).get(args.joint)))
    except KeyError as e:
        p.exit(3, f"{e.args[0]}\n")
    try:
        fig.savefig(args.out)
    except OSError as e:
        p.exit(4, f"{args.out}: {e}\n")
    print(f"plot: wrote {args.out}")
    return 0
