// Shared helpers of the core tests (see test_support.h).
#include "test_support.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <variant>

#include "absl/strings/str_format.h"

namespace jointlimits::testing {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int UniformInt(std::mt19937_64& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}
bool Chance(std::mt19937_64& rng, double p) { return Uniform(rng, 0, 1) < p; }

bool AllFinite(const float* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

double NormOf(const float* q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  return std::sqrt(x * x + y * y + z * z + w * w);
}

/// Distance tolerance: |a - b| allowed for a quantity whose sensitivity is s.
double Tol(double fixed, double s) {
  return std::max(fixed, kSensitivityFactor * s);
}

std::string DescribeResult(const ref::Result& r) {
  return absl::StrFormat(
      "reference: status %d, swing excess %.9g, twist excess %.9g, psi %.9g, "
      "alpha %.9g, t %.9g, f(alpha) %.9g, swing distance %.9g, twist "
      "distance %.9g, clamped (%.9g, %.9g, %.9g, %.9g)",
      r.status, r.swing_excess_deg, r.twist_excess_deg, r.psi_deg, r.alpha_deg,
      r.twist_deg, r.boundary_deg, r.swing_distance_deg, r.twist_distance_deg,
      r.clamped_xyzw[0], r.clamped_xyzw[1], r.clamped_xyzw[2],
      r.clamped_xyzw[3]);
}

std::string DescribeKernel(const KernelAnswer& k) {
  std::string s = absl::StrFormat("kernel: status %d", k.status);
  if (k.swing_excess != nullptr) {
    s += absl::StrFormat(", swing excess %.9g, twist excess %.9g",
                         *k.swing_excess, *k.twist_excess);
  }
  if (k.clamped != nullptr) s += ", clamped " + Describe(k.clamped);
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------
// Fast paths.

std::vector<FastPath> AllFastPaths() {
  std::vector<FastPath> paths;
  for (int64_t t : CompiledSimdTargets()) {
    paths.push_back({SimdTargetName(t), false, t});
  }
  paths.push_back({"Scalar", true, 0});
  return paths;
}

bool Available(const FastPath& path) {
  if (path.scalar) return true;
  const std::vector<int64_t> available = AvailableSimdTargets();
  return std::find(available.begin(), available.end(), path.target) !=
         available.end();
}

void PrintTo(const FastPath& path, std::ostream* os) { *os << path.name; }

std::string FastPathTestName(const ::testing::TestParamInfo<FastPath>& info) {
  std::string s;
  for (char c : info.param.name) {
    if (std::isalnum(static_cast<unsigned char>(c))) s += c;
  }
  return s.empty() ? absl::StrFormat("Path%d", info.index) : s;
}

ScopedFastPath::ScopedFastPath(const FastPath& path) {
  if (path.scalar) {
    ForceSimdTarget(0);
    SetSimdMode(SimdMode::kScalar);
  } else {
    SetSimdMode(SimdMode::kBest);
    ForceSimdTarget(path.target);
  }
}

ScopedFastPath::~ScopedFastPath() {
  ForceSimdTarget(0);
  SetSimdMode(SimdMode::kBest);
}

// ---------------------------------------------------------------------------
// Random limits and rotations.

SwingPolygon RandomPolygon(std::mt19937_64& rng, int n, bool wild) {
  std::vector<double> gaps(n);
  for (;;) {
    double sum = 0;
    for (double& g : gaps) sum += (g = Uniform(rng, 0.15, 1.0));
    bool ok = true;
    for (double& g : gaps) {
      g *= 360.0 / sum;
      ok = ok && g <= 179.0 && g >= 0.05;
    }
    if (ok) break;
  }
  SwingPolygon p;
  double az = Uniform(rng, 0, 360);
  const double base = Uniform(rng, 15, 140);
  for (int i = 0; i < n; ++i) {
    const double polar =
        wild ? Uniform(rng, 3, 177)
             : std::clamp(base + Uniform(rng, -25, 25), 3.0, 177.0);
    p.vertices.push_back({polar, std::fmod(az, 360.0)});
    az += gaps[i];
  }
  return p;
}

SwingEllipse RandomEllipse(std::mt19937_64& rng) {
  const int kind = UniformInt(rng, 0, 5);
  if (kind == 0) {
    const double a = Uniform(rng, 5, 170);
    return {a, a};  // a cone
  }
  if (kind == 1) return {Uniform(rng, 120, 175), Uniform(rng, 3, 20)};
  return {Uniform(rng, 5, 170), Uniform(rng, 5, 170)};
}

WireQuat RandomFrame(std::mt19937_64& rng) {
  if (Chance(rng, 0.5)) return WireQuat{};
  const std::array<float, 4> f = ToFloat(UniformQuat(rng));
  return {f[0], f[1], f[2], f[3]};
}

JointLimitSpec RandomJoint(std::mt19937_64& rng, const std::string& name) {
  JointLimitSpec j;
  j.joint = name;
  j.parent_frame = RandomFrame(rng);
  j.child_frame = RandomFrame(rng);
  const double kind = Uniform(rng, 0, 1);
  if (kind < 0.45) {
    const int n =
        Chance(rng, 0.3) ? UniformInt(rng, 3, 6) : UniformInt(rng, 3, 64);
    j.swing = RandomPolygon(rng, n, Chance(rng, 0.3));
  } else if (kind < 0.8) {
    j.swing = RandomEllipse(rng);
  } else {
    j.swing = SwingNone{};
  }
  if (Chance(rng, 0.6)) {
    const double t = Uniform(rng, 0, 1);
    if (t < 0.1) {
      j.twist = TwistRange{-180, 180};
    } else if (t < 0.2) {
      const double m = Uniform(rng, -180, 180);
      j.twist = TwistRange{m, m};
    } else {
      const double lo = Uniform(rng, -180, 170);
      j.twist = TwistRange{lo, Uniform(rng, lo, 180)};
    }
  }
  return j;
}

LimitSetSpec RandomSet(std::mt19937_64& rng, int joints) {
  LimitSetSpec s;
  s.name = "random";
  for (int i = 0; i < joints; ++i) {
    s.joints.push_back(RandomJoint(rng, absl::StrFormat("joint_%d", i)));
  }
  return s;
}

ref::Quat UniformQuat(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    const ref::Quat q{g(rng), g(rng), g(rng), g(rng)};
    if (ref::RobustNorm(q) > 1e-3) return ref::Normalized(q);
  }
}

ref::Quat NearBoundaryQuat(std::mt19937_64& rng, const JointLimitSpec& joint) {
  const bool swing_limited = !std::holds_alternative<SwingNone>(joint.swing);
  const bool twist_limited = joint.twist.has_value();
  int mode = UniformInt(rng, 0, 2);  // 0 swing, 1 twist, 2 both
  if (!twist_limited) mode = 0;
  if (!swing_limited) mode = 1;
  auto offset = [&] {
    const double d = std::pow(10.0, Uniform(rng, -7, std::log10(3.0)));
    return Chance(rng, 0.5) ? d : -d;
  };
  const double alpha = Uniform(rng, -180, 180);
  const double f = ref::BoundaryPolarDeg(joint.swing, alpha);
  double psi;
  if (swing_limited && (mode == 0 || mode == 2)) {
    psi = std::clamp(f + offset(), 0.0, 179.999);
  } else {
    psi = Uniform(rng, 0, std::min(f, 179.9));
  }
  double t;
  if (twist_limited && (mode == 1 || mode == 2)) {
    t = (Chance(rng, 0.5) ? joint.twist->min_deg : joint.twist->max_deg) +
        offset();
  } else if (twist_limited) {
    t = Uniform(rng, joint.twist->min_deg, joint.twist->max_deg);
  } else {
    t = Uniform(rng, -180, 180);
  }
  const ref::Quat q_c = ref::Multiply(ref::SwingFromPolar(psi, alpha),
                                      ref::FromAxisAngleDeg({0, 0, 1}, t));
  return ref::Normalized(ref::JointRotation(joint, q_c));
}

ref::Quat MixedQuat(std::mt19937_64& rng, const JointLimitSpec& joint) {
  const ref::Quat q =
      Chance(rng, 0.6) ? UniformQuat(rng) : NearBoundaryQuat(rng, joint);
  return Chance(rng, 0.5) ? ref::Negated(q) : q;
}

std::array<float, 4> ToFloat(const ref::Quat& q) {
  return {static_cast<float>(q.x), static_cast<float>(q.y),
          static_cast<float>(q.z), static_cast<float>(q.w)};
}

ref::Quat FromFloat(const float* q) { return {q[0], q[1], q[2], q[3]}; }

std::array<double, 4> ToDouble(const float* q) {
  return {q[0], q[1], q[2], q[3]};
}

std::vector<float> RandomBatch(std::mt19937_64& rng, const LimitSetSpec& set,
                               size_t frames) {
  std::vector<float> in;
  in.reserve(frames * set.joints.size() * 4);
  for (size_t f = 0; f < frames; ++f) {
    for (const JointLimitSpec& j : set.joints) {
      for (float c : ToFloat(MixedQuat(rng, j))) in.push_back(c);
    }
  }
  return in;
}

std::shared_ptr<const CompiledLimitSet> CompileOrDie(const LimitSetSpec& spec) {
  auto compiled = CompiledLimitSet::Compile(spec);
  if (!compiled.ok()) {
    ADD_FAILURE() << "Compile failed: " << compiled.status();
    return nullptr;
  }
  return *compiled;
}

// ---------------------------------------------------------------------------
// Running a batch.

BatchResult RunBatch(const CompiledLimitSet& set, const std::vector<float>& in,
                     size_t frames, Projection projection, Outputs outputs) {
  const size_t n = frames * set.joint_count();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  BatchResult r;
  r.status.assign(n, 0xF0);  // bits no answer may carry: detects no write
  if (outputs.excess) {
    r.swing_excess.assign(n, nan);
    r.twist_excess.assign(n, nan);
  }
  EvalInput ein;
  ein.rotations = in.data();
  ein.frame_count = frames;
  ein.projection = projection;
  if (outputs.clamped || outputs.in_place) {
    if (outputs.in_place) {
      r.clamped = in;
      ein.rotations = r.clamped.data();
    } else {
      r.clamped.assign(n * 4, nan);
    }
  }
  EvalOutput out;
  out.status = r.status.data();
  out.swing_excess_deg = outputs.excess ? r.swing_excess.data() : nullptr;
  out.twist_excess_deg = outputs.excess ? r.twist_excess.data() : nullptr;
  out.clamped = r.clamped.empty() ? nullptr : r.clamped.data();
  r.frames_outside = set.Evaluate(ein, out);
  return r;
}

const std::vector<ref::Result>& RandomCase::For(Projection p) const {
  std::vector<ref::Result>& out = p == Projection::kRadial ? radial_ : nearest_;
  if (out.empty()) {
    const size_t joints = spec.joints.size();
    for (size_t e = 0; e < in.size() / 4; ++e) {
      out.push_back(
          ref::Evaluate(spec.joints[e % joints], ToDouble(&in[4 * e]), p));
    }
  }
  return out;
}

const std::vector<RandomCase>& RandomCases() {
  static const std::vector<RandomCase>* cases = [] {
    auto* v = new std::vector<RandomCase>();
    // A random set of `joints` joints and `frames` frames for it.
    const auto add = [&](std::mt19937_64& rng, int joints, size_t frames) {
      RandomCase c;
      c.frames = frames;
      c.spec = RandomSet(rng, joints);
      c.set = CompileOrDie(c.spec);
      if (c.set == nullptr) return;
      c.in = RandomBatch(rng, c.spec, c.frames);
      v->push_back(std::move(c));
    };
    std::mt19937_64 rng(20240611);
    for (int i = 0; i < 48; ++i) {
      int joints;
      size_t frames;
      if (i % 4 == 0) {
        joints = 1, frames = UniformInt(rng, 100, 300);
      } else if (i % 4 == 3) {
        joints = UniformInt(rng, 64, 256), frames = UniformInt(rng, 1, 3);
      } else {
        joints = UniformInt(rng, 2, 40), frames = UniformInt(rng, 1, 32);
      }
      add(rng, joints, frames);
    }
    // Many joints and many frames: the joint-major path in chunks of 32
    // joints with a remainder, then the per-lane path for the last frames.
    std::mt19937_64 rng2(20261212);
    for (int i = 0; i < 4; ++i) {
      const int joints = UniformInt(rng2, 33, 90);
      add(rng2, joints, UniformInt(rng2, 17, 40));
    }
    return v;
  }();
  return *cases;
}

// ---------------------------------------------------------------------------
// Comparison with the reference.

Sensitivity ReferenceSensitivity(const JointLimitSpec& joint,
                                 const std::array<double, 4>& q,
                                 Projection projection) {
  Sensitivity s;
  const ref::Result base = ref::Evaluate(joint, q, projection);
  if (base.status & kStatusInvalidInput) return s;
  const double scale = ref::RobustNorm(ref::FromXyzw(q)) * kPerturbation;
  std::mt19937_64 rng(0x5eed);
  std::normal_distribution<double> g;
  auto diff = [](double a, double b) {
    if (std::isinf(a) || std::isinf(b) || std::isnan(a) || std::isnan(b)) {
      return 0.0;
    }
    return std::abs(a - b);
  };
  for (int i = 0; i < 6; ++i) {
    std::array<double, 4> p = q;
    for (double& c : p) c += scale * g(rng);
    const ref::Result r = ref::Evaluate(joint, p, projection);
    s.clamped_deg = std::max(
        s.clamped_deg, ref::RotationAngleDeg(
                           ref::Normalized(ref::FromXyzw(r.clamped_xyzw)),
                           ref::Normalized(ref::FromXyzw(base.clamped_xyzw))));
    s.swing_excess_deg = std::max(
        s.swing_excess_deg, diff(r.swing_excess_deg, base.swing_excess_deg));
    s.twist_excess_deg = std::max(
        s.twist_excess_deg, diff(r.twist_excess_deg, base.twist_excess_deg));
    s.swing_distance_deg =
        std::max(s.swing_distance_deg,
                 diff(r.swing_distance_deg, base.swing_distance_deg));
    s.twist_distance_deg =
        std::max(s.twist_distance_deg,
                 diff(r.twist_distance_deg, base.twist_distance_deg));
  }
  return s;
}

bool NearHalfTurn(const JointLimitSpec& joint, const ref::Result& r) {
  if (r.status & kStatusInvalidInput) return false;
  if (r.psi_deg >= 180.0 - kHalfTurnBandDeg) return true;
  const ref::Quat out = ref::Normalized(ref::FromXyzw(r.clamped_xyzw));
  const ref::SwingTwist st =
      ref::Decompose(ref::ConstraintRotation(joint, out));
  return st.psi_deg >= 180.0 - kHalfTurnBandDeg;
}

::testing::AssertionResult ValidByReference(const JointLimitSpec& joint,
                                            const float* q) {
  const std::array<double, 4> qd = ToDouble(q);
  const ref::Result r = ref::Evaluate(joint, qd, Projection::kRadial);
  if (r.status & kStatusInvalidInput) {
    return ::testing::AssertionFailure()
           << "output " << Describe(q) << " is not a valid quaternion";
  }
  if ((r.status & kStatusOutside) == 0) return ::testing::AssertionSuccess();
  auto within = [&](const Sensitivity& s) {
    return (!(r.status & kStatusSwingOutside) ||
            r.swing_distance_deg <=
                Tol(kVerdictBandDeg, s.swing_distance_deg)) &&
           (!(r.status & kStatusTwistOutside) ||
            r.twist_distance_deg <= Tol(kVerdictBandDeg, s.twist_distance_deg));
  };
  if (within(Sensitivity{})) return ::testing::AssertionSuccess();
  const Sensitivity s = ReferenceSensitivity(joint, qd, Projection::kRadial);
  if (within(s)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "output " << Describe(q) << " is outside the limit by more than "
         << "the verdict band: " << DescribeResult(r)
         << " (sensitivity of the distances " << s.swing_distance_deg << ", "
         << s.twist_distance_deg << ")";
}

::testing::AssertionResult MatchesReference(const JointLimitSpec& joint,
                                            const float* q,
                                            Projection projection,
                                            const ref::Result& r,
                                            const KernelAnswer& k) {
  auto fail = [&]() {
    return ::testing::AssertionFailure()
           << "\n  joint " << Describe(joint) << "\n  input " << Describe(q)
           << (projection == Projection::kRadial ? " RADIAL" : " NEAREST")
           << "\n  " << DescribeResult(r) << "\n  " << DescribeKernel(k)
           << "\n  problem: ";
  };
  const std::array<double, 4> qd = ToDouble(q);
  const uint8_t kHygiene = kStatusRenormalized | kStatusInvalidInput;
  if (k.status & ~(kHygiene | kStatusOutside)) {
    return fail() << "status has unknown bits (or was not written)";
  }
  if ((k.status & kHygiene) != (r.status & kHygiene)) {
    return fail() << "hygiene bits differ";
  }
  const bool has_excess = k.swing_excess != nullptr;
  const bool has_clamped = k.clamped != nullptr;

  if (r.status & kStatusInvalidInput) {
    if (k.status != kStatusInvalidInput) {
      return fail() << "an invalid input must carry bit 3 only";
    }
    if (has_excess && (*k.swing_excess != 0.0f || *k.twist_excess != 0.0f)) {
      return fail() << "an invalid input reports no excess";
    }
    if (has_clamped) {
      const double angle =
          ref::RotationAngleDeg(ref::Normalized(FromFloat(k.clamped)),
                                ref::Normalized(ref::FromXyzw(r.clamped_xyzw)));
      if (!AllFinite(k.clamped, 4) || std::abs(NormOf(k.clamped) - 1) > 1e-5 ||
          !(angle <= kAccuracyDeg)) {
        return fail() << "an invalid input is clamped to the rest pose P C^-1 "
                      << "(off by " << angle << " deg)";
      }
    }
    return ::testing::AssertionSuccess();
  }

  // Internal consistency of the kernel's own answer.
  if (has_excess) {
    const float sw = *k.swing_excess, tw = *k.twist_excess;
    if (!std::isfinite(sw) || !std::isfinite(tw) || sw < 0 || tw < 0) {
      return fail() << "excess must be finite and >= 0";
    }
    if (!(k.status & kStatusSwingOutside) && sw != 0.0f) {
      return fail() << "swing excess must be 0 when the swing is inside";
    }
    if (!(k.status & kStatusTwistOutside) && tw != 0.0f) {
      return fail() << "twist excess must be 0 when the twist is inside";
    }
  }
  const bool k_valid = (k.status & kStatusOutside) == 0;
  if (has_clamped) {
    if (!AllFinite(k.clamped, 4)) return fail() << "clamped is not finite";
    if (k_valid) {
      // A valid input comes back unchanged (renormalized under bit 2).
      ref::Quat want = FromFloat(q);
      if (k.status & kStatusRenormalized) want = ref::Normalized(want);
      const double d = std::max(
          {std::abs(k.clamped[0] - want.x), std::abs(k.clamped[1] - want.y),
           std::abs(k.clamped[2] - want.z), std::abs(k.clamped[3] - want.w)});
      if (!(d <= 1e-6)) {
        return fail() << "a valid input must come back unchanged (component "
                      << "difference " << d << ")";
      }
    } else {
      if (std::abs(NormOf(k.clamped) - 1) > 1e-5) {
        return fail() << "clamped is not unit (norm " << NormOf(k.clamped)
                      << ")";
      }
      if (ref::Dot(FromFloat(k.clamped), ref::Normalized(FromFloat(q))) <
          -1e-6) {
        return fail() << "clamped is not in the input's hemisphere";
      }
    }
  }

  // Near a half-turn swing only validity and finiteness count.
  if (NearHalfTurn(joint, r)) {
    if (has_clamped) {
      if (auto v = ValidByReference(joint, k.clamped); !v) {
        return fail() << "near a half turn: " << v.message();
      }
    }
    return ::testing::AssertionSuccess();
  }

  std::optional<Sensitivity> sens;
  auto s = [&]() -> const Sensitivity& {
    if (!sens) sens = ReferenceSensitivity(joint, qd, projection);
    return *sens;
  };

  // Verdicts: equal except within the band of a boundary.
  const bool swing_differs =
      (k.status & kStatusSwingOutside) != (r.status & kStatusSwingOutside);
  const bool twist_differs =
      (k.status & kStatusTwistOutside) != (r.status & kStatusTwistOutside);
  if (swing_differs && !(std::abs(r.swing_distance_deg) <=
                         Tol(kVerdictBandDeg, s().swing_distance_deg))) {
    return fail() << "swing verdict differs " << std::abs(r.swing_distance_deg)
                  << " deg from the boundary (band "
                  << Tol(kVerdictBandDeg, s().swing_distance_deg) << ")";
  }
  if (twist_differs && !(std::abs(r.twist_distance_deg) <=
                         Tol(kVerdictBandDeg, s().twist_distance_deg))) {
    return fail() << "twist verdict differs " << std::abs(r.twist_distance_deg)
                  << " deg from the range end (band "
                  << Tol(kVerdictBandDeg, s().twist_distance_deg) << ")";
  }

  // Excess: the boundary position, within kAccuracyDeg.
  if (has_excess) {
    if (!swing_differs && (r.status & kStatusSwingOutside)) {
      const double e = std::abs(*k.swing_excess - r.swing_excess_deg);
      if (e > kAccuracyDeg && e > Tol(kAccuracyDeg, s().swing_excess_deg)) {
        return fail() << "swing excess off by " << e << " deg (sensitivity "
                      << s().swing_excess_deg << ")";
      }
    }
    if (!twist_differs && (r.status & kStatusTwistOutside)) {
      const double e = std::abs(*k.twist_excess - r.twist_excess_deg);
      if (e > kAccuracyDeg && e > Tol(kAccuracyDeg, s().twist_excess_deg)) {
        return fail() << "twist excess off by " << e << " deg (sensitivity "
                      << s().twist_excess_deg << ")";
      }
    }
  }

  // Clamped rotation.
  if (has_clamped && !k_valid) {
    const double angle = ref::RotationAngleDeg(
        FromFloat(k.clamped), ref::Normalized(ref::FromXyzw(r.clamped_xyzw)));
    if (!swing_differs && !twist_differs) {
      // The clamp aims kClampAimDeg inside on purpose (so that it re-checks
      // inside): that is part of its budget.
      if (angle > kAccuracyDeg + kClampAimDeg &&
          angle > Tol(kAccuracyDeg, s().clamped_deg) + kClampAimDeg) {
        return fail() << "clamped off by " << angle << " deg (sensitivity "
                      << s().clamped_deg << ")";
      }
    } else {
      // In the band the two may clamp different parts; each moves at most by
      // its excess, and the kernel's output must still be valid.
      double bound = 2 * kVerdictBandDeg + r.swing_excess_deg +
                     r.twist_excess_deg + kSensitivityFactor * s().clamped_deg;
      if (has_excess) bound += *k.swing_excess + *k.twist_excess;
      if (!(angle <= bound)) {
        return fail() << "in the verdict band, clamped is " << angle
                      << " deg from the reference's (bound " << bound << ")";
      }
      if (auto v = ValidByReference(joint, k.clamped); !v) {
        return fail() << v.message();
      }
    }
  }
  return ::testing::AssertionSuccess();
}

std::string Describe(const JointLimitSpec& j) {
  std::ostringstream o;
  o.precision(17);
  o << "\"" << j.joint << "\" P(" << j.parent_frame.x << ", "
    << j.parent_frame.y << ", " << j.parent_frame.z << ", " << j.parent_frame.w
    << ") C(" << j.child_frame.x << ", " << j.child_frame.y << ", "
    << j.child_frame.z << ", " << j.child_frame.w << ") ";
  if (const auto* p = std::get_if<SwingPolygon>(&j.swing)) {
    o << "polygon {";
    for (const KeyOrientation& v : p->vertices) {
      o << "{" << v.polar_deg << ", " << v.azimuth_deg << "}, ";
    }
    o << "}";
  } else if (const auto* e = std::get_if<SwingEllipse>(&j.swing)) {
    o << "ellipse {" << e->half_angle_x_deg << ", " << e->half_angle_y_deg
      << "}";
  } else {
    o << "swing none";
  }
  if (j.twist) {
    o << " twist [" << j.twist->min_deg << ", " << j.twist->max_deg << "]";
  } else {
    o << " twist none";
  }
  return o.str();
}

std::string Describe(const float* q) {
  return absl::StrFormat("(%.9g, %.9g, %.9g, %.9g)", q[0], q[1], q[2], q[3]);
}

}  // namespace jointlimits::testing
