// Building the flat evaluation tables from a validated limit set.
#include "compile.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>

#include "pseudo_angle.h"

namespace jointlimits::internal {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

struct V3 {
  double x, y, z;
};
V3 Cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
V3 Normalized(const V3& v) {
  const double n = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  return {v.x / n, v.y / n, v.z / n};
}

struct Q {
  double x, y, z, w;
};
Q Mul(const Q& a, const Q& b) {
  return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
          a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}
Q Unit(const WireQuat& q) {
  const double n = std::sqrt(
      static_cast<double>(q.x) * q.x + static_cast<double>(q.y) * q.y +
      static_cast<double>(q.z) * q.z + static_cast<double>(q.w) * q.w);
  return {q.x / n, q.y / n, q.z / n, q.w / n};
}
Q Conj(const Q& q) { return {-q.x, -q.y, -q.z, q.w}; }

/// Sector bins of one polygon: bins[b] is the edge whose azimuth sector holds
/// the start of bin b (less a margin), and `walk` the most edges a direction
/// in one bin can lie beyond it.
struct PolygonBins {
  std::vector<int32_t> bins;  // edge index within the polygon
  int32_t walk = 0;
};

PolygonBins BuildBins(const std::vector<double>& vertex_pa) {
  const int n = static_cast<int>(vertex_pa.size());
  // Margin in pseudo-angle units, well above float rounding of P (~5e-7).
  constexpr double kMargin = 1e-5;
  // The edge whose sector [P_e, P_e+1) holds pseudo-angle p (cyclic).
  auto sector_of = [&](double p) {
    p = std::fmod(p + 4.0, 4.0);
    for (int e = 0; e < n; ++e) {
      const double a = vertex_pa[e], b = vertex_pa[(e + 1) % n];
      const bool in = a <= b ? (p >= a && p < b) : (p >= a || p < b);
      if (in) return e;
    }
    return 0;
  };
  PolygonBins best;
  for (int bins = 16; bins <= 65536; bins *= 2) {
    PolygonBins pb;
    pb.bins.resize(bins);
    const double width = 4.0 / bins;
    for (int b = 0; b < bins; ++b) {
      const double lo = b * width - kMargin, hi = (b + 1) * width + kMargin;
      pb.bins[b] = sector_of(lo);
      int count = 0;
      for (int i = 0; i < n; ++i) {
        // Vertices strictly after lo up to hi, cyclically.
        double d = std::fmod(vertex_pa[i] - lo + 8.0, 4.0);
        if (d > 0.0 && d <= hi - lo) ++count;
      }
      pb.walk = std::max(pb.walk, count);
    }
    best = std::move(pb);
    if (best.walk <= 1) break;
  }
  best.walk = std::max(best.walk, 1);
  return best;
}

/// Extends v (one entry per joint) to n entries with v[k] = v[k mod J].
template <typename T>
void WrapTo(AlignedVector<T>& v, size_t n) {
  const size_t J = v.size();
  v.resize(n);
  for (size_t k = J; k < n; ++k) v[k] = v[k % J];
}

}  // namespace

std::unique_ptr<CompiledData> BuildTables(const LimitSetSpec& spec) {
  auto cd = std::make_unique<CompiledData>();
  const size_t J = spec.joints.size();
  cd->joint_count = J;
  const size_t padded = (J + 16 + 15) / 16 * 16;
  JointTable& t = cd->joints;

  // First pass: polygon bins, to know the longest walk of the set.
  std::vector<PolygonBins> poly_bins(J);
  std::vector<std::vector<V3>> poly_vertices(J);
  int32_t max_walk = 1;
  for (size_t j = 0; j < J; ++j) {
    const auto* p = std::get_if<SwingPolygon>(&spec.joints[j].swing);
    if (p == nullptr) continue;
    std::vector<double> pa;
    for (const KeyOrientation& k : p->vertices) {
      const double th = k.polar_deg * kDegToRad, az = k.azimuth_deg * kDegToRad;
      V3 v{std::sin(th) * std::cos(az), std::sin(th) * std::sin(az),
           std::cos(th)};
      poly_vertices[j].push_back(v);
      pa.push_back(PseudoAngle(v.x, v.y));
    }
    poly_bins[j] = BuildBins(pa);
    max_walk = std::max(max_walk, poly_bins[j].walk);
  }
  cd->max_walk = max_walk;

  // A dummy polygon at offset 0 keeps every gathered index in range for the
  // lanes of joints without a polygon.
  auto add_edge = [&](const V3& n, double ex, double ey) {
    cd->edges.nx.push_back(static_cast<float>(n.x));
    cd->edges.ny.push_back(static_cast<float>(n.y));
    cd->edges.nz.push_back(static_cast<float>(n.z));
    cd->edges.ex.push_back(static_cast<float>(ex));
    cd->edges.ey.push_back(static_cast<float>(ey));
  };
  for (int k = 0; k <= max_walk; ++k) add_edge({0, 0, 1}, 1.0, 0.0);
  cd->bins.push_back(0);

  cd->polygons.resize(J);
  cd->ellipse_a.assign(J, 0.0f);
  cd->ellipse_b.assign(J, 0.0f);
  for (size_t j = 0; j < J; ++j) {
    const JointLimitSpec& js = spec.joints[j];
    const Q P = Unit(js.parent_frame), C = Unit(js.child_frame);
    const Q R = Mul(P, Conj(C));
    auto is_identity = [](const Q& q) {
      return q.x == 0 && q.y == 0 && q.z == 0 && q.w == 1;
    };
    const bool has_frames = !is_identity(P) || !is_identity(C);
    cd->joint_has_frames.push_back(has_frames ? 1 : 0);
    if (has_frames) cd->any_frames = true;
    t.px.push_back(P.x), t.py.push_back(P.y), t.pz.push_back(P.z),
        t.pw.push_back(P.w);
    t.cx.push_back(C.x), t.cy.push_back(C.y), t.cz.push_back(C.z),
        t.cw.push_back(C.w);
    t.rx.push_back(R.x), t.ry.push_back(R.y), t.rz.push_back(R.z),
        t.rw.push_back(R.w);

    int32_t kind = kSwingNone;
    float inv_a2 = 0, inv_b2 = 0;
    int32_t bin_offset = 0, bin_last = 0, edge_base = 0, edge_span = 0;
    float bin_scale = 0;
    if (std::holds_alternative<SwingPolygon>(js.swing)) {
      kind = kSwingPolygon;
      cd->any_polygon = true;
      const std::vector<V3>& v = poly_vertices[j];
      const int n = static_cast<int>(v.size());
      const int32_t base = static_cast<int32_t>(cd->edges.nx.size());
      edge_base = base;
      edge_span = n + max_walk;
      PolygonGeometry& geo = cd->polygons[j];
      for (int e = 0; e < n + max_walk; ++e) {
        const V3& a = v[e % n];
        const V3& b = v[(e + 1) % n];
        const V3 nrm = Normalized(Cross(a, b));
        add_edge(nrm, b.x, b.y);
        if (e < n) {
          geo.vx.push_back(a.x), geo.vy.push_back(a.y), geo.vz.push_back(a.z);
          geo.nx.push_back(nrm.x), geo.ny.push_back(nrm.y),
              geo.nz.push_back(nrm.z);
        }
      }
      const PolygonBins& pb = poly_bins[j];
      bin_offset = static_cast<int32_t>(cd->bins.size());
      bin_last = static_cast<int32_t>(pb.bins.size()) - 1;
      bin_scale = static_cast<float>(pb.bins.size() / 4.0);
      for (int32_t e : pb.bins) cd->bins.push_back(base + e);
    } else if (const auto* el = std::get_if<SwingEllipse>(&js.swing)) {
      kind = kSwingEllipse;
      cd->any_ellipse = true;
      const double a = el->half_angle_x_deg * kDegToRad;
      const double b = el->half_angle_y_deg * kDegToRad;
      inv_a2 = static_cast<float>(1.0 / (a * a));
      inv_b2 = static_cast<float>(1.0 / (b * b));
      cd->ellipse_a[j] = static_cast<float>(a);
      cd->ellipse_b[j] = static_cast<float>(b);
    }
    t.swing_kind.push_back(kind);
    t.inv_a2.push_back(inv_a2), t.inv_b2.push_back(inv_b2);
    t.bin_offset.push_back(bin_offset), t.bin_last.push_back(bin_last);
    t.bin_scale.push_back(bin_scale);
    t.edge_base.push_back(edge_base), t.edge_span.push_back(edge_span);

    if (js.twist.has_value()) {
      const double lo = js.twist->min_deg * kDegToRad;
      const double hi = js.twist->max_deg * kDegToRad;
      t.min_at_neg180.push_back(js.twist->min_deg <= -180.0 ? 1.0f : 0.0f);
      // At +-180 the half angle is +-90: exactly (+-1, 0), so that the range
      // [-180, 180] admits t = 180 (cos(pi/2) rounds to 6e-17, not 0).
      const bool lo_end = js.twist->min_deg <= -180.0,
                 hi_end = js.twist->max_deg >= 180.0;
      t.min_z.push_back(lo_end ? -1.0f : static_cast<float>(std::sin(lo / 2)));
      t.min_w.push_back(lo_end ? 0.0f : static_cast<float>(std::cos(lo / 2)));
      t.max_z.push_back(hi_end ? 1.0f : static_cast<float>(std::sin(hi / 2)));
      t.max_w.push_back(hi_end ? 0.0f : static_cast<float>(std::cos(hi / 2)));
      t.min_c.push_back(static_cast<float>(std::cos(lo))),
          t.min_s.push_back(static_cast<float>(std::sin(lo)));
      t.max_c.push_back(static_cast<float>(std::cos(hi))),
          t.max_s.push_back(static_cast<float>(std::sin(hi)));
      t.mid_c.push_back(static_cast<float>(std::cos((lo + hi) / 2))),
          t.mid_s.push_back(static_cast<float>(std::sin((lo + hi) / 2)));
      const double bias = std::min(kClampBiasRad, (hi - lo) / 4);
      t.clamp_min_z.push_back(static_cast<float>(std::sin((lo + bias) / 2)));
      t.clamp_min_w.push_back(static_cast<float>(std::cos((lo + bias) / 2)));
      t.clamp_max_z.push_back(static_cast<float>(std::sin((hi - bias) / 2)));
      t.clamp_max_w.push_back(static_cast<float>(std::cos((hi - bias) / 2)));
      // The middle of the excluded arc (max, min + 360); a plain clamp of it
      // goes to max when it lies above max.
      double mid = (js.twist->max_deg + js.twist->min_deg + 360.0) / 2.0;
      if (mid > 180.0) mid -= 360.0;
      t.tie_to_max.push_back(mid > js.twist->max_deg ? 1.0f : 0.0f);
    } else {
      t.min_at_neg180.push_back(1.0f);
      // As the range [-180, 180]: half angles -90 and 90 admit every twist.
      t.min_z.push_back(-1), t.min_w.push_back(0), t.max_z.push_back(1),
          t.max_w.push_back(0);
      t.min_c.push_back(1), t.min_s.push_back(0), t.max_c.push_back(1),
          t.max_s.push_back(0), t.mid_c.push_back(1), t.mid_s.push_back(0);
      t.clamp_min_z.push_back(-1), t.clamp_min_w.push_back(0),
          t.clamp_max_z.push_back(1), t.clamp_max_w.push_back(0);
      t.tie_to_max.push_back(0);
    }
  }

  // Extend every per-joint array with wrap-around copies, a[k] = a[k mod J]
  // up to J + 16: the kernel loads the parameters of 16 lanes holding
  // joints j0, j0 + 1, ... (mod J) as one vector from &a[j0].
  for (auto column : kFloatColumns) WrapTo(t.*column, padded);
  for (auto column : kIntColumns) WrapTo(t.*column, padded);
  cd->rows.resize(J);
  for (size_t j = 0; j < J; ++j) {
    JointRow& r = cd->rows[j];
    for (size_t k = 0; k < std::size(kFloatColumns); ++k) {
      r.f[k] = (t.*kFloatColumns[k])[j];
    }
    for (size_t k = 0; k < std::size(kIntColumns); ++k) {
      r.i[k] = (t.*kIntColumns[k])[j];
    }
    r.frames = cd->joint_has_frames[j];
  }
  for (size_t k = 0; k < kEdgePadding; ++k) add_edge({0, 0, 1}, 1.0, 0.0);
  return cd;
}

}  // namespace jointlimits::internal
